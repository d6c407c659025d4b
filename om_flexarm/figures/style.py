"""Figure creation and saving shared by every figure: no backend is selected, nothing global is changed.

Figures are ``matplotlib.figure.Figure`` objects with an Agg canvas of their own, so they render to files
headless whatever backend the user's session has chosen, and pyplot's global state is left alone.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image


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


def save_rgb(fig: Figure, out_path, dpi: int = 100) -> Path:
    """Write ``fig`` (laid out by its own engine) as a PNG without an alpha channel (opaque figures: the same
    picture, about a tenth smaller than matplotlib's RGBA file); returns the path."""
    fig.set_dpi(dpi)
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    Image.fromarray(rgba[..., :3]).save(out_path, format="PNG", optimize=True)
    return Path(out_path)
