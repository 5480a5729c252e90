r"""The compiled physics, generated: vector field / accelerations / slip level from sympy.

The functions of fricctl.physics.plant and fricctl.physics.friction are evaluated over sympy symbols
(parameters symbolic too), reduced by common-subexpression elimination and printed as Python
source; nothing is re-typed here. The source goes to ``~/.cache/fricctl/kernels/s_<hash>.py``
(``$FRICCTL_CACHE``; the hash of the structure and of the sources it is generated from) and is imported
from there, so that numba's on-disk cache compiles each structure once per machine and a later process
imports it without running sympy. Only these generated functions live in the cache folder; the
integrator that calls them is :mod:`fricctl.sim.batch.compiled.engine`.

* smooth friction: ``deriv(x, u, P, K, s)``, :math:`\dot x = f(x, u)` written to row s of K with state
  ``[p, θ, v, ω (, z) (, ẑ)]`` (ẑ: LuGre observer :math:`\dot{\hat z} = \dot z(v, \hat z) - k (p - p_{ref})`);
* hard friction: ``accel(θ, ω, u, F, P, out)`` = :math:`(\ddot p, \ddot\theta)` and
  ``level(v, P)`` = L(v).

P is the row's parameter vector, its columns named by :mod:`fricctl.sim.batch.compiled.record`: the fixed
ones (:data:`PARAM_NAMES`), then the model's own per-row numbers
(:meth:`fricctl.physics.models.base.FrictionModel.row_param_names`: GMS's k_i, α_i, C) for a model with N
states, whose structure ``shape`` (GMS: ``(("elements", N),)``) is part of the generated code's key.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import os
import sys
import threading
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import fricctl.physics.friction as fr
from fricctl.errors import NotBatchable
from fricctl.physics.plant import CartPoleParams, cartpole_accel
from fricctl.sim.batch.compiled.record import BASE

#: The fixed columns of P (:data:`fricctl.sim.batch.compiled.record.BASE`, where the order is written)
PARAM_NAMES = BASE.names

_HEADER = "import math\nimport numba\nimport numpy as np\nfrom fricctl.sim.batch.compiled.field import {sigs}\n\n"
_LOADED: dict = {}
_LOAD_LOCK = threading.Lock()


def _symbols(extra=()):
    """Symbols P_<name> of :data:`PARAM_NAMES` and of ``extra`` (a model's per-row numbers, after them in P)."""
    import sympy as sp

    S = {n: sp.Symbol(f"P_{n}", real=True) for n in (*PARAM_NAMES, *extra)}
    cp = CartPoleParams(M=S["M"], m=S["m"], l=S["l"], J=S["J"], g=S["g"], b_p=S["b_p"])
    return S, cp


def _function(head: str, sig: str, exprs, outputs, S, extra=()) -> list[str]:
    """Lines of one jitted function: unpack P (:data:`PARAM_NAMES`, then ``extra``), the CSE temporaries, then
    ``outputs`` (format strings of the reduced expressions)."""
    import sympy as sp
    from sympy.printing.pycode import pycode

    repl, red = sp.cse([sp.sympify(e) for e in exprs], symbols=sp.numbered_symbols("c_"))
    lines = [f"@numba.njit({sig}, cache=True)", head]
    lines += [f"    P_{n} = P[{i}]" for i, n in enumerate((*PARAM_NAMES, *extra))]
    lines += [f"    {a} = {pycode(e)}" for a, e in repl]
    lines += [o.format(*[pycode(e) for e in red]) for o in outputs]
    return lines + ["", ""]


def plant_friction(model: str, smoothing: fr.Smoothing, S: dict, shape: tuple = ()) -> fr.FrictionParams:
    """The plant's friction with the row's parameters as the symbols S (the smoothing's a and ε too,
    where they are used; a model's own per-row numbers, as GMS's k_i, too: ``S`` from
    :func:`_symbols` with :func:`extra_names`)."""
    sm = replace(smoothing, a=S["a_p"] if smoothing.sign != "exact" else smoothing.a,
                 eps=S["eps_p"] if smoothing.abs != "exact" else smoothing.eps)
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"], smoothing=sm, **dict(shape))
    own = fp.law.with_row_symbols(S)
    return replace(fp, **own) if own else fp


def extra_names(model: str, shape: tuple = ()) -> tuple[str, ...]:
    """The names of a model's per-row numbers after :data:`PARAM_NAMES` in P (none for most models)."""
    return fr.FrictionParams(model=model, **dict(shape)).law.row_param_names()


def _smooth_field(model: str, smoothing: fr.Smoothing, observer: bool, shape: tuple = ()):
    """The smooth closed loop's right-hand side over sympy: ``(exprs, state symbols, u, S, extra)`` with
    ``exprs[i]`` = ẋ_i of the state ``[p, θ, v, ω (, z | , z_1..z_N) (, ẑ)]`` at the input force u."""
    import sympy as sp

    extra = extra_names(model, shape)
    S, cp = _symbols(extra)
    p, th, v, om, z, zh, u = sp.symbols("x_p x_th x_v x_om x_z x_zh u_in", real=True)
    fp = plant_friction(model, smoothing, S, shape)
    law = fp.law  # the friction model object (fricctl/physics/models/): its force, its state's rate
    if fp.is_set_valued:
        raise NotBatchable("set-valued friction has no smooth vector field")
    n = law.n_states
    if n > 1 and observer:
        raise NotBatchable(f"friction model {model}: a z observer of {n} friction states")
    zs = [z] if n == 1 else list(sp.symbols(f"x_z1:{n + 1}", real=True)) if n else []
    z_arg = zs[0] if n == 1 else zs  # one state: a scalar (LuGre, Dahl); N: the list
    F = sp.Integer(0) if law.frictionless else fr.friction_force(v, z_arg if n else z, fp, fr.SYMPY)
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    exprs = [v, om, pdd, thdd]
    if n:  # ż of the friction state(s)
        rate = law.rate(v, z_arg, fp, fr.SYMPY)
        exprs += [rate] if n == 1 else list(rate)
    if observer:  # ẑ' = ż(v, ẑ) − k (p − p_ref)
        exprs.append(law.rate(v, zh, fp, fr.SYMPY) - S["k_obs"] * (p - S["p_ref"]))
    xs = [p, th, v, om] + zs + ([zh] if observer else [])
    return exprs, xs, u, S, extra


def _unpack(xs) -> str:
    return "\n".join(f"    {x.name} = x[{i}]" for i, x in enumerate(xs))


def deriv_source(model: str, smoothing: fr.Smoothing, observer: bool, shape: tuple = ()) -> str:
    """Python source of ``deriv(x, u, P, K, s)`` (ẋ into K[s]) for a smooth-friction cart-pole loop."""
    exprs, xs, _u, S, extra = _smooth_field(model, smoothing, observer, shape)
    head = "def deriv(x, u_in, P, K, s):\n" + _unpack(xs)
    outputs = [f"    K[s, {i}] = {{{i}}}" for i in range(len(exprs))]
    return _HEADER.format(sigs="DERIV_SIG") + "\n".join(_function(head, "DERIV_SIG", exprs, outputs, S, extra))


def jac_source(model: str, smoothing: fr.Smoothing, observer: bool, shape: tuple = ()) -> str:
    r"""Python source of ``jac(x, u, P, J)``: the exact Jacobian of the open-loop field of
    :func:`deriv_source`, :math:`J_{ik} = \partial f_i / \partial x_k` (k < n) and
    :math:`J_{in} = \partial f_i / \partial u`, differentiated by sympy from the same expressions (so
    the same physics definition; the implicit method closes the loop with the law's gradient,
    :func:`fricctl.sim.batch.compiled.rodas.closed_loop_jacobian`). Zero entries are written too (J is
    filled whole). NotBatchable where sympy leaves a derivative unevaluated (no exact Jacobian)."""
    import sympy as sp

    exprs, xs, u, S, extra = _smooth_field(model, smoothing, observer, shape)
    n = len(exprs)
    wrt = list(xs) + [u]
    entries = [sp.diff(e, w) for e in exprs for w in wrt]
    if any(e.has(sp.Derivative, sp.Subs) for e in entries):
        raise NotBatchable(f"friction model {model}: sympy gives no closed-form Jacobian of its field")
    if any(e.has(sp.DiracDelta) for e in entries):  # the derivative of an exact sign(v) or |v| in the field
        raise NotBatchable(f"friction model {model}: its field has an exact sign or |v| (a Dirac delta in the "
                           "Jacobian); smooth it (plant.friction.smooth_plant) for the implicit method")
    head = "def jac(x, u_in, P, J):\n" + _unpack(xs)
    outputs = [f"    J[{i}, {k}] = {{{i * (n + 1) + k}}}" for i in range(n) for k in range(n + 1)]
    return _HEADER.format(sigs="JAC_SIG") + "\n".join(_function(head, "JAC_SIG", entries, outputs, S, extra))


def hard_source(model: str) -> str:
    """Python source of ``accel(th, om, u, F, P, out)`` and ``level(v, P)`` (hard friction), from
    fricctl.physics.plant.cartpole_accel and fricctl.physics.friction.stribeck_level over sympy."""
    import sympy as sp

    extra = extra_names(model)
    S, cp = _symbols(extra)
    th, om, u, F, v = sp.symbols("x_th x_om u_in F_in x_v", real=True)
    fp = fr.FrictionParams(model=model, F_c=S["F_c"], F_s=S["F_s"], v_s=S["v_s"], F_v=S["F_v"],
                           sigma0=S["sigma0"], sigma1=S["sigma1"])
    own = fp.law.with_row_symbols(S)  # the model's own parameters: per-row symbols too, not their defaults
    fp = replace(fp, **own) if own else fp
    pdd, thdd = cartpole_accel(th, om, u, F, cp, fr.SYMPY)
    lines = _function("def accel(x_th, x_om, u_in, F_in, P, out):", "ACCEL_SIG", [pdd, thdd],
                      ["    out[0] = {0}", "    out[1] = {1}"], S, extra)
    lines += _function("def level(x_v, P):", "LEVEL_SIG", [fr.stribeck_level(v, fp, fr.SYMPY)],
                       ["    return {0}"], S, extra)
    return _HEADER.format(sigs="ACCEL_SIG, LEVEL_SIG") + "\n".join(lines)


def kernel_dir() -> Path:
    """Folder of the generated modules: ``$FRICCTL_CACHE/kernels`` (default ``~/.cache/fricctl``; a folder of
    this process where that is not private: :func:`fricctl.sim.batch.compiled.cache.trusted_root`)."""
    from fricctl.sim.batch.compiled.cache import trusted_root

    d = trusted_root() / "kernels"
    d.mkdir(parents=True, exist_ok=True, mode=0o700)
    return d


_SEAL = "# fricctl generated; sha256 of the rest: "


def _write_sealed(path: Path, src: str) -> None:
    """``src`` into ``path`` atomically, behind a first line with the SHA-256 of the rest (:func:`_sealed`)."""
    tmp = path.with_name(f"{path.name}.tmp-{os.getpid()}")
    tmp.write_text(f"{_SEAL}{hashlib.sha256(src.encode()).hexdigest()}\n{src}")
    os.replace(tmp, path)


def _sealed(path: Path, src_fn) -> None:
    """Make ``path`` hold the generated source (``src_fn()``) and nothing else: a missing file is written; a
    file whose seal does not match its text (partly written, edited, planted) is regenerated, with one line."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        _write_sealed(path, src_fn())
        return
    except (OSError, UnicodeDecodeError):
        text = ""
    head, _, rest = text.partition("\n")
    if head.startswith(_SEAL) and hashlib.sha256(rest.encode()).hexdigest() == head[len(_SEAL):]:
        return
    print(f"fricctl: the generated kernel {path} does not match its seal (changed or partly written): regenerated",
          file=sys.stderr)
    _write_sealed(path, src_fn())


def _import(path: Path):
    # numba's cache must be able to re-import the module by name, so the folder goes on sys.path
    if str(path.parent) not in sys.path:
        sys.path.append(str(path.parent))
    return importlib.import_module(path.stem)


def load(src: str):
    """Import generated source as a module of :func:`kernel_dir` (written once, by content hash; checked
    against its seal before the import)."""
    digest = hashlib.sha256(src.encode()).hexdigest()[:16]
    path = kernel_dir() / f"k_{digest}.py"
    _sealed(path, lambda: src)
    return _import(path)


@functools.lru_cache(maxsize=1)
def _inputs_digest() -> str:
    """SHA-256 (16 hex digits) of what a generated source is made from: this module, every module of
    fricctl/physics/ it evaluates over sympy (the friction models of fricctl/physics/models/ included: an edit
    of a model's law must not reuse a kernel generated from the old one), sympy's and Python's versions."""
    h = hashlib.sha256(f"{metadata.version('sympy')} {sys.version_info[:2]}".encode())
    physics = Path(fr.__file__).resolve().parent
    for path in [Path(__file__).resolve()] + sorted(physics.rglob("*.py")):
        h.update(path.relative_to(physics.parent).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()[:16]


def load_structure(key, source):
    """The generated module of one structure ``key``, named by the key and :func:`_inputs_digest`.

    The first process generates it (``source()``, sympy: about 0.4 s with sympy's import) and writes it
    once; every later process, pool workers included, imports it without running sympy."""
    digest = hashlib.sha256(f"{_inputs_digest()} {key!r}".encode()).hexdigest()[:16]
    path = kernel_dir() / f"s_{digest}.py"
    _sealed(path, source)
    return _import(path)


def physics(model: str, smoothing: fr.Smoothing, observer: bool, hard: bool, shape: tuple = ()):
    """Compiled ``(deriv, accel, level)`` of one structure; the slots the structure does not use are
    the placeholders of :mod:`fricctl.sim.batch.compiled.field`. ``shape``: the friction model's structure
    (GMS's ``(("elements", N),)``; empty for the others, whose keys stay as they were)."""
    key = (model, smoothing, observer, hard) + ((shape,) if shape else ())
    with _LOAD_LOCK:  # chunks may run in threads: one import of a generated module at a time
        return _physics(key, model, smoothing, observer, hard, shape)


def _physics(key, model, smoothing, observer, hard, shape=()):
    if key not in _LOADED:
        import fricctl.sim.batch.compiled.field as field  # noqa: PLR0402 (not through the package: no cycle)

        if hard:
            mod = load_structure(("hard", model), lambda: hard_source(model))
            _LOADED[key] = (field.no_deriv, mod.accel, mod.level)
        else:
            skey = ("smooth", model, smoothing, observer) + ((shape,) if shape else ())
            mod = load_structure(skey, lambda: deriv_source(model, smoothing, observer, shape))
            _LOADED[key] = (mod.deriv, field.no_accel, field.no_level)
    return _LOADED[key]


def jacobian(model: str, smoothing: fr.Smoothing, observer: bool, shape: tuple = ()):
    """Compiled ``jac(x, u, P, J)`` (:func:`jac_source`) of one smooth structure."""
    key = ("jac", model, smoothing, observer) + ((shape,) if shape else ())
    with _LOAD_LOCK:
        if key not in _LOADED:
            _LOADED[key] = load_structure(key, lambda: jac_source(model, smoothing, observer, shape)).jac
        return _LOADED[key]
