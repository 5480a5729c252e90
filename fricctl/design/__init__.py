"""Controller design: design models (symbolic), LQR (Riccati) and the NOC (fricctl.noc)."""

from .lqr import lqr
from .models import DesignModel, cartpole_design_model

__all__ = ["lqr", "DesignModel", "cartpole_design_model"]
