"""Round trip of ``fricctl identify``: simulate the configs/identify experiments with known friction, add
the measurement errors of a real rig, identify, compare with the truth.

Run: ``python benchmarks/identify_roundtrip.py`` (``--coverage N`` adds the coverage study of N noisy
replicates of the static map route; ``--quick`` skips the break-away ramp, whose output-error fit is
the slow one).

Measurement model (applied to the simulated run, in this script, not in the loop):

* encoder quantisation of p: q = 2π · 0.01483 m / 4096 = 2.27e-5 m (a 4096-count encoder on the
  Quanser IP02's 14.83 mm motor pinion), p_meas = q · round((p + δ) / q) − δ with an encoder offset
  δ ~ U(0, q) per record (where the body starts between two counts is chance: without δ every replicate
  of a coverage study would share the same quantisation error);
* force noise: u_meas = u + N(0, σ_u²), σ_u = 0.01 N, independent per 2 ms sample.

The experiments run on the scipy event engine (LSODA for LuGre), the output-error fit on the numpy
RK4 of :mod:`fricctl.identify.dynamic`. Times are wall-clock on a shared machine: the load is printed.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
QUANTUM = 2 * np.pi * 0.01483 / 4096  # m per encoder count
FORCE_SD = 0.01  # N

TABLE1 = dict(F_c=0.431, F_s=0.844, v_s=0.105, F_v=3.0, sigma0=121.0, sigma1=70.0)
SECOND = dict(F_c=0.8, F_s=1.2, v_s=0.03, F_v=1.0, sigma0=2000.0, sigma1=40.0)
#: Forcing of the pre-sliding sinusoid per parameter set (amplitude below F_c; near the contact's resonance).
SINE = {"table1": dict(amplitude=0.3, frequency_hz=2.0), "second": dict(amplitude=0.6, frequency_hz=5.0)}
RAMP = {"table1": dict(rate=0.1, t_final=10.0), "second": dict(rate=0.15, t_final=9.0)}
BOUNDS = {"F_c": 0.02, "F_s": 0.02, "F_v": 0.02, "v_s": 0.10, "sigma0": 0.25, "sigma1": 0.25}


def simulate(config: str, model: str, params: dict, overrides=(), seed: int = 0,
             force_sd: float = FORCE_SD, quantum: float = QUANTUM) -> dict:
    """Run ``configs/identify/<config>.yaml`` with friction ``model``/``params``; return rig measurements."""
    from fricctl.experiment.config import load_config
    from fricctl.experiment.run import run_experiment

    sets = [f"plant.friction.model={model}"] + [f"plant.friction.{k}={v!r}" for k, v in params.items()
                                                 if k in _fields(model)] + list(overrides)
    cfg, _ = load_config(ROOT / "configs" / "identify" / f"{config}.yaml", sets)
    res = run_experiment(cfg)
    assert res.sim.status.value == "success", (config, res.sim.status, res.sim.message)
    return measure({"t": res.sim.t, "u": res.u, "p": res.sim.x[:, 0]}, seed, force_sd, quantum)


def _fields(model):
    from fricctl.identify.fitfile import MODEL_FIELDS

    return MODEL_FIELDS[model]


def write_csv(path: Path, data: dict) -> Path:
    cols = list(data)
    np.savetxt(path, np.column_stack([data[c] for c in cols]), delimiter=",", header=",".join(cols), comments="",
               fmt="%.10g")
    return path


def experiment_overrides(kind: str, set_name: str) -> list[str]:
    if kind == "presliding_sine":
        return [f"controller.{k}={v}" for k, v in SINE[set_name].items()]
    if kind == "breakaway_ramp":
        r = RAMP[set_name]
        return [f"controller.rate={r['rate']}", f"simulation.t_final={r['t_final']}"]
    return []


def roundtrip(model: str, set_name: str, records: tuple, tmp: Path, seed: int = 0, n_boot: int = 0):
    """Identify ``model`` from the staircase plus ``records``; return (identification, truth, seconds)."""
    from fricctl.identify.pipeline import identify

    true = TABLE1 if set_name == "table1" else SECOND
    paths = []
    for i, kind in enumerate(("staircase",) + tuple(records)):
        d = simulate(kind, model, true, experiment_overrides(kind, set_name), seed=seed + 101 * i)
        paths.append(write_csv(tmp / f"{model}_{set_name}_{kind}_{seed}.csv", d))
    t0 = time.perf_counter()
    ident = identify(paths, model, mass=1.0, n_boot=n_boot, seed=seed)
    return ident, true, time.perf_counter() - t0


def table_rows(ident, true: dict, label: str) -> list[str]:
    rows = []
    for step in ident.fits[ident.chosen].steps:
        st = step.fit.stats
        for i, n in enumerate(st.names):
            err = st.values[i] / true[n] - 1
            ok = "ok" if abs(err) <= BOUNDS[n] else "OUT"
            cover = "yes" if st.ci_low[i] <= true[n] <= st.ci_high[i] else "no"
            rows.append(f"| {label} | {n} | {true[n]:.6g} | {st.values[i]:.6g} | [{st.ci_low[i]:.5g}, {st.ci_high[i]:.5g}] "
                        f"| {100 * err:+.2f} % | {ok} | {cover} |")
    return rows


def _summary(rows: list, true: dict) -> dict:
    """Per parameter over the replicates: coverage of the 95 % intervals (and of the bootstrap ones), the
    estimates' mean error and scatter, the mean standard error and the median half-width (relative)."""
    out = {}
    for n in rows[0]:
        T = true[n]
        v = np.array([r[n]["value"] for r in rows])
        d = {"covered": float(np.mean([r[n]["lo"] <= T <= r[n]["hi"] for r in rows])),
             "mean_err": float(np.mean(v) / T - 1), "sd": float(np.std(v, ddof=1) / abs(T)),
             "mean_se": float(np.mean([r[n]["se"] for r in rows]) / abs(T)),
             "half_width": float(np.median([(r[n]["hi"] - r[n]["lo"]) / 2 for r in rows]) / abs(T))}
        if "boot" in rows[0][n]:
            d["boot_covered"] = float(np.mean([r[n]["boot"][0] <= T <= r[n]["boot"][1] for r in rows]))
            d["boot_half_width"] = float(np.median([(r[n]["boot"][1] - r[n]["boot"][0]) / 2 for r in rows]) / abs(T))
        out[n] = d
    return out


