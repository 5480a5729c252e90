"""fricctl — batch experiments on friction compensation for a cart-pole.

Data flows one way: YAML → validated :class:`fricctl.experiment.config.Config` → plant (truth) + design
model → controller (+ compensator) → simulator → trajectory → metrics → HDF5 store → report.

The Python API (docs/api.md) is available from here::

    import fricctl
    r = fricctl.run("configs/lqr_lugre.yaml", overrides=["simulation.t_final=5"])
    r.metrics["ise_position"], r.timeseries, r.plot()
    s = fricctl.sweep("configs/sweeps/sigmoid_a.yaml", "results/sweeps/sigmoid_a.h5")
    fricctl.load("results/sweeps/sigmoid_a.h5").table

Its names (:func:`run`, :func:`load`, :func:`sweep`, :class:`Run`, :class:`Sweep`) are imported on
first use, so ``import fricctl`` (and the CLI's start-up) does not import numpy, pandas or matplotlib.
"""

from fricctl.version import LAYOUT_VERSION, __version__

#: Names of the Python API, imported from :mod:`fricctl.api` when first used.
_API = ("Run", "Sweep", "run", "load")


def __getattr__(name: str):
    if name in _API:
        import fricctl.api

        return getattr(fricctl.api, name)
    if name == "sweep":  # the sub-package fricctl.sweep is callable: fricctl.sweep(definition, output, ...)
        import fricctl.sweep

        return fricctl.sweep
    raise AttributeError(f"module 'fricctl' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API) | {"sweep"})


__all__ = ["LAYOUT_VERSION", "__version__", "Run", "Sweep", "run", "load", "sweep"]
