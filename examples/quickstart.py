"""fricctl from Python: run a config, read its metrics and time series, save a figure, export the controller.

    python examples/quickstart.py [FOLDER]

FOLDER (default: a new temporary folder) receives the figure, the result file and the controller
export. The run is the same as

    fricctl run configs/lqr_lugre.yaml --set simulation.t_final=5 -o FOLDER/lqr_lugre.h5
"""

import sys
import tempfile
from pathlib import Path

import fricctl

CONFIG = Path(__file__).resolve().parent.parent / "configs" / "lqr_lugre.yaml"
OVERRIDES = ["simulation.t_final=5"]


def main(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    r = fricctl.run(CONFIG, overrides=OVERRIDES, output=folder / "lqr_lugre.h5")
    print(f"run {r.name}: {r.solver['status']} ({r.solver['message']}), {len(r.timeseries)} samples")
    for key in ("stabilized", "ise_position", "ise_angle", "cost", "control_energy", "stuck_fraction"):
        print(f"  {key:<16} {r.metrics[key]!r}")

    ts = r.timeseries  # pandas DataFrame, index t [s]; units in ts.attrs["units"]
    print(f"  {'max |theta|':<16} {ts['theta'].abs().max():.4g} {ts.attrs['units']['theta']}")
    print(f"  {'gains K':<16} {r.controller.K[0].round(3).tolist()} (u = K x)")

    fig = r.plot()
    fig.savefig(folder / "lqr_lugre.png", dpi=100)
    r.export("c", folder / "lqr_lugre.h")
    print(f"written {folder / 'lqr_lugre.png'}, {folder / 'lqr_lugre.h5'}, {folder / 'lqr_lugre.h'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path(tempfile.mkdtemp(prefix="fricctl-quickstart-")))
