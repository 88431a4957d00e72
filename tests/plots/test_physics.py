"""Plots write readable PNGs of the expected size; bad inputs raise ValueError."""

from __future__ import annotations

import numpy as np
import pytest
from matplotlib import image as mpimg

from gearml.plots.physics import plot_time_and_spectrum, plot_tvms


def _read_png(path):
    assert path.exists() and path.stat().st_size > 1000
    with open(path, "rb") as fh:
        assert fh.read(8) == b"\x89PNG\r\n\x1a\n"
    return mpimg.imread(path)


def _tvms_curves(n=720, z1=19):
    phi = np.linspace(0, 2 * np.pi, n, endpoint=False)
    u = np.mod(phi * z1 / (2 * np.pi), 1.0)
    healthy = np.where(u < 0.6, 3.6e8, 2.1e8)
    pitted = healthy.copy()
    pitted[(phi > 0.2) & (phi < 0.55)] *= 0.8
    return phi, {"healthy": healthy, "pitted 20 %": pitted}


def test_plot_tvms_png(tmp_path):
    phi, curves = _tvms_curves()
    out = plot_tvms(phi, curves, tmp_path / "sub" / "tvms.png", mesh_period_rad=2 * np.pi / 19,
                    figsize=(8, 4), dpi=100)
    img = _read_png(out)
    assert img.shape[:2] == (400, 800)
    assert img[..., :3].std() > 0.05  # something was drawn, not a blank canvas


def test_plot_tvms_radians_plain_units(tmp_path):
    phi, curves = _tvms_curves()
    out = plot_tvms(phi, curves, tmp_path / "tvms_rad.png", angle_unit="rad",
                    stiffness_scale_n_per_m=1.0, figsize=(6, 3), dpi=80)
    assert _read_png(out).shape[:2] == (240, 480)


