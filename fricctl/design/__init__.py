"""Controller design: design models (symbolic), LQR (Riccati) and the NOC (fricctl.design.noc)."""

from fricctl.design.lqr import lqr
from fricctl.design.models import DesignModel, cartpole_design_model

__all__ = ["lqr", "DesignModel", "cartpole_design_model"]
