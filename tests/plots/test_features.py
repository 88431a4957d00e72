"""Feature figures write readable PNGs of the expected pixel size; bad inputs raise ValueError."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import image as mpimg

from gearml.features.tsa import time_synchronous_average
from gearml.plots.features import (
    plot_order_map,
    plot_rpm_frequency_map,
    plot_rpm_frequency_waterfall,
    plot_spectrograms,
    plot_tsa,
)

FS = 10_000.0


def _read_png(path):
    assert path.exists() and path.stat().st_size > 1000
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    img = mpimg.imread(path)
    assert img[..., :3].std() > 0.05  # something was drawn
    return img


def _signal(rpm, pitted, duration_s=1.0, seed=0):
    t = np.arange(int(duration_s * FS)) / FS
    theta = 2 * np.pi * rpm / 60 * t
    x = np.sin(19 * theta) + 0.2 * np.sin(38 * theta) + 0.05 * np.random.default_rng(seed).standard_normal(t.size)
    if pitted:
        x = x + 2 * np.exp(-(((np.mod(theta, 2 * np.pi) - 1) / 0.02) ** 2)) * np.sin(2 * np.pi * 3000 * t)
    return x


@pytest.fixture
def paper_set():
    """Healthy at 100 rpm, pitted at 100/300/500 rpm (seed paper Figs. 11, 12, 19, 20)."""
    return [("healthy", _signal(100, False), FS, 100.0)] + [
        ("pitted 25 %", _signal(r, True, seed=i), FS, float(r)) for i, r in enumerate((100, 300, 500))
    ]


def test_spectrograms_png(tmp_path, paper_set):
    out = plot_spectrograms(paper_set, tmp_path / "s" / "spec.png", f_max_hz=4000, ncols=2,
                            panel_size_in=(5, 3), dpi=80, title="Fig. 11 style")
    img = _read_png(out)
    assert img.shape[:2] == (int((2 * 3 + 0.4) * 80), 2 * 5 * 80)


def test_waterfall_png(tmp_path, paper_set):
    out = plot_rpm_frequency_waterfall(paper_set, tmp_path / "wf.png", f_max_hz=2000, n_slices=12,
                                       panel_size_in=(4, 3.5), dpi=60, title=None)
    assert _read_png(out).shape[:2] == (int(2 * 3.5 * 60), 2 * 4 * 60)


def test_rpm_frequency_map_png_ramp_and_constant(tmp_path, paper_set):
    t = np.arange(int(2 * FS)) / FS
    rpm = 300 + 300 * t / 2
    x = np.sin(19 * 2 * np.pi * (300 / 60 * t + 0.5 * 300 / 60 / 2 * t**2))
    out = plot_rpm_frequency_map([("ramp", x, FS, rpm), paper_set[0]], tmp_path / "map.png",
                                 rpm_bins=20, ncols=3, panel_size_in=(4, 3), dpi=50, title=None)
    assert _read_png(out).shape[:2] == (150, 400)  # ncols is capped at the number of panels


def test_order_map_png(tmp_path):
    t = np.arange(int(2 * FS)) / FS
    rpm = 300 + 300 * t / 2
    x = np.sin(19 * 2 * np.pi * (300 / 60 * t + 0.5 * 300 / 60 / 2 * t**2))
    out = plot_order_map(x, FS, rpm, tmp_path / "om.png", max_order=60, mark_orders=[19, 38],
                         figsize=(6, 4), dpi=50)
    assert _read_png(out).shape[:2] == (200, 300)


def test_tsa_png(tmp_path):
    x = _signal(500, True, duration_s=2.0)
    res = time_synchronous_average(x, FS, rev_times_s=np.arange(16) * 0.12)
    out = plot_tsa(res.tsa, 19, tmp_path / "tsa.png", figsize=(6, 5), dpi=50)
    assert _read_png(out).shape[:2] == (250, 300)
    out = plot_tsa(res.tsa, 19, tmp_path / "tsa_rad.png", angle_unit="rad", figsize=(6, 5), dpi=50)
    assert _read_png(out).shape[:2] == (250, 300)


@pytest.mark.parametrize(
    "recs",
    [
        [],
        "healthy",
        [("healthy", np.ones(1000), FS)],  # not a 4-tuple
        [("healthy", np.ones(100), FS, 100.0)],  # shorter than one window
        [("healthy", np.r_[np.ones(1000), np.nan], FS, 100.0)],
        [("healthy", np.ones(1000), -FS, 100.0)],
        [("healthy", np.ones(1000), FS, 0.0)],
        [("healthy", np.ones(1000), FS, np.ones(10))],
        [("healthy", np.ones((2, 1000)), FS, 100.0)],
    ],
)
def test_recording_plots_bad_inputs(tmp_path, recs):
    for fn in (plot_spectrograms, plot_rpm_frequency_waterfall, plot_rpm_frequency_map):
        with pytest.raises(ValueError):
            fn(recs, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_other_bad_inputs(tmp_path, paper_set):
    with pytest.raises(ValueError, match="png"):
        plot_spectrograms(paper_set, tmp_path / "spec.jpg")
    with pytest.raises(ValueError, match="dynamic_range_db"):
        plot_spectrograms(paper_set, tmp_path / "bad.png", dynamic_range_db=0)
    with pytest.raises(ValueError, match="ncols"):
        plot_spectrograms(paper_set, tmp_path / "bad.png", ncols=0)
    with pytest.raises(ValueError, match="n_slices"):
        plot_rpm_frequency_waterfall(paper_set, tmp_path / "bad.png", n_slices=0)
    with pytest.raises(ValueError, match="rpm"):
        plot_order_map(np.ones(20000), FS, -300.0, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="teeth"):
        plot_tsa(np.ones(64), 40, tmp_path / "bad.png")
    with pytest.raises(ValueError, match="angle_unit"):
        plot_tsa(np.ones(256), 19, tmp_path / "bad.png", angle_unit="grad")
    with pytest.raises(ValueError, match="figsize"):
        plot_tsa(np.sin(19 * np.linspace(0, 2 * np.pi, 256)), 19, tmp_path / "bad.png", figsize=(0, 3))
    assert not (tmp_path / "bad.png").exists()


# --------------------------------------------------------------------------------------------
# what the figures show, read from their matplotlib objects
# --------------------------------------------------------------------------------------------
@pytest.fixture
def drawn(monkeypatch):
    """The figures the feature plots draw on (each call appends its Figure)."""
    import gearml.plots.features as mod
    made = []

    def recorded(*a, **kw):
        made.append(mod_new_figure(*a, **kw))
        return made[-1]

    mod_new_figure = mod.new_figure
    monkeypatch.setattr(mod, "new_figure", recorded)
    return made


def _maps(fig):
    """(axes, QuadMesh, colour-bar label) of every panel with a colour map."""
    out = []
    for ax in fig.axes:
        for coll in ax.collections:
            if hasattr(coll, "get_clim") and coll.get_array() is not None and coll.colorbar is not None:
                out.append((ax, coll, coll.colorbar.ax.get_ylabel()))
    return out


def _grid_of(mesh):
    """(levels rows x columns, x of the column centres, y of the row centres) of a QuadMesh."""
    edges = mesh.get_coordinates()
    A = np.asarray(mesh.get_array()).reshape(edges.shape[0] - 1, edges.shape[1] - 1)
    x, y = edges[0, :, 0], edges[:, 0, 1]
    return A, 0.5 * (x[1:] + x[:-1]), 0.5 * (y[1:] + y[:-1])


def test_spectrogram_panels_have_db_colour_bars_fitted_to_the_data_and_titles_said_once(tmp_path, paper_set, drawn):
    diff = ("pitted − healthy", paper_set[1][1] - paper_set[0][1], FS, 100.0)
    plot_spectrograms([*paper_set[:2], diff], tmp_path / "s.png", ncols=3, shared_scale=[0, 0, 1],
                      title="spectra")
    panels = _maps(drawn[0])
    assert len(panels) == 3
    titles = [ax.get_title() for ax, *_ in panels]
    assert titles == ["healthy (100 rpm)", "pitted 25 % (100 rpm)", "pitted − healthy (100 rpm)"]
    groups = ([0, 1], [0, 1], [2])
    for (ax, mesh, label), group in zip(panels, groups):
        assert label == "Magnitude (dB re 1 m/s²)"
        assert (ax.get_xlabel(), ax.get_ylabel()) == ("Time (s)", "Frequency (Hz)")
        lo, hi = mesh.get_clim()
        data = np.concatenate([np.asarray(panels[g][1].get_array()).ravel() for g in group])
        # within the levels of its scale group: the top is their maximum, the floor their 2nd
        # percentile or 60 dB (dynamic_range_db) under the top, whichever is higher
        assert data.min() <= lo < hi == pytest.approx(data.max())
        assert lo == pytest.approx(max(np.percentile(data, 2), hi - 60.0))
    # the two recordings share one scale (the louder one's maximum), the difference has its own
    assert panels[0][1].get_clim() == panels[1][1].get_clim() != panels[2][1].get_clim()
    top = max(np.asarray(m.get_array()).max() for _, m, _ in panels[:2])
    assert panels[0][1].get_clim()[1] == pytest.approx(top)
    assert "Kaiser window 256 samples (25.6 ms), β = 5" in drawn[0]._suptitle.get_text()
    # a label that gives the speed already is not repeated
    plot_spectrograms([("healthy 300 rpm", paper_set[0][1], FS, 300.0)], tmp_path / "t.png")
    assert _maps(drawn[1])[0][0].get_title() == "healthy 300 rpm"
    with pytest.raises(ValueError, match="shared_scale"):
        plot_spectrograms(paper_set, tmp_path / "bad.png", shared_scale=[0, 1])


def test_rpm_frequency_map_of_a_run_up_has_speed_on_y_and_a_db_colour_bar(tmp_path, drawn):
    t = np.arange(int(2 * FS)) / FS
    rpm = 300 + 300 * t / 2
    x = np.sin(19 * 2 * np.pi * (300 / 60 * t + 0.5 * 300 / 60 / 2 * t**2))
    plot_rpm_frequency_map([("ramp", x, FS, rpm)], tmp_path / "map.png", unit="g")
    (ax, mesh, label), = _maps(drawn[0])
    assert (ax.get_xlabel(), ax.get_ylabel(), label) == ("Frequency (Hz)", "Speed (rpm)", "RMS amplitude (dB re 1 g)")
    assert ax.get_title() == "ramp (300-600 rpm)"
    lo, hi = mesh.get_clim()
    data = np.asarray(mesh.get_array())
    assert data.min() <= lo < hi == pytest.approx(data.max())
    # the mesh order: its line runs from 19 x 300/60 = 95 Hz to 190 Hz over the rows
    A, f, _ = _grid_of(mesh)
    assert f[np.argmax(A[0])] == pytest.approx(95, abs=40) and f[np.argmax(A[-1])] == pytest.approx(190, abs=40)


def test_order_map_fits_the_scale_says_the_frame_speeds_and_shows_the_difference(tmp_path, drawn):
    from gearml.features.spectral import rpm_order_map
    t = np.arange(int(4 * FS)) / FS
    rpm = 100 + 400 * t / 4
    theta = 2 * np.pi * (100 / 60 * t + 0.5 * 400 / 60 / 4 * t**2)
    healthy = np.sin(19 * theta) + 0.01 * np.random.default_rng(0).standard_normal(t.size)
    pitted = healthy + 0.3 * np.sin(20 * theta)              # a sideband the fault adds
    plot_order_map(pitted, FS, rpm, tmp_path / "om.png", reference=healthy, label="pitted",
                   reference_label="healthy", max_order=60, mesh_order=19, figsize=(10, 4), dpi=50)
    panels = _maps(drawn[0])
    assert [ax.get_title() for ax, *_ in panels] == ["pitted", "pitted − healthy"]
    m = rpm_order_map(pitted, FS, rpm, max_order=60)
    title = drawn[0]._suptitle.get_text()
    assert f"frames centred at {m.rpm.min():.0f}-{m.rpm.max():.0f} rpm" in title and "100-500 rpm run" in title
    for ax, mesh, label in panels:
        assert label == "RMS amplitude (dB re 1 m/s²)" and ax.get_ylabel().startswith("Speed")
        data = np.asarray(mesh.get_array())
        lo, hi = mesh.get_clim()
        assert data.min() <= lo < hi == pytest.approx(data.max())
        assert np.percentile(data, 1) <= lo                 # the floor: not far below the data
    # the difference panel's brightest column is order 20, the recording's is the mesh order 19
    for (ax, mesh, _), o in zip(panels, (19, 20)):
        A, orders, _ = _grid_of(mesh)
        assert orders[np.argmax(A.mean(axis=0))] == pytest.approx(o, abs=0.5)
    tops = [c for c in drawn[0].axes[0].child_axes if "Mesh harmonic" in c.get_xlabel()]
    assert tops and tops[0].get_xlabel() == "Mesh harmonic (order / 19)"
    with pytest.raises(ValueError, match="reference"):
        plot_order_map(pitted, FS, rpm, tmp_path / "bad.png", reference=healthy[:-1])


def test_tsa_rows_say_what_each_signal_is(tmp_path, drawn):
    x = _signal(500, True, duration_s=2.0)
    res = time_synchronous_average(x, FS, rev_times_s=np.arange(16) * 0.12)
    plot_tsa(res.tsa, 19, tmp_path / "tsa.png")
    axes = drawn[0].axes
    titles = [ax.get_title(loc="left") for ax in axes]
    assert titles[1].startswith("Residual = TSA − regular signal")
    assert titles[2].startswith("Difference = residual − first-order sidebands k·19 ±1")
    legend = [t.get_text() for t in axes[0].get_legend().get_texts()]
    assert legend == ["TSA (mean removed)", "regular signal: shaft orders 1-3 + mesh orders k·19"]
    assert [ax.get_ylabel() for ax in axes] == ["Acceleration (m/s²)", "Residual (m/s²)", "Difference (m/s²)"]
    assert "FM4" in drawn[0]._suptitle.get_text() and "kurtosis of the difference" in drawn[0]._suptitle.get_text()
