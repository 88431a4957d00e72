"""Figures of the features: spectrograms, RPM-frequency waterfalls and maps, order maps, TSA.

In the style of the seed paper's Figs. 11 and 20 (STFT spectrogram panels, healthy vs pitted
at 100/300/500 rpm) and Figs. 12 and 19 (3-D waterfall / RPM-frequency maps). Levels in dB are
dB re 1 signal unit (``unit``, default m/s²); each colour scale runs from a low percentile of
the levels it shows to their maximum (:func:`gearml.plots.canvas.db_colour_limits`). Every function
writes a PNG to ``path`` and returns it as a :class:`pathlib.Path`. Figures are drawn on
matplotlib's Agg canvas directly (:class:`matplotlib.figure.Figure` + ``FigureCanvasAgg``),
never through ``pyplot``: no display, no global backend switch, nothing left open. The PNG is
exactly ``figsize · dpi`` pixels (no tight bounding box).

Recordings are given as a list of ``(label, signal, fs_hz, rpm)`` tuples: ``signal`` 1-D (e.g.
``SensorModel.apply`` output, m/s²), ``rpm`` the pinion speed, a scalar or one value per
sample. A label starting with "healthy" (any case) is drawn in blue where colours are used.
A panel's title is its label, with the speed added unless the label already gives it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from gearml.features.spectral import (
    DEFAULT_KAISER_BETA,
    DEFAULT_WINDOW_LEN,
    rpm_frequency_map,
    rpm_order_map,
    spectrogram,
)
from gearml.common.checks import positive_finite
from gearml.features.localization import TOOTH_WINDOW_START_MESH_PERIODS
from gearml.features.tsa import gear_condition_metrics, tsa_signals
from gearml.plots.canvas import colour_bar, db_colour_limits, new_figure, png_path, save_png

__all__ = [
    "plot_order_map",
    "plot_rpm_frequency_map",
    "plot_rpm_frequency_waterfall",
    "plot_spectrograms",
    "plot_tooth_localization",
    "plot_tooth_scores_batch",
    "plot_tsa",
]


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------
def _check_recordings(recordings, min_len: int) -> list[tuple[str, np.ndarray, float, np.ndarray]]:
    if isinstance(recordings, (str, bytes)) or not isinstance(recordings, Sequence) or len(recordings) == 0:
        raise ValueError("recordings must be a non-empty list of (label, signal, fs_hz, rpm) tuples")
    out = []
    for i, rec in enumerate(recordings):
        if not isinstance(rec, Sequence) or isinstance(rec, (str, bytes)) or len(rec) != 4:
            raise ValueError(f"recordings[{i}] must be a (label, signal, fs_hz, rpm) tuple, got {type(rec).__name__}")
        label, sig, fs, rpm = rec
        x = np.asarray(sig, dtype=float)
        if x.ndim != 1 or x.size < min_len:
            raise ValueError(
                f"recordings[{i}] signal must be 1-D with >= {min_len} samples, got shape {x.shape}"
            )
        if not np.all(np.isfinite(x)):
            raise ValueError(f"recordings[{i}] signal must be finite")
        try:
            fs_f = float(fs)
        except (TypeError, ValueError):
            fs_f = float("nan")
        if not (fs_f > 0 and math.isfinite(fs_f)):
            raise ValueError(f"recordings[{i}] fs_hz must be positive and finite, got {fs!r}")
        r = np.asarray(rpm, dtype=float)
        if r.ndim == 0:
            r = np.full(x.size, float(r))
        if r.shape != x.shape:
            raise ValueError(
                f"recordings[{i}] rpm must be a scalar or one value per sample ({x.size}), got shape {np.shape(rpm)}"
            )
        if not (np.all(np.isfinite(r)) and np.all(r > 0)):
            raise ValueError(f"recordings[{i}] rpm must be positive and finite")
        out.append((str(label), x, fs_f, r))
    return out


def _grid(n: int, ncols: int) -> tuple[int, int]:
    if int(ncols) != ncols or ncols < 1:
        raise ValueError(f"ncols must be an integer >= 1, got {ncols!r}")
    nc = min(int(ncols), n)
    return math.ceil(n / nc), nc


def _speed_text(r: np.ndarray) -> str:
    lo, hi = float(r.min()), float(r.max())
    return f"{lo:.0f} rpm" if hi - lo <= 1e-6 * hi + 0.5 else f"{lo:.0f}-{hi:.0f} rpm"


def _panel_title(label: str, r: np.ndarray) -> str:
    speed = _speed_text(r)
    return label if speed in label else f"{label} ({speed})"


def _scale_groups(shared_scale, n: int) -> list:
    """One key per panel; panels with equal keys share a colour scale."""
    if shared_scale is True:
        return [0] * n
    if shared_scale is False:
        return list(range(n))
    if isinstance(shared_scale, (str, bytes)) or not isinstance(shared_scale, Sequence) \
            or len(shared_scale) != n:
        raise ValueError(f"shared_scale must be True, False or one group key per recording ({n}), "
                         f"got {shared_scale!r}")
    return list(shared_scale)


def _group_limits(levels: list[np.ndarray], shared_scale, dynamic_range_db: float) -> list[tuple[float, float]]:
    """The colour limits of each panel: fitted to the levels of all panels in its group."""
    keys = _scale_groups(shared_scale, len(levels))
    lims = {k: db_colour_limits(np.concatenate([lv.ravel() for lv, kk in zip(levels, keys) if kk == k]),
                                dynamic_range_db=dynamic_range_db)
            for k in dict.fromkeys(keys)}
    return [lims[k] for k in keys]


def _constant(r: np.ndarray) -> bool:
    return float(np.ptp(r)) <= 1e-6 * float(r.max())


def _panel_figure(n, ncols, panel_size_in, dpi, title, projection=None):
    nr, nc = _grid(n, ncols)
    try:
        pw, ph = (float(v) for v in panel_size_in)
    except (TypeError, ValueError):
        raise ValueError(f"panel_size_in must be two positive numbers (inches), got {panel_size_in!r}") from None
    fig = new_figure((pw * nc, ph * nr + (0.4 if title else 0.0)), dpi)
    kw = {} if projection is None else {"projection": projection}
    axes = [fig.add_subplot(nr, nc, i + 1, **kw) for i in range(n)]
    if title:
        fig.suptitle(title)
    return fig, axes


# --------------------------------------------------------------------------------------------
# spectrogram panels (paper Figs. 11, 20)
# --------------------------------------------------------------------------------------------
def plot_spectrograms(
    recordings,
    path,
    *,
    f_max_hz: float | None = None,
    window_len: int = DEFAULT_WINDOW_LEN,
    beta: float = DEFAULT_KAISER_BETA,
    hop: int | None = None,
    nfft: int | None = None,
    dynamic_range_db: float = 60.0,
    shared_scale=True,
    unit: str = "m/s²",
    ncols: int = 2,
    panel_size_in: tuple[float, float] = (5.0, 3.2),
    dpi: int = 100,
    title: str | None = "STFT spectrograms",
) -> Path:
    """Time-frequency panels, one per recording: STFT magnitude in dB re 1 ``unit``.

    Panels fill ``ncols`` columns in the order given (e.g. healthy 100 rpm, pitted 100, 300,
    500 rpm as in the paper's Fig. 11). Colour scales (:func:`~gearml.plots.canvas.db_colour_limits`,
    at most ``dynamic_range_db`` deep) are fitted to the levels of all panels with
    ``shared_scale=True`` (levels then compare across panels), of each panel with False, or,
    given one key per recording, of the panels sharing a key (e.g. the recordings on one
    scale, their differences on another). The window and its frequency resolution are added
    to ``title``. The PNG is ``ncols·panel_w`` × ``rows·panel_h`` (+0.4 in for a title)
    inches at ``dpi``.
    """
    p = png_path(path)
    recs = _check_recordings(recordings, int(window_len))
    specs = []
    for label, x, fs, r in recs:
        f, t, S = spectrogram(x, fs, window_len=window_len, beta=beta, hop=hop, nfft=nfft,
                              mode="db", frames="interior", db_floor=1e-12)
        if f_max_hz is not None:
            fm = float(f_max_hz)
            if not (fm > 0 and math.isfinite(fm)):
                raise ValueError(f"f_max_hz must be positive, got {f_max_hz!r}")
            keep = f <= fm
            f, S = f[keep], S[keep]
        specs.append((label, f, t, S, r))
    limits = _group_limits([S for *_, S, _ in specs], shared_scale, dynamic_range_db)
    if title:
        fs0 = recs[0][2]
        title = f"{title}: Kaiser window {int(window_len)} samples ({1e3 * int(window_len) / fs0:.3g} ms), β = {beta:g}"
    fig, axes = _panel_figure(len(specs), ncols, panel_size_in, dpi, title)
    for ax, (label, f, t, S, r), (lo, hi) in zip(axes, specs, limits):
        mesh = ax.pcolormesh(t, f, S, shading="nearest", cmap="viridis", vmin=lo, vmax=hi,
                             rasterized=True)
        ax.set_title(_panel_title(label, r), fontsize="small")
        ax.set_xlabel("Time (s)", fontsize="small")
        ax.set_ylabel("Frequency (Hz)", fontsize="small")
        ax.tick_params(labelsize="x-small")
        colour_bar(fig, mesh, ax, f"Magnitude (dB re 1 {unit})")
    fig.tight_layout()
    return save_png(fig, p)


# --------------------------------------------------------------------------------------------
# RPM-frequency waterfall (paper Figs. 12, 19) and 2-D map
# --------------------------------------------------------------------------------------------
def plot_rpm_frequency_waterfall(
    recordings,
    path,
    *,
    f_max_hz: float | None = None,
    n_slices: int = 40,
    amplitude: str = "rms",
    window_len: int = DEFAULT_WINDOW_LEN,
    beta: float = DEFAULT_KAISER_BETA,
    hop: int | None = None,
    unit: str = "m/s²",
    ncols: int = 2,
    panel_size_in: tuple[float, float] = (5.5, 4.5),
    dpi: int = 100,
    elev_deg: float = 30.0,
    azim_deg: float = -60.0,
    title: str | None = "RPM-frequency waterfall",
) -> Path:
    """3-D waterfall per recording: STFT amplitude spectra stacked along the speed axis.

    Each panel shows ``n_slices`` frames of :func:`gearml.features.spectral.rpm_frequency_map`
    (evenly chosen from the frames ordered by rpm), x = frequency (Hz), y = rpm at the frame
    centre -- or time (s) when the speed is constant, as in the paper's constant-speed runs --
    z = amplitude (``amplitude`` "rms" or "peak", in ``unit``), lines coloured along the y
    axis. :func:`plot_rpm_frequency_map` shows the same map in 2-D, easier to read.
    """
    p = png_path(path)
    recs = _check_recordings(recordings, int(window_len))
    ns = int(n_slices)
    if ns != n_slices or ns < 1:
        raise ValueError(f"n_slices must be an integer >= 1, got {n_slices!r}")
    if amplitude not in ("rms", "peak"):
        raise ValueError(f"amplitude must be 'rms' or 'peak', got {amplitude!r}")
    maps = [(label, r, rpm_frequency_map(x, fs, r, window_len=window_len, beta=beta, hop=hop,
                                         amplitude=amplitude, f_max_hz=f_max_hz))
            for label, x, fs, r in recs]
    fig, axes = _panel_figure(len(maps), ncols, panel_size_in, dpi, title, projection="3d")
    from matplotlib import colormaps

    cmap = colormaps["viridis"]
    for ax, (label, r, m) in zip(axes, maps):
        const = _constant(r)
        ycol = m.time_s if const else m.rpm
        cols = np.unique(np.linspace(0, m.map.shape[1] - 1, min(ns, m.map.shape[1])).round().astype(int))
        for j, c in enumerate(cols):
            ax.plot(m.freqs_hz, np.full_like(m.freqs_hz, ycol[c]), m.map[:, c], lw=0.6,
                    color=cmap(j / max(1, cols.size - 1)))
        ax.set_xlabel("Frequency (Hz)", fontsize="small")
        ax.set_ylabel("Time (s)" if const else "Speed (rpm)", fontsize="small")
        ax.set_zlabel(f"Amplitude ({unit}, {amplitude})", fontsize="small")
        ax.tick_params(labelsize="x-small")
        ax.view_init(elev=float(elev_deg), azim=float(azim_deg))
        ax.set_title(_panel_title(label, r), fontsize="small")
    fig.subplots_adjust(left=0.02, right=0.95, bottom=0.04, top=0.9 if title else 0.96, wspace=0.1, hspace=0.2)
    return save_png(fig, p)


def plot_rpm_frequency_map(
    recordings,
    path,
    *,
    f_max_hz: float | None = None,
    rpm_bins=None,
    window_len: int = DEFAULT_WINDOW_LEN,
    beta: float = DEFAULT_KAISER_BETA,
    hop: int | None = None,
    dynamic_range_db: float = 60.0,
    shared_scale=True,
    unit: str = "m/s²",
    ncols: int = 2,
    panel_size_in: tuple[float, float] = (5.0, 3.2),
    dpi: int = 100,
    title: str | None = "RPM-frequency map",
) -> Path:
    """2-D RPM-frequency map per recording (the seed's Fig. 19): rms amplitude in dB re 1
    ``unit`` against frequency (x) and speed (y), one row per STFT frame.

    For a constant-speed recording the y axis is time instead (all frames share one rpm).
    ``rpm_bins`` (int or edges) averages frames into rpm bins, see
    :func:`gearml.features.spectral.rpm_frequency_map`. Colour scales and ``shared_scale``
    as in :func:`plot_spectrograms`; the window and its resolution are added to ``title``.
    """
    p = png_path(path)
    recs = _check_recordings(recordings, int(window_len))
    panels = []
    for label, x, fs, r in recs:
        const = _constant(r)
        m = rpm_frequency_map(x, fs, r, window_len=window_len, beta=beta, hop=hop,
                              rpm_bins=None if const else rpm_bins, f_max_hz=f_max_hz)
        y = m.time_s if const else m.rpm
        keep = np.isfinite(y)
        panels.append((label, r, const, m, y[keep], 20 * np.log10(np.maximum(m.map[:, keep], 1e-12))))
    limits = _group_limits([A for *_, A in panels], shared_scale, dynamic_range_db)
    if title:
        title = (f"{title}: Kaiser window {int(window_len)} samples, β = {beta:g}, "
                 f"resolution {panels[0][3].resolution_hz:.3g} Hz")
    fig, axes = _panel_figure(len(recs), ncols, panel_size_in, dpi, title)
    for ax, (label, r, const, m, y, A), (lo, hi) in zip(axes, panels, limits):
        mesh = ax.pcolormesh(m.freqs_hz, y, A.T, shading="nearest", cmap="viridis",
                             vmin=lo, vmax=hi, rasterized=True)
        ax.set_xlabel("Frequency (Hz)", fontsize="small")
        ax.set_ylabel("Time (s)" if const else "Speed (rpm)", fontsize="small")
        ax.set_title(_panel_title(label, r), fontsize="small")
        ax.tick_params(labelsize="x-small")
        colour_bar(fig, mesh, ax, f"RMS amplitude (dB re 1 {unit})")
    fig.tight_layout()
    return save_png(fig, p)


# --------------------------------------------------------------------------------------------
# order map
# --------------------------------------------------------------------------------------------
def plot_order_map(
    x,
    fs_hz: float,
    rpm,
    path,
    *,
    reference=None,
    label: str = "recording",
    reference_label: str = "reference",
    max_order: float | None = None,
    order_resolution: float | None = None,
    samples_per_rev: int | None = None,
    dynamic_range_db: float = 60.0,
    mark_orders=None,
    mesh_order: float | None = None,
    unit: str = "m/s²",
    figsize: tuple[float, float] = (8.0, 5.0),
    dpi: int = 100,
    title: str | None = "RPM-order map",
) -> Path:
    """Order map (rms amplitude, dB re 1 ``unit``) of one recording, order on x, rpm at the
    frame centres (or time, at constant speed) on y.

    See :func:`gearml.features.spectral.rpm_order_map`: a component at a fixed order (a mesh
    harmonic) is a vertical line, one at a fixed frequency (a resonance) moves to lower
    orders as the speed rises. ``reference`` (the same run without the fault, same length
    and noise) adds a second panel, ``x − reference``: what the fault adds, on its own colour
    scale. ``mark_orders`` are drawn as dashed vertical lines labelled with their order;
    ``mesh_order`` (the teeth Z on the shaft) adds a top axis in mesh harmonics (order / Z).
    Colour scales as in :func:`plot_spectrograms`. The title gives the speeds of the frame
    centres, which lie inside the recording's speed range by half a window.
    """
    p = png_path(path)
    _, xx, fs, r = _check_recordings([("x", x, fs_hz, rpm)], 8)[0]
    signals = [(label, xx)]
    if reference is not None:
        if np.shape(reference) != xx.shape:
            raise ValueError(f"reference must have the shape of x {xx.shape}, got {np.shape(reference)}")
        ref = _check_recordings([("reference", reference, fs_hz, rpm)], 8)[0][1]
        signals.append((f"{label} − {reference_label}", xx - ref))
    if mesh_order is not None:
        mesh_order = positive_finite("", "mesh_order", mesh_order)
    panels = []
    for name, sig in signals:
        m = rpm_order_map(sig, fs, r, order_resolution=order_resolution, samples_per_rev=samples_per_rev,
                          max_order=max_order)
        y = m.time_s if _constant(r) else m.rpm
        order = np.argsort(y, kind="stable")
        A = 20 * np.log10(np.maximum(m.map[:, order], 1e-12))
        panels.append((name, m, y[order], A, db_colour_limits(A, dynamic_range_db=dynamic_range_db)))
    fig = new_figure(figsize, dpi)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (name, m, y, A, (lo, hi)) in zip(axes, panels):
        mesh = ax.pcolormesh(m.orders, y, A.T, shading="nearest", cmap="viridis",
                             vmin=lo, vmax=hi, rasterized=True)
        if mark_orders is not None:
            for o in np.atleast_1d(np.asarray(mark_orders, dtype=float)):
                ax.axvline(o, color="w", lw=0.7, ls="--", alpha=0.8)
                ax.annotate(f"{o:g}", xy=(o, 0.0), xycoords=("data", "axes fraction"), xytext=(2, 3),
                            textcoords="offset points", color="w", fontsize="x-small")
        if mesh_order is not None:
            top = ax.secondary_xaxis("top", functions=(lambda o: o / mesh_order, lambda h: h * mesh_order))
            top.set_xlabel(f"Mesh harmonic (order / {mesh_order:g})", fontsize="small")
            top.tick_params(labelsize="x-small")
        ax.set_xlim(float(m.orders[0]), float(m.orders[-1]))
        ax.set_xlabel("Order (× shaft speed)", fontsize="small")
        ax.set_ylabel("Time (s)" if _constant(r) else "Speed at the frame centre (rpm)", fontsize="small")
        ax.set_title(name, fontsize="small")
        ax.tick_params(labelsize="x-small")
        colour_bar(fig, mesh, ax, f"RMS amplitude (dB re 1 {unit})")
    if title:
        m, y = panels[0][1], panels[0][2]
        frames = (f"frames at {y.min():.2f}-{y.max():.2f} s" if _constant(r)
                  else f"frames centred at {y.min():.0f}-{y.max():.0f} rpm")
        fig.suptitle(f"{title} of a {_speed_text(r)} run: {frames}, "
                     f"resolution {m.resolution_orders:.2g} orders", fontsize="medium")
    fig.tight_layout()
    return save_png(fig, p)


# --------------------------------------------------------------------------------------------
# TSA
# --------------------------------------------------------------------------------------------
def plot_tsa(
    tsa,
    teeth: int,
    path,
    *,
    n_shaft_harmonics: int = 3,
    n_sidebands: int = 1,
    angle_unit: str = "deg",
    unit: str = "m/s²",
    figsize: tuple[float, float] = (9.0, 7.0),
    dpi: int = 100,
    title: str | None = "Time-synchronous average",
) -> Path:
    """Three rows against shaft angle: the TSA with its regular signal overlaid, the residual,
    and the difference signal (see :func:`gearml.features.tsa.tsa_signals`), each row titled
    with what it is; dotted lines mark tooth-mesh periods (``teeth``); the top title gives
    FM0, FM4, NA4 and ER with their definitions.
    """
    p = png_path(path)
    if angle_unit not in ("deg", "rad"):
        raise ValueError(f"angle_unit must be 'deg' or 'rad', got {angle_unit!r}")
    y = np.asarray(tsa, dtype=float)
    sig = tsa_signals(y, teeth, n_shaft_harmonics=n_shaft_harmonics, n_sidebands=n_sidebands)
    mets = gear_condition_metrics(y, teeth, n_shaft_harmonics=n_shaft_harmonics, n_sidebands=n_sidebands)
    n, z = y.size, int(teeth)
    full = 360.0 if angle_unit == "deg" else 2 * math.pi
    a = np.arange(n) * full / n
    shaft = f"shaft orders 1-{int(n_shaft_harmonics)}" if n_shaft_harmonics else "no shaft orders"
    sidebands = f"±1-{int(n_sidebands)}" if n_sidebands > 1 else "±1"
    fig = new_figure(figsize, dpi)
    axes = fig.subplots(3, 1, sharex=True)
    axes[0].plot(a, y - y.mean(), color="tab:blue", lw=0.8, label="TSA (mean removed)")
    axes[0].plot(a, sig.regular, color="tab:orange", lw=0.6, alpha=0.8,
                 label=f"regular signal: {shaft} + mesh orders k·{z}")
    axes[0].legend(loc="upper right", fontsize="x-small", framealpha=0.9)
    axes[1].plot(a, sig.residual, color="tab:green", lw=0.8)
    axes[2].plot(a, sig.difference, color="tab:red", lw=0.8)
    rows = (("Acceleration", "TSA: the recording averaged over whole revolutions (noise and other "
                             "shafts average out)"),
            ("Residual", "Residual = TSA − regular signal: what is left, a local tooth fault and noise"),
            ("Difference", f"Difference = residual − first-order sidebands k·{z} {sidebands} of the mesh orders"))
    for ax, (name, what) in zip(axes, rows):
        ax.set_ylabel(f"{name} ({unit})", fontsize="small")
        ax.set_title(what, fontsize="small", loc="left")
        ax.grid(True, lw=0.3, alpha=0.5)
        ax.tick_params(labelsize="x-small")
        if z <= 200:
            for k in range(z + 1):
                ax.axvline(k * full / z, color="0.75", lw=0.4, ls=":", zorder=0)
    axes[-1].set_xlim(0, full)
    axes[-1].set_xlabel(f"Shaft angle ({angle_unit}; dotted: one tooth-mesh period, 1/{z} rev)")
    txt = (f"FM0 = {mets['fm0']:.3g} (TSA peak-to-peak / mesh-harmonic sum)   "
           f"FM4 = {mets['fm4']:.3g} (kurtosis of the difference, 3 if Gaussian)\n"
           f"NA4 = {mets['na4']:.3g} (kurtosis of the residual)   "
           f"ER = {mets['energy_ratio']:.3g} (RMS difference / RMS regular)")
    if title:
        fig.suptitle(f"{title}\n{txt}", fontsize="medium")
    else:
        fig.suptitle(txt, fontsize="small")
    fig.tight_layout()
    return save_png(fig, p)


def plot_tooth_localization(
    result,
    location,
    teeth: int,
    path,
    *,
    baseline=None,
    unit: str = "m/s²",
    figsize: tuple[float, float] = (10.0, 7.5),
    dpi: int = 100,
    title: str | None = None,
) -> Path:
    """The pinion TSA of a flagged recording against the pinion angle from the tach mark,
    its teeth's windows marked and numbered (:mod:`gearml.features.localization`'s
    convention), the named tooth's window in red and the runner-up's in orange, the event
    angle as a dashed line. Rows: the TSA (with the machine's baseline mean TSA if
    ``baseline``, the pinion TSABaseline, is given); what the scores look at, the TSA minus
    the baseline (or, without one, the residual: TSA without its regular signal); every
    tooth's score (the energy z-score of its window, or with ``location.method``
    ``subspace`` the z-score of its learned modulation-subspace energy; the title says
    which).

    ``result``: the recording's :class:`~gearml.features.tsa.TSAResult`; ``location``: its
    :class:`~gearml.features.localization.ToothLocation`.
    """
    start = TOOTH_WINDOW_START_MESH_PERIODS
    p = png_path(path)
    z = int(teeth)
    y = np.asarray(result.tsa, float)
    n = y.size
    a = np.arange(n) * 360.0 / n
    pitch = 360.0 / z
    fig = new_figure(figsize, dpi)
    ax, dx, bx = fig.subplots(3, 1, gridspec_kw={"height_ratios": [1.6, 1.6, 1.0]})
    ax.plot(a, y - y.mean(), color="tab:blue", lw=0.7, label="this recording's TSA (mean removed)")
    if baseline is not None:
        spec = np.asarray(baseline.spectrum)
        k = min(spec.size, n // 2 + 1)
        # the baseline on this TSA's grid (its orders up to the common Nyquist)
        yb = np.fft.irfft(np.concatenate([spec[:k], np.zeros(n // 2 + 1 - k)]) * n, n=n)
        ax.plot(a, yb - yb.mean(), color="k", lw=0.5, alpha=0.6, label="machine's healthy baseline (mean TSA)")
        d = (y - y.mean()) - (yb - yb.mean())
        what_d = "TSA − baseline"
    else:
        d = tsa_signals(y, z).residual
        what_d = "residual (TSA − regular signal)"
    dx.plot(a, d, color="tab:purple", lw=0.7, label=what_d)
    for axis in (ax, dx):
        for k in range(z):
            lo = (k + start) * pitch
            colour = {location.tooth: "tab:red", location.runner_up: "tab:orange"}.get(k)
            segs = ((lo, 360.0), (0.0, lo + pitch - 360.0)) if lo + pitch > 360.0 else ((lo, lo + pitch),)
            for seg in segs:
                if colour:
                    axis.axvspan(*seg, color=colour, alpha=0.2 if k == location.tooth else 0.14, lw=0)
                elif k % 2:
                    axis.axvspan(*seg, color="0.9", alpha=0.6, lw=0)
            if axis is ax:
                axis.text(((k + start + 0.5) * pitch) % 360.0, 1.0, str(k), transform=axis.get_xaxis_transform(),
                          ha="center", va="bottom", fontsize="x-small", color=colour or "0.3",
                          fontweight="bold" if colour else "normal")
        axis.axvline(location.angle_deg, color="tab:red", lw=1.0, ls="--",
                     label=f"event {location.angle_deg:.1f}°: tooth {location.tooth} (runner-up {location.runner_up})")
        axis.set_xlim(0.0, 360.0)
        axis.set_ylabel(f"Acceleration ({unit})", fontsize="small")
        axis.legend(loc="lower right", fontsize="x-small", framealpha=0.9)
        axis.grid(True, lw=0.3, alpha=0.5)
        axis.tick_params(labelsize="x-small")
    dx.set_xlabel("Pinion angle from the tach mark (deg, direction of rotation; numbers on top: tooth windows)",
                  fontsize="small")
    scores = np.asarray(location.scores, float)
    colours = ["tab:red" if k == location.tooth else "tab:orange" if k == location.runner_up else "0.6"
               for k in range(z)]
    bx.bar(np.arange(z), scores, color=colours)
    bx.set_xticks(np.arange(z))
    bx.set_xlim(-0.6, z - 0.4)
    bx.tick_params(labelsize="x-small")
    bx.set_xlabel("Pinion tooth (k: the k-th to engage after the mark)", fontsize="small")
    bx.set_ylabel("Score (z)", fontsize="small")
    bx.grid(True, axis="y", lw=0.3, alpha=0.5)
    method = {"baseline": "window energy of the whitened TSA minus the machine's baseline",
              "subspace": "learned modulation-subspace energy of the whitened TSA minus the machine's baseline",
              "residual": "window energy of the whitened TSA residual (no baseline)"}
    what = (f"tooth k engages {pitch:.2f}°·k after the mark; its window: [k + ½, k + 1½) mesh periods;"
            f"\nscore: {method.get(location.method, location.method)}")
    fig.suptitle(f"{title}\n{what}" if title else what, fontsize="small")
    fig.tight_layout()
    return save_png(fig, p)


def plot_tooth_scores_batch(table, path, *, max_files: int = 40, dpi: int = 100) -> Path | None:
    """One figure for a prediction batch: every flagged file's per-tooth scores (a row per
    file, the ``tooth_scores`` column of ``gearml.predict``, highest P(faulty) first, at most
    ``max_files``) as a colour map with a colour bar (z-score), the named tooth boxed; a
    machine's files side by side show whether they name the same tooth. None when no row
    names a tooth."""
    from matplotlib.patches import Rectangle

    p = png_path(path)
    if "tooth_scores" not in table:
        return None
    rows = table[table.tooth_scores.fillna("").astype(str) != ""]
    if rows.empty:
        return None
    rows = rows.sort_values("p_faulty", ascending=False).head(int(max_files))
    z = np.array([[float(v) for v in s.split(";")] for s in rows.tooth_scores])
    teeth = z.shape[1]
    fig = new_figure((max(6.0, 0.35 * teeth + 3.0), 1.2 + 0.28 * len(rows)), dpi)
    ax = fig.subplots()
    hi = float(np.nanpercentile(z, 99)) if np.isfinite(z).any() else 1.0
    im = ax.imshow(np.clip(z, 0.0, None), aspect="auto", cmap="magma", vmin=0.0, vmax=max(hi, 1.0),
                   interpolation="nearest")
    for i, t in enumerate(rows.faulty_tooth.astype(int)):
        ax.add_patch(Rectangle((t - 0.5, i - 0.5), 1, 1, fill=False, edgecolor="cyan", lw=1.5))
    ax.set_xticks(np.arange(teeth))
    ax.set_yticks(np.arange(len(rows)), [Path(f).name for f in rows.file], fontsize="x-small")
    ax.tick_params(axis="x", labelsize="x-small")
    ax.set_xlabel("Pinion tooth (k: the k-th to engage after the tach mark); boxed: named tooth", fontsize="small")
    colour_bar(fig, im, ax, "Tooth score (z, clipped at 0)")
    ax.set_title(f"Faulty-tooth scores of the {len(rows)} flagged files"
                 + (f" (highest P(faulty) of {int(table.faulty.fillna(False).sum())})" if len(rows) == max_files else ""),
                 fontsize="small")
    fig.tight_layout()
    return save_png(fig, p)