@pytest.mark.parametrize(
    "make",
    [
        lambda phi, c: (phi, {}),
        lambda phi, c: (phi, {"healthy": c["healthy"][:-1]}),
        lambda phi, c: (phi[:0], {"healthy": c["healthy"][:0]}),
        lambda phi, c: (np.vstack([phi, phi]), c),
        lambda phi, c: (phi, [c["healthy"]]),
    ],
)
def test_plot_tvms_bad_inputs(tmp_path, make):
    phi, curves = _tvms_curves()
    a, c = make(phi, curves)
    with pytest.raises(ValueError):
        plot_tvms(a, c, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_plot_tvms_bad_options(tmp_path):
    phi, curves = _tvms_curves()
    with pytest.raises(ValueError, match="angle_unit"):
        plot_tvms(phi, curves, tmp_path / "x.png", angle_unit="grad")
    with pytest.raises(ValueError, match="mesh_period_rad"):
        plot_tvms(phi, curves, tmp_path / "x.png", mesh_period_rad=-1.0)
    with pytest.raises(ValueError, match="png"):
        plot_tvms(phi, curves, tmp_path / "x.jpg")


def _recordings(fs=10_000.0, dur=1.0, z1=19):
    rng = np.random.default_rng(0)
    recs, fm = [], {}
    for rpm in (500.0, 100.0, 300.0):  # deliberately unsorted
        label = f"{rpm:g} rpm"
        f_m = z1 * rpm / 60.0
        fm[label] = f_m
        t = np.arange(int(dur * fs)) / fs
        base = np.sin(2 * np.pi * f_m * t) + 0.3 * np.sin(2 * np.pi * 2 * f_m * t)
        for cond in ("healthy", "pitted"):
            sig = base + 0.05 * rng.standard_normal(t.size)
            if cond == "pitted":
                sig = sig * (1 + 0.4 * np.sin(2 * np.pi * rpm / 60 * t))
            recs.append(dict(label=label, speed_rpm=rpm, fs_hz=fs, signal=sig, condition=cond))
    return recs, fm


def test_plot_time_and_spectrum_png(tmp_path):
    recs, fm = _recordings()
    out = plot_time_and_spectrum(recs, tmp_path / "grid.png", fm, n_harmonics=4,
                                 width_in=10, row_height_in=2.5, dpi=100, title="test")
    img = _read_png(out)
    assert img.shape[:2] == (750, 1000)  # 3 rows × 2.5 in × 100 dpi, 10 in wide
    assert img[..., :3].std() > 0.05


def test_plot_time_and_spectrum_options(tmp_path):
    recs, fm = _recordings()
    out = plot_time_and_spectrum(recs[:2], str(tmp_path / "one.png"), fm, n_harmonics=0,
                                 time_span_s=0.2, max_frequency_hz=2000.0, log_amplitude=True,
                                 width_in=8, row_height_in=3, dpi=50)
    assert _read_png(out).shape[:2] == (150, 400)


@pytest.mark.parametrize(
    "mutate,match",
    [
        (lambda r, fm: ([], fm), "non-empty"),
        (lambda r, fm: ([{k: v for k, v in r[0].items() if k != "fs_hz"}], fm), "fs_hz"),
        (lambda r, fm: ([dict(r[0], signal=np.zeros(0))], fm), "signal"),
        (lambda r, fm: ([dict(r[0], signal=np.zeros((2, 5)))], fm), "signal"),
        (lambda r, fm: ([dict(r[0], fs_hz=-1.0)], fm), "fs_hz"),
        (lambda r, fm: ([r[0], r[0]], fm), "two entries"),
        (lambda r, fm: (r, {}), "no entry"),
        (lambda r, fm: (r, {k: 0.0 for k in fm}), "positive"),
    ],
)
def test_plot_time_and_spectrum_bad_inputs(tmp_path, mutate, match):
    recs, fm = _recordings(dur=0.2)
    r, f = mutate(recs, fm)
    with pytest.raises(ValueError, match=match):
        plot_time_and_spectrum(r, tmp_path / "bad.png", f)


def test_time_and_spectrum_shows_revolutions_the_difference_and_labels_the_strong_harmonics(tmp_path, monkeypatch):
    import gearml.plots.physics as mod
    made, real = [], mod.new_figure
    monkeypatch.setattr(mod, "new_figure", lambda *a, **kw: made.append(real(*a, **kw)) or made[-1])
    recs, fm = _recordings(dur=1.5)
    plot_time_and_spectrum(recs, tmp_path / "g.png", fm, n_harmonics=2, n_revolutions=2,
                           log_amplitude=True, max_frequency_hz=1000.0)
    axes = np.array(made[0].axes).reshape(3, 3)                 # rows 100, 300, 500 rpm
    for (ax_t, ax_d, ax_f), rpm in zip(axes, (100.0, 300.0, 500.0)):
        t_end = 2 * 60.0 / rpm                                  # two pinion revolutions
        assert ax_t.lines[0].get_xdata()[-1] == pytest.approx(t_end, abs=2e-4)
        rec = {r["condition"]: r["signal"] for r in recs if r["speed_rpm"] == rpm}
        n = ax_d.lines[0].get_xdata().size
        np.testing.assert_allclose(ax_d.lines[0].get_ydata(), (rec["pitted"] - rec["healthy"])[:n])
        assert ax_d.get_ylabel() == "Difference (m/s²)" and "pitted − healthy, RMS" in ax_d.get_title()
        assert ax_f.get_ylabel() == "Amplitude (dB re 1 m/s²)" and ax_f.get_xlabel() == "Frequency (Hz)"
        # the signal's lines are f_m and 2 f_m, nothing else is labelled (noise); 2 f_m only
        # where it lies 12 % of the band (120 Hz) from f_m, so that the labels cannot overlap
        labels = sorted(t.get_text() for t in ax_f.texts)
        assert labels == (["$2f_m$", "$f_m$"] if rpm == 500.0 else ["$f_m$"])
        ticks = ax_f.collections[0].get_segments()              # a tick at every harmonic in view
        np.testing.assert_allclose([seg[0][0] for seg in ticks], fm[f"{rpm:g} rpm"] * np.arange(1, len(ticks) + 1))
        assert len(ticks) == int(1000.0 // fm[f"{rpm:g} rpm"])
        lo, hi = ax_f.get_ylim()                                # fitted to the healthy spectrum
        healthy = ax_f.lines[1].get_ydata()
        assert healthy.min() < lo + 10 < np.median(healthy) and hi == pytest.approx(healthy.max() + 10)
    with pytest.raises(ValueError, match="n_revolutions"):
        plot_time_and_spectrum(recs, tmp_path / "bad.png", fm, n_revolutions=2, time_span_s=0.1)
    # without a healthy recording in any row there is no difference column
    plot_time_and_spectrum([r for r in recs if r["condition"] == "pitted"], tmp_path / "p.png", fm)
    assert len(made[-1].axes) == 3 * 2
