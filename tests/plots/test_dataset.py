"""gearml.plots.dataset: the dataset overview figure."""

from matplotlib import image as mpimg

import gearml.plots.dataset as pd_plot
from gearml.plots.canvas import new_figure


def test_overview_written_with_labelled_axes(ci_root, tmp_path, monkeypatch):
    made = []

    def recorded(*a, **kw):                 # the figure the overview draws on, for its axes
        made.append(new_figure(*a, **kw))
        return made[-1]

    monkeypatch.setattr(pd_plot, "new_figure", recorded)
    out = pd_plot.plot_dataset_overview(ci_root / "datasets" / "ci", tmp_path / "overview.png")
    assert out == tmp_path / "overview.png" and not list(tmp_path.glob(".*tmp*"))
    assert mpimg.imread(out).shape[:2] == (750, 1040)        # 2 classes: (4 + 3.2 * 2) x 7.5 in at 100 dpi
    labels = {(a.get_xlabel(), a.get_ylabel()) for a in made[0].axes}
    assert ("", "recordings") in labels and ("speed (rpm)", "torque (N m)") in labels
    assert ("frequency (Hz)", "amplitude (m/s²)") in labels
    # the coverage maps: one colour scale for every class and one colour bar naming it
    cover = [a for a in made[0].axes if a.get_title().startswith("coverage")]
    assert len(cover) == 2 and len({a.images[0].get_clim() for a in cover}) == 1
    bars = [a for a in made[0].axes if a.get_ylabel() == "recordings per speed and torque"]
    assert len(bars) == 1 and cover[-1].images[0].colorbar.ax is bars[0]


def test_drawn_operating_points_are_binned(ci_root, tmp_path, monkeypatch):
    """A fleet draws a speed and torque per unit: thousands of distinct values. The coverage
    maps then count recordings in 8 x 8 equal bins of the ranges (a grid cell per distinct
    value, each with its count printed, would be millions of cells), and every recording is
    counted once."""
    import shutil

    import numpy as np
    import pandas as pd
    src = ci_root / "datasets" / "ci"
    copy = tmp_path / "drawn"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("features", "*.png"))
    man = pd.read_parquet(copy / "manifest.parquet")
    rng = np.random.default_rng(0)
    man["speed_rpm"] = rng.uniform(200, 600, len(man)).round(3)
    man["torque_nm"] = rng.uniform(5, 15, len(man)).round(3)
    man.to_parquet(copy / "manifest.parquet")
    made = []

    def recorded(*a, **kw):
        made.append(new_figure(*a, **kw))
        return made[-1]

    monkeypatch.setattr(pd_plot, "new_figure", recorded)
    pd_plot.plot_dataset_overview(copy, tmp_path / "overview.png")
    cover = [a for a in made[0].axes if a.get_title().startswith("coverage")]
    counts = [a.images[0].get_array() for a in cover]
    assert all(c.shape == (8, 8) for c in counts)
    assert sum(int(np.asarray(c).sum()) for c in counts) == len(man)
