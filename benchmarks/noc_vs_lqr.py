"""NOC vs LQR on the frictionless cart-pole: cost J and error energy per order.

Finds the edge of the LQR's domain of attraction in θ0 (bisection, ω0 = 0), then compares LQR
and NOC orders 3, 5, 7 from θ0 = 0.5232 (seed Fig. 1) and from just inside that edge.
Prints a table. Usage: python benchmarks/noc_vs_lqr.py
"""

from __future__ import annotations

import time

from fricctl.experiment.config import validate
from fricctl.experiment.run import run_experiment


def run(theta0, kind, order=1, t_final=20.0):
    ctrl = {"kind": kind, "design": {"model": "nominal"}}
    if kind == "noc":
        ctrl["order"] = order
    cfg = validate({"plant": {"friction": {"model": "none"}, "initial": {"theta": theta0}}, "controller": ctrl,
                    "simulation": {"t_final": t_final, "dt_save": 0.005, "max_wall_time": 60}})
    return run_experiment(cfg)


def doa_edge(kind, order=1, lo=0.3, hi=1.45, tol=2e-3):
    """Largest θ0 (bisection) from which the controller converges (ω0 = 0)."""
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        if run(mid, kind, order).metrics.get("converged"):
            lo = mid
        else:
            hi = mid
    return lo


def main():
    t0 = time.perf_counter()
    edges = {"lqr": doa_edge("lqr")}
    for o in (3, 5, 7):
        edges[f"noc{o}"] = doa_edge("noc", o)
    print("largest converging θ0 (rad), ω0 = 0, frictionless, Q = diag(10,100,1,1), R = 1:")
    for k, v in edges.items():
        print(f"  {k:6s} {v:.4f}")
    th_edge = edges["lqr"] - 0.01
    print()
    print(f"{'θ0':>7} {'controller':>10} {'status':>9} {'converged':>9} {'cost J':>10} {'V(x0)':>10} "
          f"{'∫p² dt':>10} {'∫θ² dt':>10}")
    for th in (0.5232, th_edge):
        for kind, order in (("lqr", 1), ("noc", 3), ("noc", 5), ("noc", 7)):
            r = run(th, kind, order)
            m = r.metrics
            name = "LQR" if kind == "lqr" else f"NOC {order}"
            print(f"{th:7.4f} {name:>10} {m['status']:>9} {str(m.get('converged')):>9} {m.get('cost', float('nan')):10.4f} "
                  f"{m.get('predicted_cost', float('nan')):10.4f} {m.get('ise_position', float('nan')):10.4f} "
                  f"{m.get('ise_angle', float('nan')):10.5f}")
    print(f"\n(total {time.perf_counter() - t0:.1f} s; solver DOP853 rtol 1e-8 atol 1e-10)")


if __name__ == "__main__":
    main()
