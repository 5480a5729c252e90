"""``fricctl identify``: friction parameters from measured data, with their uncertainty (docs/identify.md).

:func:`identify` (in :mod:`fricctl.identify.pipeline`) reads the data (:mod:`~fricctl.identify.data`),
fits the static map (:mod:`~fricctl.identify.static`) and, for time series, the dynamic part
(:mod:`~fricctl.identify.dynamic`), with the statistics of :mod:`~fricctl.identify.uncertainty` and the
model choice of :mod:`~fricctl.identify.select`; GMS's element stiffnesses by
:mod:`~fricctl.identify.gms` (NNLS on the play operators of :mod:`~fricctl.identify.maxwell`);
:mod:`~fricctl.identify.fitfile` writes FIT.yaml.
"""
