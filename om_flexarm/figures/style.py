"""Figure creation and saving shared by every figure: no backend is selected, nothing global is changed.

Figures are ``matplotlib.figure.Figure`` objects with an Agg canvas of their own, so they render to files
headless whatever backend the user's session has chosen, and pyplot's global state is left alone.
"""
from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure


def new_figure(figsize, **kwargs) -> Figure:
    """A figure of ``figsize`` (inches) with its own Agg canvas."""
    fig = Figure(figsize=figsize, **kwargs)
    FigureCanvasAgg(fig)
    return fig


def save(fig: Figure, out_path, dpi: int = 120, tight: bool = True) -> Path:
    """Lay out and write ``fig`` to ``out_path``; returns the path."""
    if tight:
        fig.tight_layout()
    fig.savefig(out_path, dpi=dpi)
    return Path(out_path)
