"""NOC: the power-series solution of the HJB equation to ``order`` (:mod:`fricctl.design.noc`), u = u(x)."""

from __future__ import annotations

from fricctl.errors import DesignError
from fricctl.experiment.controllers.feedback import FeedbackController


class NOCController(FeedbackController):
    """The polynomial policy u(x) of degree ``order`` (law code 2); a batch shares its policy."""

    name = "noc"
    law_code = 2  # the policy's monomial table
    keys_on_design = True
    zoh = False  # the policy keeps its continuous design
    #: design seconds of an order-5 policy in fricctl reproduce's estimate (it grows as order²)
    design_seconds = 1.0

    def design_estimate(self, c) -> float:
        return self.design_seconds * max(1.0, (getattr(c, "order", 3) / 5.0) ** 2)

    def policy(self, cfg, dm, Q, R, attrs: dict, groups: dict):
        import numpy as np

        from fricctl.design.noc import design as noc_design

        c = cfg.controller
        try:
            pol_obj = noc_design(dm.f, dm.states, dm.inputs, Q, R, c.order)
        except DesignError as exc:
            raise DesignError(f"controller: {exc}") from None
        attrs["order"] = int(c.order)
        # homogeneous coefficients per degree: /controller/u_terms/<d>/{exponents,coeffs}, V_terms
        for key, val in pol_obj.to_arrays().items():
            parts = key.split("/")
            if len(parts) == 3:
                groups.setdefault(f"{parts[0]}_terms", {}).setdefault(parts[1], {})[parts[2]] = np.asarray(val)
        return pol_obj


CONTROLLER = NOCController()
