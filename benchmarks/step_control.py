"""Why a 20 s LuGre DOA trajectory takes ~1450 Dormand–Prince steps: accepted / rejected steps, the
error component that limits the step, h·|λ| along the trajectory, and a PI step-size controller.

Run: ``python benchmarks/step_control.py`` (``--points 105 190 250 210 0``: indices into the 20 × 20
version of the map of benchmarks/speed.py, θ0 ∈ [−1.2, 1.2] × ω0 ∈ [−4, 4]).

The step control of the compiled kernel (:mod:`fricctl.sim.batch.compiled.engine`) is replayed in
Python on the same generated vector field and tableau: first step 1e-3 s, RMS error norm with the
scale atol + rtol·max(|x|, |x_new|), h_new = h·clip(0.9 err^(−1/5), 0.2, 5), h ≤ 0.1 s, the last
step cut to t_final. The replay's attempted-step count is printed beside the kernel's (``n_steps``)
for the same point, as a check that it is the same algorithm. At 12 accepted steps along each
trajectory the Jacobian (forward differences) gives the eigenvalue of largest modulus: h·|λ| near
3.3 (DP5's stability boundary on the negative real axis) means stability-limited steps, well below
it accuracy-limited ones. The PI controller is Gustafsson's as in Hairer's DOPRI5:
h_new = h·clip(0.9 err^(−α) err_prev^β, 0.2, 10), α = 0.2 − 0.75 β, no growth right after a rejection.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import speed  # noqa: E402  (the map's definition)

from fricctl.experiment.batching import controller_block, design_for  # noqa: E402
from fricctl.experiment.build import build_problem  # noqa: E402
from fricctl.sim.batch import BatchLoop, run_batch  # noqa: E402
from fricctl.sim.batch.compiled import codegen  # noqa: E402
from fricctl.sim.batch.compiled.tableau import A, B, E  # noqa: E402
from fricctl.sweep import load_sweep, resolve  # noqa: E402

NAMES = ("p", "theta", "v", "omega", "z")


def _field(prob):
    """x ↦ ẋ of a problem's closed loop (the generated field and the LQR law of the kernel)."""
    loop = BatchLoop([prob])
    R = loop.rows
    cols = [R.cp.M, R.cp.m, R.cp.l, R.cp.J, R.cp.g, R.cp.b_p, R.fp.F_c, R.fp.F_s, R.fp.v_s, R.fp.F_v,
            R.fp.sigma0, R.fp.sigma1, np.zeros(1), np.zeros(1), R.p_ref, R.k_obs]
    P = np.ascontiguousarray([float(np.asarray(c).reshape(-1)[0]) for c in cols])
    K, umax, n = R.K[:, 0], R.u_max[0], loop.n
    deriv, _, _ = codegen.physics(loop.model, loop.smoothing, False, False)
    out = np.zeros((7, n))

    def f(x):
        xd = x[:4].copy()
        xd[0] -= P[14]
        deriv(np.ascontiguousarray(x), float(np.clip(K @ xd, -umax, umax)), P, out, 6)
        return out[6].copy()

    return f, loop.initial_state()[:, 0].copy(), float(R.theta_bound[0]), float(R.pos_bound[0])