def _row(st) -> dict:
    out = {}
    for i, n in enumerate(st.names):
        out[n] = {"value": st.values[i], "lo": st.ci_low[i], "hi": st.ci_high[i], "se": st.stderr[i]}
        if st.bootstrap and n in st.bootstrap:
            out[n]["boot"] = st.bootstrap[n]
    return out


def coverage(n_rep: int, model="exponential", true=None, sd=0.005, n_boot: int = 0) -> dict:
    """Coverage of the static map route over n_rep noisy maps: {parameter: fraction covered} (see :func:`_summary`
    for ``full=True`` numbers: :func:`coverage_map`)."""
    return {n: d["covered"] for n, d in coverage_map(n_rep, model, true, sd, n_boot).items()}


def coverage_map(n_rep: int, model="exponential", true=None, sd=0.005, n_boot: int = 0) -> dict:
    """:func:`_summary` of n_rep noisy maps (24 points, σ_F = ``sd``) fitted with ``n_boot`` bootstrap replicates."""
    import fricctl.physics.friction as fr
    from fricctl.identify.static import fit_map

    true = true or {k: TABLE1[k] for k in ("F_c", "F_s", "v_s", "F_v")}
    v = np.concatenate([np.geomspace(0.005, 0.5, 12), -np.geomspace(0.005, 0.5, 12)])
    F0 = fr.static_friction(v, fr.FrictionParams(model=model, **true))
    rng = np.random.default_rng(2026)
    rows = [_row(fit_map(v, F0 + rng.normal(0, sd, v.size), model, n_boot=n_boot, seed=k).stats) for k in range(n_rep)]
    return _summary(rows, true)


def measure(clean: dict, seed: int, force_sd: float = FORCE_SD, quantum: float = QUANTUM) -> dict:
    """The rig's measurement of a noise-free simulated record (see the module docstring)."""
    rng = np.random.default_rng(seed)
    u, p = clean["u"].copy(), clean["p"].copy()
    if force_sd:
        u = u + rng.normal(0, force_sd, u.size)
    if quantum:
        delta = rng.uniform(0, quantum)
        p = quantum * np.round((p + delta) / quantum) - delta
    return {"t": clean["t"], "u": u, "p": p}


