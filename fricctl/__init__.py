"""fricctl — batch experiments on friction compensation for a cart-pole.

Data flows one way: YAML → validated :class:`fricctl.experiment.config.Config` → plant (truth) + design
model → controller (+ compensator) → simulator → trajectory → metrics → HDF5 store → report.
"""

__version__ = "0.1.0"

#: Version of the HDF5 result layout; readers refuse files with another major version.
LAYOUT_VERSION = "1.0"
