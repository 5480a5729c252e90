"""The report's figures, each written as PNG and SVG: time series, the AAD compensator, sweeps."""

from fricctl.report.figures.aad import plot_aad
from fricctl.report.figures.base import FigureOut
from fricctl.report.figures.block import plot_block
from fricctl.report.figures.grid import plot_grid
from fricctl.report.figures.sweeps import plot_convergence, plot_doa, plot_robustness, plot_sweep, sweep_incomplete
from fricctl.report.figures.timeseries import claim_figures, plot_error_energy, plot_timeseries

__all__ = ["FigureOut", "plot_timeseries", "plot_error_energy", "claim_figures", "plot_aad", "plot_block", "plot_sweep",
           "plot_convergence", "plot_grid", "plot_robustness", "plot_doa", "sweep_incomplete"]
