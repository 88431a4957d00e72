"""gearml.plots.canvas: the pyplot-free Agg figure and its PNG of figsize x dpi pixels."""

import numpy as np
import pytest
from matplotlib import image as mpimg
from matplotlib.backends.backend_agg import FigureCanvasAgg

from gearml.plots.canvas import new_figure, png_path, save_png


def test_figure_written_at_figsize_times_dpi(tmp_path):
    fig = new_figure((3, 2), 50)
    assert isinstance(fig.canvas, FigureCanvasAgg)
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1])
    ax.set_xlabel("time (s)")
    p = save_png(fig, tmp_path / "a" / "b" / "fig.PNG")          # parents created, suffix any case
    assert p.is_file() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert mpimg.imread(p).shape[:2] == (100, 150)                 # (2 * 50, 3 * 50) pixels


@pytest.mark.parametrize("figsize,dpi", [((0, 2), 100), ((3, -1), 100), ((3, float("inf")), 100),
                                         ((3,), 100), ("ab", 100), (None, 100), ((3, 2), 0),
                                         ((3, 2), float("nan"))])
def test_bad_size_or_dpi_raise(figsize, dpi):
    with pytest.raises(ValueError, match="figsize|dpi"):
        new_figure(figsize, dpi)


def test_png_path_needs_the_png_suffix(tmp_path):
    assert png_path(str(tmp_path / "x.png")) == tmp_path / "x.png"
    for bad in ("x.jpg", "x", "x.png.txt"):
        with pytest.raises(ValueError, match="must end in .png"):
            png_path(tmp_path / bad)
    with pytest.raises(ValueError, match="must end in .png"):
        save_png(new_figure((1, 1), 10), tmp_path / "x.pdf")
    assert not (tmp_path / "x.pdf").exists()


def test_db_colour_limits_fit_the_levels():
    from gearml.plots.canvas import db_colour_limits
    levels = np.r_[np.linspace(-20.0, 0.0, 981), np.full(19, -200.0)]    # a few very low cells
    lo, hi = db_colour_limits(levels, dynamic_range_db=60.0)
    assert hi == 0.0 and lo == pytest.approx(np.percentile(levels, 2.0))  # the floor, not -60
    assert levels.min() <= lo < hi <= levels.max() and lo > -21.0
    # never deeper than dynamic_range_db; NaN and -inf cells ignored
    assert db_colour_limits(np.r_[np.linspace(-100, 0, 100), np.nan, -np.inf], dynamic_range_db=30) == (-30.0, 0.0)
    assert db_colour_limits(np.full(5, 3.0)) == (2.0, 3.0)               # a constant map: 1 dB
    with pytest.raises(ValueError, match="levels_db"):
        db_colour_limits([np.nan])
    with pytest.raises(ValueError, match="dynamic_range_db"):
        db_colour_limits([1.0, 2.0], dynamic_range_db=0)
