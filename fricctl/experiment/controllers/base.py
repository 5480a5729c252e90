"""What a controller declares: its kind, how it is designed and built for the scipy engine, and whether
and how the batched engine runs it.

A controller is one object (an instance of a subclass of :class:`Controller`, one module per kind, found
by ``controller.kind`` in :mod:`fricctl.experiment.controllers.registry`), as a friction model is
(:mod:`fricctl.physics.models.base`). It declares:

* ``name`` (the config's ``controller.kind``) and ``feedback``: a state feedback designed on the design
  model (LQR, NOC), whose design is memoised per batch, whose cost metric weighs the state with its Q,
  and which needs the cart-pole;
* :meth:`Controller.design`: the data to store (:class:`ControllerInfo`: arrays, attributes, groups, the
  policy and the design model), and :meth:`Controller.block`: the block the engines run (None: u = 0);
* for the batched engine: ``batchable``, ``law_code`` (the integer the compiled law
  ``field.law_control`` takes: 0 none, 1 linear u = K x, 2 polynomial policy; the engine chooses it in
  ``fricctl/sim/batch/compiled/__init__.py``, which this declaration mirrors), ``keys_on_design`` (the
  batch shares one design, so rows key on it: the NOC policy) and :meth:`Controller.batch_structure`;
* for the config's checks: :meth:`Controller.check` (the plant it runs on), ``lqi`` (the design the
  ``integral`` compensator augments), ``zoh`` (designed on the ZOH model when the rig asks), ``unsampled``
  (why a sampled rig does not run it);
* :meth:`Controller.identification`: what an identification run of it feeds ``fricctl identify``, and
  :meth:`Controller.design_estimate`: its design time in ``fricctl reproduce``'s estimate.

``cfg`` below is a validated :class:`fricctl.experiment.config.Config` (read by attribute: this package
does not import the config models, so the config's checks can ask the registry).

Importing the registry imports no numpy, scipy or sympy (a declaration imports them in the method that
uses them): the CLI imports it at start-up, and ``fricctl`` (:mod:`fricctl.cli`) must set the BLAS thread
count before numpy is first imported, or the identification fit of a long AAD window
(:func:`fricctl.control.aad.identify`) runs multithreaded and moves at round-off
(``tests/test_api.py::test_import_fricctl_is_light``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the registry is imported by the config's checks: no sympy at import
    from fricctl.design.models import DesignModel


@dataclass
class ControllerInfo:
    """A designed controller's data to store (and the policy and design model its block uses)."""

    kind: str
    arrays: dict = field(default_factory=dict)  # A, B, K, P, Q, R, ...
    attrs: dict = field(default_factory=dict)  # order, design_model, smoothing, design_time, ...
    groups: dict = field(default_factory=dict)  # e.g. {"u_terms/3": {...}}
    policy: object = None
    design_model: "DesignModel | None" = None


class Controller:
    """Base class of the controller declarations (defaults: a controller the batched engine does not run)."""

    #: ``controller.kind``
    name: str = ""
    #: a state feedback designed on the design model (LQR, NOC)
    feedback: bool = False
    #: the batched engine runs it (sweeps run the others' points on the scipy engine)
    batchable: bool = False
    #: the compiled law's code (``field.law_control``); None: not batchable
    law_code: int | None = None
    #: rows of a batch share the design, so the batch key holds the design's hash
    keys_on_design: bool = False
    #: the design the ``integral`` compensator augments (LQI: ξ = ∫(p − p_ref) dt as a design state)
    lqi: bool = False
    #: ``rig.sampling.discretize: zoh`` designs it on the ZOH model (None: nothing designed to discretize)
    zoh: bool | None = None
    #: why a sampled rig does not run it (``""``: it runs sampled)
    unsampled: str = ""

    def design(self, cfg) -> ControllerInfo:
        """The data to store of the configured controller (nothing designed by default)."""
        return ControllerInfo(self.name)

    def block(self, cfg, info: ControllerInfo):
        """The controller block of the loop (None: u = 0)."""
        return None

    def batch_structure(self, cfg) -> tuple[int, str | None]:
        """(n_design, z_source) of the batch key: the design's state size (0: no feedback) and the z source."""
        return 0, None

    def check(self, cfg) -> str | None:
        """The config's cross-section condition on this controller (the plant it runs on), as the error
        message after ``controller:``; None when it holds."""
        return None

    def design_estimate(self, c) -> float:
        """Seconds of design time ``fricctl reproduce`` adds to a run's estimate (config section ``c``)."""
        return 0.0

    def identification(self, c) -> str:
        """What a block / locked-cart run of config section ``c`` feeds ``fricctl identify`` (``""``: nothing)."""
        return ""

    def __repr__(self) -> str:
        return f"<controller {self.name}>"
