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
