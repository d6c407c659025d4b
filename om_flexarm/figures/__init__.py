"""Figures: everything matplotlib (Figs 2-4 of recorded runs, filmstrip, animation, constraint-margin map; for
a spatial arm the 3-D filmstrip and animation and the margin map over the section's ring points).

Recordings are read by one reader, :mod:`om_flexarm.figures.recordings`.  No matplotlib backend is selected:
figures carry their own Agg canvas (:mod:`om_flexarm.figures.style`).
"""
from .arm_figures import arm_figures, arm_figures_of_recording
from .recordings import RecordingError, read_run, recorded_case, recorded_design, run_label
from .run_figures import plot_runs

__all__ = ["RecordingError", "arm_figures", "arm_figures_of_recording", "plot_runs", "read_run", "recorded_case",
           "recorded_design", "run_label"]