def coverage_series(n_rep: int, model: str, set_name: str, records: tuple, tmp: Path, n_boot: int = 0) -> dict:
    """Coverage of the time-series route: one noise-free simulation per experiment, n_rep measurement-noise
    draws (force noise, encoder offset), identify each (with ``n_boot`` bootstrap replicates); :func:`_summary`."""
    from fricctl.identify.pipeline import identify

    true = TABLE1 if set_name == "table1" else SECOND
    kinds = ("staircase",) + tuple(records)
    clean = {k: simulate(k, model, true, experiment_overrides(k, set_name), force_sd=0, quantum=0) for k in kinds}
    rows = []
    for rep in range(n_rep):
        paths = [write_csv(tmp / f"cov_{k}.csv", measure(clean[k], 1000 * rep + i)) for i, k in enumerate(kinds)]
        ident = identify(paths, model, mass=1.0, n_boot=n_boot, seed=rep)
        row = {}
        for step in ident.fits[model].steps:
            row.update(_row(step.fit.stats))
        rows.append(row)
    return _summary(rows, true)


def print_coverage(label: str, cov: dict, seconds: float) -> None:
    print(f"{label} ({seconds:.0f} s):")
    for n, d in cov.items():
        boot = (f"; bootstrap covered {100 * d['boot_covered']:.0f} %, half-width {100 * d['boot_half_width']:.3g} %"
                if "boot_covered" in d else "")
        print(f"  {n}: covered {100 * d['covered']:.0f} %, error mean {100 * d['mean_err']:+.3f} %, sd {100 * d['sd']:.3g} %, "
              f"mean se {100 * d['mean_se']:.3g} %, median half-width {100 * d['half_width']:.3g} %{boot}", flush=True)


def main(argv=None) -> int:
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the break-away ramp cases")
    ap.add_argument("--coverage", type=int, default=0, help="replicates of the coverage study (e.g. 50)")
    ap.add_argument("--bootstrap", type=int, default=0, help="bootstrap replicates per fit in the coverage study "
                    "(map and staircase routes)")
    ap.add_argument("--bootstrap-lugre", type=int, default=0, help="bootstrap replicates per LuGre fit (each is a "
                    "full output-error refit)")
    ap.add_argument("--only", default="", help="coverage: only the cases whose label contains this text")
    args = ap.parse_args(argv)
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (1/5/15 min)")
    print(f"rig: encoder q = {QUANTUM:.3g} m, force noise σ_u = {FORCE_SD:g} N, 2 ms samples")
    print("| model, set, records | parameter | true | fitted | 95 % interval | error | bound | covers |")
    print("|---|---|---|---|---|---|---|---|")
    cases = [("coulomb", "table1", ()), ("exponential", "table1", ()), ("exponential", "second", ()),
             ("lugre", "table1", ("presliding_sine",)), ("lugre", "second", ("presliding_sine",))]
    if not args.quick:
        cases += [("lugre", "table1", ("breakaway_ramp",)), ("lugre", "second", ("breakaway_ramp",))]
    times = []
    if args.only:
        cases = []
    with tempfile.TemporaryDirectory() as tmp:
        for model, set_name, recs in cases:
            ident, true, dt = roundtrip(model, set_name, recs, Path(tmp))
            label = f"{model}, {set_name}, staircase{''.join(' + ' + r for r in recs)}"
            print("\n".join(table_rows(ident, true, label)), flush=True)
            for step in ident.fits[ident.chosen].steps:
                for w in step.fit.stats.warnings:
                    print(f"|  | warning: {w} | | | | | | |")
            times.append((label, dt))
    print("\nfit times (identify() on the CSV files, wall clock):")
    for label, dt in times:
        print(f"  {label}: {dt:.2f} s")
    if args.coverage:
        t0 = time.perf_counter()
        if "map" in (args.only or "map"):
            print_coverage(f"coverage over {args.coverage} noisy maps (exponential, Table 1, σ_F = 0.005 N, "
                           f"bootstrap N = {args.bootstrap})", coverage_map(args.coverage, n_boot=args.bootstrap),
                           time.perf_counter() - t0)
        cases = [("exponential", "table1", ()), ("lugre", "table1", ("presliding_sine",)),
                 ("lugre", "second", ("presliding_sine",))]
        with tempfile.TemporaryDirectory() as tmp:
            for model, set_name, recs in cases:
                if args.only and args.only not in f"{model}, {set_name}":
                    continue
                t0 = time.perf_counter()
                nb = args.bootstrap if model != "lugre" else args.bootstrap_lugre
                cov = coverage_series(args.coverage, model, set_name, recs, Path(tmp), n_boot=nb)
                print_coverage(f"coverage over {args.coverage} measurement-noise draws ({model}, {set_name}, "
                               f"staircase{''.join(' + ' + r for r in recs)}, bootstrap N = {nb})", cov,
                               time.perf_counter() - t0)
    print(f"load: {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} (1/5/15 min)")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    sys.exit(main())