def replay(f, x, thb, pb, T=20.0, rtol=1e-5, atol=1e-7, pi_beta=None):
    """The kernel's step control on f from x; returns per attempted step (t, h, err, accepted, argmax
    component) and the accepted states."""
    t, h, k0 = 0.0, 1e-3, f(x)
    log, xs, err_prev, rejected_last = [], [], 1e-4, False
    while t < T - 1e-12 * 0.01:
        hh = min(h, T - t)
        last = hh == T - t
        ks = [k0]
        for s in range(1, 6):
            ks.append(f(x + hh * sum(A[s, j] * ks[j] for j in range(s))))
        xn = x + hh * sum(B[j] * ks[j] for j in range(6))
        ks.append(f(xn))
        comp = (hh * sum(E[j] * ks[j] for j in range(7)) / (atol + rtol * np.maximum(abs(x), abs(xn)))) ** 2
        err = float(np.sqrt(comp.mean()))
        if pi_beta is None:
            fac = 5.0 if err == 0 else min(5.0, max(0.2, 0.9 * err ** -0.2))
        elif err > 1:
            fac = max(0.2, 0.9 * err ** -0.2)
        else:
            fac = 10.0 if err == 0 else min(10.0, max(0.2, 0.9 * err ** -(0.2 - 0.75 * pi_beta) * err_prev ** pi_beta))
            fac = min(fac, 1.0) if rejected_last else fac
        log.append((t, hh, err, err <= 1, int(np.argmax(comp))))
        if err > 1:
            h, rejected_last = hh * fac, True
            continue
        err_prev, rejected_last = max(err, 1e-4), False
        x, t, k0 = xn, t + hh, ks[6]
        xs.append(x)
        if abs(x[1]) >= thb or abs(x[0]) >= pb:
            break
        if not last or hh >= h:
            h = min(0.1, hh * fac)
    return np.array(log), np.array(xs)


def jac_max_eig(f, x):
    J = np.zeros((x.size, x.size))
    f0 = f(x)
    for k in range(x.size):
        d = 1e-7 * max(1.0, abs(x[k]))
        xp = x.copy()
        xp[k] += d
        J[:, k] = (f(xp) - f0) / d
    ev = np.linalg.eigvals(J)
    return ev[np.argmax(abs(ev))]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, nargs="*", default=[105, 190, 250, 210, 0])
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as td:
        spec = speed.sweep_yaml(Path(td) / "doa20.yaml", np.linspace(-1.2, 1.2, 20), np.linspace(-4.0, 4.0, 20))
        grid = resolve(load_sweep(spec))
    print("rtol 1e-5, atol 1e-7, 20 s; the kernel's step control replayed (I: as the kernel; PI: beta 0.04)")
    for i in a.points:
        cfg = grid.configs[i]
        prob = build_problem(cfg, controller_block(cfg, design_for(cfg)))
        kernel_steps = int(run_batch([prob], rtol=1e-5, atol=1e-7).n_steps[0])
        f, x0, thb, pb = _field(prob)
        log, xs = replay(f, x0, thb, pb)
        ok = log[:, 3] == 1
        pi, _ = replay(f, x0, thb, pb, pi_beta=0.04)
        lim = np.bincount(log[ok, 4].astype(int), minlength=5) / ok.sum()
        late = ok & (log[:, 0] >= 2.0)
        v = grid.values[i]
        print(f"\npoint {i} (theta0 {v['plant.initial.theta']:+.3f}, omega0 {v['plant.initial.omega']:+.3f}): "
              f"kernel {kernel_steps} attempted steps; replay {len(log)} = {ok.sum()} accepted + {(~ok).sum()} "
              f"rejected ({(~ok).mean():.0%}), t_end {log[-1, 0] + log[-1, 1]:.2f} s; PI {len(pi)} = "
              f"{int(pi[:, 3].sum())} + {int((pi[:, 3] == 0).sum())}")
        print("  error component limiting accepted steps: " + ", ".join(f"{n} {p:.0%}" for n, p in zip(NAMES, lim)))
        if late.any():
            print(f"  mean accepted h after t = 2 s: {log[late, 1].mean():.4f} s; final state "
                  + " ".join(f"{n} {x:+.3g}" for n, x in zip(NAMES, xs[-1])))
        acc_idx = np.flatnonzero(ok)
        hl = []
        for k in np.linspace(0, len(xs) - 2, 12).astype(int):
            lam = jac_max_eig(f, xs[k])
            hl.append(f"{log[acc_idx[k + 1], 1] * abs(lam):.2f}")
        print("  h·|λ_max| at 12 accepted steps: " + " ".join(hl) + "  (DP5 stability boundary ≈ 3.3)")


if __name__ == "__main__":
    main()
