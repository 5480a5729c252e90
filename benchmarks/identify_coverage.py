"""Coverage of the static-map intervals when a parameter's true value sits at or near its bound.

Run: ``python benchmarks/identify_coverage.py [--trials 50] [--bootstrap 200] [--only NAME]``.

Each scenario is a friction map generated from known parameters (24 speeds, 5 mm/s to 0.5 m/s, each
forward and backward, as the staircase; Gaussian force noise σ_F), fitted ``--trials`` times with
fresh noise. For every parameter the table gives, per kind of 95 % interval, the share of trials whose
interval covers the true value ("cov") and the share whose interval leaves the parameter's physical
range ("out", e.g. a lower end below F_c = 0 or v_s < 0; an end *at* the bound of an open range,
v_s > 0, is the truncation "at bound" and is inside its closure):

* **linearised**: θ̂ ± t_{0.975, n−p} se, se from s²(JᵀJ)⁻¹ (what fricctl reported before);
* **profile**: the profile-likelihood interval of every parameter (``--intervals profile``);
* **bootstrap**: residual-bootstrap percentile interval (``--bootstrap N``);
* **reported**: what ``fricctl identify`` reports by default (``--intervals auto``: linearised, but
  the profile interval for a parameter at or near its bound).

The target (issue 23, item 4): the reported interval covers the near-bound parameter in ≥ 90 % of
≥ 50 trials and never leaves the physical range. The machine load is printed (wall times depend on it).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

SPEEDS = np.concatenate([np.geomspace(0.005, 0.5, 12), -np.geomspace(0.005, 0.5, 12)])
T1 = dict(F_c=0.431, F_s=0.844, v_s=0.105, F_v=3.0)
#: name: (model, true parameters, σ_F [N], the parameter near its bound, what it shows)
SCENARIOS = {
    "F_c = 0 (at bound)": ("exponential", dict(T1, F_c=0.0), 0.005, "F_c", "Coulomb level zero: the issue's F_c"),
    "F_c = 1 se": ("exponential", dict(T1, F_c=0.006), 0.005, "F_c", "Coulomb level one standard error above 0"),
    "F_s − F_c = 5 mN": ("exponential", dict(T1, F_s=T1["F_c"] + 0.005), 0.005, "F_s",
                         "a Stribeck drop of one σ_F: F_s near F_c, v_s barely determined"),
    "v_s = 3 mm/s": ("exponential", dict(T1, v_s=0.003), 0.005, "v_s",
                     "the drop below the slowest speed: v_s near 0 (the issue's v_s interval)"),
    "coulomb, F_v = 0.01": ("coulomb", dict(F_c=0.431, F_v=0.01), 0.005, "F_v", "a linear model near its bound"),
}
KINDS = ("linearised", "profile", "bootstrap", "reported")


def trial(model: str, true: dict, sd: float, seed: int, n_boot: int) -> dict:
    """Intervals of one noisy map: {kind: {parameter: (low, high)}}, and the ranges."""
    import fricctl.physics.friction as fr
    from fricctl.identify.static import fit_map

    rng = np.random.default_rng(seed)
    F = fr.static_friction(SPEEDS, fr.FrictionParams(model=model, **true)) + rng.normal(0, sd, SPEEDS.size)
    auto = fit_map(SPEEDS, F, model).stats
    prof = fit_map(SPEEDS, F, model, intervals="profile", n_boot=n_boot, seed=seed).stats
    out = {"linearised": dict(zip(auto.names, zip(auto.lin_low, auto.lin_high))),
           "profile": dict(zip(prof.names, zip(prof.ci_low, prof.ci_high))),
           "reported": dict(zip(auto.names, zip(auto.ci_low, auto.ci_high))),
           "ranges": dict(zip(auto.names, auto.ranges)), "at_bound": dict(zip(auto.names, auto.at_bound))}
    if n_boot:
        out["bootstrap"] = {n: prof.bootstrap[n] for n in prof.names}
    return out


def study(name: str, trials: int, n_boot: int) -> tuple[list, float]:
    """Rows of the table for one scenario, and its wall time."""
    model, true, sd, _, _ = SCENARIOS[name]
    t0 = time.perf_counter()
    runs = [trial(model, true, sd, 1000 + k, n_boot) for k in range(trials)]
    rows = []
    for n in runs[0]["linearised"]:
        T = true[n]
        cells = []
        for kind in KINDS:
            if kind not in runs[0]:
                cells.append("–")
                continue
            ivs = [r[kind][n] for r in runs]
            cov = np.mean([lo <= T <= hi for lo, hi in ivs])
            out = np.mean([lo < r["ranges"][n][0] or hi > r["ranges"][n][1] for (lo, hi), r in zip(ivs, runs)])
            cells.append(f"{100 * cov:.0f} % / {100 * out:.0f} %")
        at = np.mean([r["at_bound"][n] is not None for r in runs])
        rows.append(f"| {name} | {n} = {T:g} | {100 * at:.0f} % | " + " | ".join(cells) + " |")
    return rows, time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--bootstrap", type=int, default=200, help="bootstrap replicates per trial (0: none)")
    ap.add_argument("--only", default="", help="only the scenarios whose name contains this text")
    args = ap.parse_args(argv)
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1/5/15 min); {args.trials} trials per scenario, "
          f"24-point maps, bootstrap N = {args.bootstrap}")
    print("coverage of the true value / share of intervals leaving the physical range, per kind of 95 % interval")
    print("| scenario | parameter (true) | at bound | linearised | profile | bootstrap | reported (auto) |")
    print("|---|---|---|---|---|---|---|")
    times = []
    for name in SCENARIOS:
        if args.only and args.only not in name:
            continue
        rows, dt = study(name, args.trials, args.bootstrap)
        print("\n".join(rows), flush=True)
        times.append((name, dt))
    print("\nwall time per scenario: " + "; ".join(f"{n} {dt:.0f} s" for n, dt in times))
    print(f"load: {' '.join(f'{x:.2f}' for x in os.getloadavg())} (1/5/15 min)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
