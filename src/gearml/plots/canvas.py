"""The canvas every figure module draws on: a pyplot-free Agg figure and its PNG file, and
the colour scale of a dB map.

Figures are :class:`matplotlib.figure.Figure` objects with a ``FigureCanvasAgg`` attached
(no display, no global backend switch, nothing left open) and are written as PNGs of
exactly ``figsize · dpi`` pixels. :func:`db_colour_limits` fits a colour scale to the
levels drawn, :func:`colour_bar` labels it.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from typing import TYPE_CHECKING

import numpy as np

from gearml.common.checks import error, fail, positive_finite, require

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["colour_bar", "db_colour_limits", "new_figure", "png_path", "save_png"]


def new_figure(figsize, dpi) -> Figure:
    """An Agg :class:`~matplotlib.figure.Figure` of ``figsize`` (width, height) inches at ``dpi``.

    ValueError unless ``figsize`` is two positive finite numbers and ``dpi`` a positive
    finite number.
    """
    why = "must be two positive numbers (inches)"
    try:
        w, h = (float(v) for v in figsize)
    except (TypeError, ValueError):
        raise error("", "figsize", figsize, why) from None
    require(w > 0 and h > 0 and math.isfinite(w) and math.isfinite(h), "", "figsize", figsize, why)
    # matplotlib is imported here, not at module top: it costs about 0.4 s and 30 MiB, and
    # modules that only may draw (dataset generation and each of its worker processes, which
    # write one overview per dataset) import the plots package
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    fig = Figure(figsize=(w, h), dpi=positive_finite("", "dpi", dpi, "must be positive"))
    FigureCanvasAgg(fig)
    return fig


def png_path(path) -> Path:
    """``path`` as a :class:`~pathlib.Path`; ValueError unless it ends in ``.png``."""
    p = Path(os.fspath(path))
    if p.suffix.lower() != ".png":
        fail("", "path", str(path), "must end in .png")
    return p


def save_png(fig: Figure, path) -> Path:
    """Write ``fig`` to ``path`` (a ``.png``, parent folders created) at the figure's dpi."""
    p = png_path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, format="png", dpi=fig.dpi)
    return p


def db_colour_limits(levels_db, *, dynamic_range_db: float = 60.0,
                     floor_percentile: float = 2.0) -> tuple[float, float]:
    """``(vmin, vmax)`` of a colour scale fitted to the levels drawn (dB, any shape).

    ``vmax`` is the largest finite level (nothing saturates at the top); ``vmin`` the
    ``floor_percentile`` percentile of the finite levels (the noise floor then takes the
    darkest colours instead of the middle of the scale), but no more than
    ``dynamic_range_db`` below ``vmax``. Both lie within the levels' range; a constant map
    gets a 1 dB scale below its level. ValueError when no level is finite.
    """
    dr = positive_finite("", "dynamic_range_db", dynamic_range_db, "must be a positive number of dB")
    pct = float(floor_percentile)
    require(0.0 <= pct < 100.0, "", "floor_percentile", floor_percentile, "must lie in [0, 100)")
    v = np.asarray(levels_db, dtype=float).ravel()
    v = v[np.isfinite(v)]
    require(v.size > 0, "", "levels_db", "no finite level", "must hold a finite level")
    top = float(v.max())
    low = max(float(np.percentile(v, pct)), top - dr)
    return (low, top) if low < top else (top - 1.0, top)


def colour_bar(fig: Figure, mappable, ax, label: str, *, fontsize="x-small"):
    """A colour bar beside ``ax`` for ``mappable`` (an image or mesh), labelled ``label``
    (say the quantity, its unit and, for dB, the reference)."""
    cb = fig.colorbar(mappable, ax=ax, pad=0.02)
    cb.set_label(label, fontsize=fontsize)
    cb.ax.tick_params(labelsize=fontsize)
    return cb
