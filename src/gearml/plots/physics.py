"""Figures: mesh stiffness curves, time/spectrum grids and the dynamic transmission error of
gears with ISO 1328 deviations, written straight to PNG.

Every ``plot_*`` function takes arrays (or the data its companion computes), writes a PNG to
``path`` and returns the path as a :class:`pathlib.Path`. :func:`transmission_error_data`
is the compute half of :func:`plot_transmission_error` (physics-level simulations, no
drawing), so that its numbers can be checked and reused. Figures are drawn on matplotlib's Agg canvas directly
(:class:`matplotlib.figure.Figure` + ``FigureCanvasAgg``), never through ``pyplot``: no display
is needed, no global backend is switched, and nothing is left open. The PNG is exactly
``figsize · dpi`` pixels (no tight bounding box).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gearml.common.checks import positive_finite, positive_int, require
from gearml.features.spectral import amplitude_spectrum
from gearml.physics.deviations import draw_pair_deviations
from gearml.physics.dynamics import DEFAULT_STEP_S, dynamic_preset, simulate_dynamics_batch
from gearml.physics.faults import random_pitted_tooth
from gearml.physics.geometry import GearPair, gear_pair_preset
from gearml.physics.speed import SpeedProfile
from gearml.physics.stiffness import mesh_excitation, mesh_stiffness
from gearml.plots.canvas import new_figure, save_png

__all__ = ["TransmissionError", "plot_time_and_spectrum", "plot_transmission_error", "plot_tvms",
           "transmission_error_data"]

# Healthy is blue and drawn on top, so where traces coincide both stay visible and a faulty
# trace shows wherever it departs from the healthy one. Other conditions/curves take red,
# orange, purple, ... in order of appearance.
_HEALTHY_STYLE = dict(color="tab:blue", lw=0.8, alpha=0.9, zorder=3)
_FAULT_COLOURS = ("tab:red", "tab:orange", "tab:purple", "tab:green", "tab:brown", "tab:pink",
                  "tab:olive", "tab:cyan", "tab:gray")
_RECORDING_KEYS = ("label", "speed_rpm", "fs_hz", "signal", "condition")


def _styles(names) -> dict[str, dict]:
    """Line style per name: names starting with "healthy" (any case) blue, the rest in turn."""
    out, k = {}, 0
    for name in names:
        if name in out:
            continue
        if str(name).strip().lower().startswith("healthy"):
            out[name] = dict(_HEALTHY_STYLE)
        else:
            out[name] = dict(color=_FAULT_COLOURS[k % len(_FAULT_COLOURS)], lw=1.0, alpha=0.85, zorder=2)
            k += 1
    return out


def _scale_label(scale: float) -> str:
    if scale == 1.0:
        return "N/m"
    e = math.log10(scale)
    if abs(e - round(e)) < 1e-12:
        return rf"$\times 10^{{{int(round(e))}}}$ N/m"
    return f"×{scale:g} N/m"


# --------------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------------
def plot_tvms(
    angle_rad,
    stiffness_curves: Mapping[str, np.ndarray],
    path,
    mesh_period_rad: float | None = None,
    *,
    angle_unit: str = "deg",
    stiffness_scale_n_per_m: float = 1e8,
    title: str | None = "Time-varying mesh stiffness over one pinion revolution",
    figsize: tuple[float, float] = (8.0, 4.0),
    dpi: int = 100,
) -> Path:
    """Mesh stiffness vs pinion angle, one line per curve (e.g. healthy vs pitted).

    Parameters
    ----------
    angle_rad : 1-D pinion angle grid (rad), shared by all curves.
    stiffness_curves : ``{label: k_t array in N/m}``, each the length of ``angle_rad``.
        A label starting with "healthy" is drawn blue, on top; the others red, orange, ... in order.
    mesh_period_rad : if given (2π / Z1), dotted vertical lines mark each tooth-mesh period.
    angle_unit : "deg" or "rad" for the x axis.
    stiffness_scale_n_per_m : the y axis is ``k / scale`` (default ×1e8 N/m); 1.0 → plain N/m.
    """
    phi = np.asarray(angle_rad, dtype=float)
    if phi.ndim != 1 or phi.size < 2:
        raise ValueError(f"angle_rad must be a 1-D array of at least 2 samples, got shape {phi.shape}")
    if not np.all(np.isfinite(phi)):
        raise ValueError("angle_rad must be finite")
    if not isinstance(stiffness_curves, Mapping) or len(stiffness_curves) == 0:
        raise ValueError("stiffness_curves must be a non-empty mapping {label: array}")
    curves = {}
    for label, k in stiffness_curves.items():
        arr = np.asarray(k, dtype=float)
        if arr.shape != phi.shape:
            raise ValueError(
                f"stiffness_curves[{label!r}] has shape {arr.shape}, angle_rad has shape {phi.shape}"
            )
        curves[str(label)] = arr
    if angle_unit not in ("deg", "rad"):
        raise ValueError(f"angle_unit must be 'deg' or 'rad', got {angle_unit!r}")
    scale = float(stiffness_scale_n_per_m)
    if not (scale > 0 and math.isfinite(scale)):
        raise ValueError(f"stiffness_scale_n_per_m must be positive, got {stiffness_scale_n_per_m!r}")
    if mesh_period_rad is not None and not (float(mesh_period_rad) > 0):
        raise ValueError(f"mesh_period_rad must be positive, got {mesh_period_rad!r}")

    to_unit = np.degrees if angle_unit == "deg" else (lambda a: a)
    fig = new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    styles = _styles(curves)
    for label, k in curves.items():
        ax.plot(to_unit(phi), k / scale, label=label, **styles[label])
    if mesh_period_rad is not None:
        p = float(mesh_period_rad)
        j0, j1 = math.ceil(phi.min() / p - 1e-9), math.floor(phi.max() / p + 1e-9)
        if j1 - j0 <= 400:
            for j in range(j0, j1 + 1):
                ax.axvline(to_unit(j * p), color="0.6", lw=0.5, ls=":", zorder=0)
    ax.set_xlim(to_unit(phi.min()), to_unit(phi.max()))
    ax.set_xlabel("Pinion angle (deg)" if angle_unit == "deg" else "Pinion angle (rad)")
    ax.set_ylabel(f"Mesh stiffness ({_scale_label(scale)})")
    if title:
        ax.set_title(title)
    ax.grid(True, lw=0.3, alpha=0.5)
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    return save_png(fig, path)


# --------------------------------------------------------------------------------------------
def _validate_recordings(recordings) -> list[dict]:
    if isinstance(recordings, Mapping) or not isinstance(recordings, Sequence) or len(recordings) == 0:
        raise ValueError("recordings must be a non-empty list of dicts")
    out, seen = [], set()
    for i, rec in enumerate(recordings):
        if not isinstance(rec, Mapping):
            raise ValueError(f"recordings[{i}] must be a dict, got {type(rec).__name__}")
        missing = [k for k in _RECORDING_KEYS if k not in rec]
        if missing:
            raise ValueError(f"recordings[{i}] is missing keys {missing}")
        sig = np.asarray(rec["signal"], dtype=float)
        if sig.ndim != 1 or sig.size < 2:
            raise ValueError(f"recordings[{i}]['signal'] must be 1-D with >= 2 samples, got shape {sig.shape}")
        if not np.all(np.isfinite(sig)):
            raise ValueError(f"recordings[{i}]['signal'] must be finite")
        fs = float(rec["fs_hz"])
        if not (fs > 0 and math.isfinite(fs)):
            raise ValueError(f"recordings[{i}]['fs_hz'] must be positive, got {rec['fs_hz']!r}")
        rpm = float(rec["speed_rpm"])
        if not math.isfinite(rpm):
            raise ValueError(f"recordings[{i}]['speed_rpm'] must be finite, got {rec['speed_rpm']!r}")
        key = (str(rec["label"]), str(rec["condition"]))
        if key in seen:
            raise ValueError(f"recordings has two entries with label={key[0]!r}, condition={key[1]!r}")
        seen.add(key)
        out.append(dict(label=key[0], condition=key[1], speed_rpm=rpm, fs_hz=fs, signal=sig,
                        t0_s=float(rec.get("t0_s", 0.0)), unit=str(rec.get("unit", "m/s²"))))
    return out


def _shown_samples(rec: dict, time_span_s, n_revolutions) -> int:
    """How many samples of ``rec`` the time panels show (all, a span, or whole revolutions)."""
    sig, fs = rec["signal"], rec["fs_hz"]
    span = time_span_s if n_revolutions is None else float(n_revolutions) * 60.0 / abs(rec["speed_rpm"])
    return sig.size if span is None else max(2, min(sig.size, int(round(float(span) * fs))))


def _strongest_harmonics(f, a, fm: float, f_hi: float, n: int) -> list[int]:
    """The ``n`` mesh harmonics k (k·fm <= f_hi) with the largest amplitude within ±2 bins,
    each at least 12 % of the band from those already chosen, so that their labels never
    overlap, and 10 dB above the band's median amplitude (a harmonic in the noise is not
    worth a label)."""
    ks = np.arange(1, int(f_hi // fm) + 1)
    if n <= 0 or ks.size == 0:
        return []
    idx = np.searchsorted(f, ks * fm)
    level = np.array([a[max(i - 2, 0):i + 3].max() if i < a.size else -np.inf for i in idx])
    floor = 10 ** (10 / 20) * float(np.median(a))
    chosen: list[int] = []
    for j in np.argsort(level)[::-1]:
        if level[j] < floor:
            break
        if all(abs(ks[j] - k) * fm >= 0.12 * f_hi for k in chosen):
            chosen.append(int(ks[j]))
        if len(chosen) == n:
            break
    return sorted(chosen)


def _to_db(a: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(a, 1e-12))


def plot_time_and_spectrum(
    recordings: Sequence[Mapping],
    path,
    mesh_frequency_hz_by_label: Mapping[str, float],
    n_harmonics: int = 4,
    *,
    time_span_s: float | None = None,
    n_revolutions: float | None = None,
    reference_condition: str | None = "healthy",
    max_frequency_hz: float | None = None,
    log_amplitude: bool = False,
    title: str | None = None,
    row_height_in: float = 2.4,
    width_in: float = 11.0,
    dpi: int = 100,
) -> Path:
    """Grid: one row per label (speed), columns = time signal | difference | amplitude spectrum.

    Input structure -- ``recordings`` is a list of dicts, one per recorded channel::

        {"label": "300 rpm",       # row key; rows are sorted by speed_rpm, then first appearance
         "speed_rpm": 300.0,       # pinion speed, for the row title and n_revolutions
         "fs_hz": 10_000.0,        # sample rate of `signal`
         "signal": np.ndarray,     # 1-D, e.g. SensorModel.apply output (m/s²)
         "condition": "healthy",   # overlay key within a row: "healthy" → blue, on top;
                                   # other conditions red, orange, ... (same colour in every row)
         # optional: "t0_s" (time of the first sample, default 0), "unit" (default "m/s²")
        }

    Recordings sharing a ``label`` are overlaid in that row (each (label, condition) pair at most
    once). Where a row holds the ``reference_condition`` and others, the middle column shows
    each other condition minus the reference, sample by sample over the time span shown (same
    sample rate; the shorter length): simulated with the same seed, the sensor noise cancels
    and what is left is what the fault adds, which the overlay hides under the reference.
    The column is left out when no row has such a pair (or ``reference_condition`` is None).

    time_span_s / n_revolutions : show only the first ``time_span_s`` seconds, or the first
        ``n_revolutions`` pinion revolutions (60 / speed_rpm s each), of each signal (at most
        one of them; None → all of it).
    Spectrum: the amplitude spectrum of each whole signal and of the difference (black), in
    dB re 1 unit with ``log_amplitude`` (else linear), up to ``max_frequency_hz`` (None →
    Nyquist). ``mesh_frequency_hz_by_label[label]`` gives f_m = Z1·n1/60 for each row: every
    mesh harmonic k·f_m in view is ticked at the top edge, and the ``n_harmonics`` strongest
    (in the reference's spectrum) are marked with a dashed line and labelled k·f_m.
    The PNG is ``width_in·dpi`` × ``n_rows·row_height_in·dpi`` pixels.
    """
    recs = _validate_recordings(recordings)
    if int(n_harmonics) != n_harmonics or n_harmonics < 0:
        raise ValueError(f"n_harmonics must be an integer >= 0, got {n_harmonics!r}")
    if not isinstance(mesh_frequency_hz_by_label, Mapping):
        raise ValueError("mesh_frequency_hz_by_label must be a mapping {label: f_m in Hz}")
    if time_span_s is not None and not (float(time_span_s) > 0):
        raise ValueError(f"time_span_s must be positive, got {time_span_s!r}")
    if n_revolutions is not None:
        require(time_span_s is None, "", "n_revolutions", n_revolutions, "cannot be given with time_span_s")
        positive_finite("", "n_revolutions", n_revolutions)
        require(all(r["speed_rpm"] > 0 for r in recs), "", "n_revolutions", n_revolutions,
                "needs every speed_rpm positive")
    if max_frequency_hz is not None and not (float(max_frequency_hz) > 0):
        raise ValueError(f"max_frequency_hz must be positive, got {max_frequency_hz!r}")

    styles = _styles([r["condition"] for r in recs])  # same colour per condition in every row
    rows: dict[str, list[dict]] = {}
    for r in recs:
        rows.setdefault(r["label"], []).append(r)
    order = sorted(rows, key=lambda lab: (rows[lab][0]["speed_rpm"], list(rows).index(lab)))
    fm_by_row = {}
    for lab in order:
        if lab not in mesh_frequency_hz_by_label:
            raise ValueError(f"mesh_frequency_hz_by_label has no entry for label {lab!r}")
        fm = float(mesh_frequency_hz_by_label[lab])
        if not (fm > 0 and math.isfinite(fm)):
            raise ValueError(f"mesh_frequency_hz_by_label[{lab!r}] must be positive, got {fm!r}")
        fm_by_row[lab] = fm
    # per row: the reference recording and the ones compared with it
    refs = {}
    for lab in order:
        ref = [r for r in rows[lab] if r["condition"] == reference_condition]
        others = [r for r in rows[lab] if r["condition"] != reference_condition]
        if ref and others:
            bad = [r["condition"] for r in others if r["fs_hz"] != ref[0]["fs_hz"]]
            if bad:
                raise ValueError(f"row {lab!r}: {bad} have another fs_hz than {reference_condition!r}")
            refs[lab] = (ref[0], others)
    n_cols = 3 if refs else 2

    n_rows = len(order)
    fig = new_figure((width_in, row_height_in * n_rows), dpi)
    axes = fig.subplots(n_rows, n_cols, squeeze=False,
                        gridspec_kw=dict(width_ratios=(1.0, 1.0, 1.2) if n_cols == 3 else (1.0, 1.2)))
    for i, lab in enumerate(order):
        ax_t, ax_f = axes[i][0], axes[i][-1]
        fm = fm_by_row[lab]
        unit = rows[lab][0]["unit"]
        speed = rows[lab][0]["speed_rpm"]
        row = lab if f"{speed:g}" in lab else f"{lab} ({speed:g} rpm)"
        nyq = min(r["fs_hz"] for r in rows[lab]) / 2.0
        f_hi = min(nyq, float(max_frequency_hz)) if max_frequency_hz is not None else nyq
        # the reference last, so that it is drawn on top where the traces coincide
        drawn = sorted(rows[lab], key=lambda r: r["condition"] == reference_condition)
        spectra = {}
        for r in drawn:
            sig, fs = r["signal"], r["fs_hz"]
            n_show = _shown_samples(r, time_span_s, n_revolutions)
            t = r["t0_s"] + np.arange(n_show) / fs
            style = styles[r["condition"]]
            # thin: a trace of hundreds of resonance cycles per mesh period is otherwise a block
            ax_t.plot(t, sig[:n_show], label=r["condition"], **{**style, "lw": 0.4})
            f, a = amplitude_spectrum(sig, fs)
            keep = f <= f_hi
            spectra[r["condition"]] = (f[keep], a[keep])
            ax_f.plot(f[keep], _to_db(a[keep]) if log_amplitude else a[keep], label=r["condition"], **style)
        shown = _shown_samples(rows[lab][0], time_span_s, n_revolutions)
        span = (f"first {float(n_revolutions):g} pinion revolutions ({shown / rows[lab][0]['fs_hz']:.2f} s)"
                if n_revolutions is not None else f"{shown / rows[lab][0]['fs_hz']:.2f} s")
        ax_t.set_title(f"{row}: acceleration, {span}", fontsize="small")
        ax_t.set_ylabel(f"Acceleration ({unit})", fontsize="small")
        ax_t.legend(loc="upper right", fontsize="x-small")
        if n_cols == 3:
            ax_d = axes[i][1]
            if lab in refs:
                ref, others = refs[lab]
                rms_ref = float(np.sqrt(np.mean(ref["signal"] ** 2)))
                notes = []
                for r in others:
                    n = min(r["signal"].size, ref["signal"].size)
                    d = r["signal"][:n] - ref["signal"][:n]
                    n_show = min(n, _shown_samples(r, time_span_s, n_revolutions))
                    name = f"{r['condition']} − {reference_condition}"
                    ax_d.plot(r["t0_s"] + np.arange(n_show) / r["fs_hz"], d[:n_show],
                              color=styles[r["condition"]]["color"], lw=0.8, label=name)
                    f, a = amplitude_spectrum(d, r["fs_hz"])
                    keep = f <= f_hi
                    ax_f.plot(f[keep], _to_db(a[keep]) if log_amplitude else a[keep], color="k", lw=0.4,
                              alpha=0.6, zorder=4, label=name)
                    rms = float(np.sqrt(np.mean(d ** 2)))
                    notes.append(f"{name}, RMS {rms:.3g} {unit} ({100 * rms / rms_ref:.2g} % of "
                                 f"{reference_condition})")
                ax_d.set_title(f"{row}: " + "; ".join(notes), fontsize="small")
                ax_d.set_ylabel(f"Difference ({unit})", fontsize="small")
                ax_d.axhline(0.0, color="0.4", lw=0.5, zorder=0)
                ax_d.legend(loc="upper right", fontsize="x-small")
            else:
                ax_d.set_axis_off()
        # mesh harmonics: a tick for each in view, a dashed line and a label for the strongest
        f0, a0 = spectra.get(reference_condition, next(iter(spectra.values())))
        ks = np.arange(1, int(f_hi // fm) + 1)
        ax_f.vlines(ks * fm, 0.96, 1.0, transform=ax_f.get_xaxis_transform(), color="0.2", lw=0.6)
        for k in _strongest_harmonics(f0, a0, fm, f_hi, int(n_harmonics)):
            ax_f.axvline(k * fm, color="0.35", lw=0.7, ls="--", zorder=0)
            ax_f.annotate("$f_m$" if k == 1 else f"${k}f_m$", xy=(k * fm, 0.96),
                          xycoords=("data", "axes fraction"), xytext=(2, -9), textcoords="offset points",
                          fontsize="x-small", color="0.15",
                          bbox=dict(boxstyle="round,pad=0.1", fc="white", ec="none", alpha=0.7))
        ax_f.set_xlim(0.0, f_hi)
        if log_amplitude:
            lv = _to_db(a0)
            ax_f.set_ylim(float(np.percentile(lv, 1.0)) - 10.0, float(lv.max()) + 10.0)
        ax_f.set_title(f"{row}: spectrum, $f_m$ = {fm:.1f} Hz (ticks: its harmonics)", fontsize="small")
        ax_f.set_ylabel(f"Amplitude (dB re 1 {unit})" if log_amplitude else f"Amplitude ({unit})",
                        fontsize="small")
        ax_f.legend(loc="lower left", fontsize="x-small", ncol=3, framealpha=0.85)
        for ax in axes[i]:
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.tick_params(labelsize="x-small")
        for ax in axes[i][:-1]:
            ax.set_xlabel("Time (s)", fontsize="small")
        ax_f.set_xlabel("Frequency (Hz)", fontsize="small")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    return save_png(fig, path)


# --------------------------------------------------------------------------------------------
# dynamic transmission error with ISO 1328 deviations (issue #14)
# --------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class TransmissionError:
    """The dynamic transmission error of one simulated pair over whole pinion revolutions.

    ``te_m`` is the mesh deflection ``delta = P^T q`` along the line of action (m) in steady
    state, sampled ``samples_per_revolution`` times per pinion revolution over
    ``n_revolutions`` revolutions; ``pinion_angle_rad`` is the nominal pinion angle, 0 at the
    first sample (tooth 0 of both gears enters mesh at every multiple of 2π).
    ``pairs_in_contact`` (0 = the teeth have separated) and ``mesh_force_n`` per sample.
    ``grade`` is the ISO 1328-1 class of both gears (None: perfect gears); ``pitted`` says
    whether the pinion has a pitted tooth (tooth 0, in mesh over the first ``contact_ratio``
    mesh periods of each revolution); ``reference`` names the case of the same pair
    without the pit (in the dict :func:`transmission_error_data` returns), or None.
    """

    label: str
    grade: int | None
    pitted: bool
    reference: str | None
    pinion_angle_rad: np.ndarray
    te_m: np.ndarray
    pairs_in_contact: np.ndarray
    mesh_force_n: np.ndarray
    samples_per_revolution: int
    n_revolutions: int
    speed_rpm: float
    torque_nm: float
    pinion_teeth: int
    wheel_teeth: int
    contact_ratio: float

    @property
    def sample_rate_hz(self) -> float:
        return self.samples_per_revolution * self.speed_rpm / 60.0

    def spectrum(self) -> tuple[np.ndarray, np.ndarray]:
        """``(pinion_order, amplitude_m)``: single-sided amplitude spectrum of ``te_m`` (DC
        bin = the mean). Rectangular window over the whole revolutions of the record: the
        steady-state TE repeats with the record when it spans the hunting period, so every
        pinion, wheel and mesh order falls on a bin and reads its amplitude exactly; the
        resolution is ``1 / n_revolutions`` pinion orders."""
        x = self.te_m
        a = np.abs(np.fft.rfft(x)) * (2.0 / x.size)
        a[0] /= 2.0
        if x.size % 2 == 0:
            a[-1] /= 2.0
        return np.arange(a.size) / self.n_revolutions, a

    def mesh_harmonic_bins(self) -> np.ndarray:
        """Boolean mask of :meth:`spectrum`'s bins at the mesh harmonics k·Z1 (k >= 1)."""
        k = np.arange(self.te_m.size // 2 + 1)
        step = self.pinion_teeth * self.n_revolutions
        return (k % step == 0) & (k > 0)

    @property
    def shaft_order_energy_m2(self) -> float:
        """Mean square (m²) of the TE at every order that is neither 0 nor a mesh harmonic:
        the shaft orders of both gears and their sidebands about the mesh harmonics."""
        _, a = self.spectrum()
        keep = ~self.mesh_harmonic_bins()
        keep[0] = False
        return float(np.sum(a[keep] ** 2) / 2.0)

    @property
    def mesh_harmonic_energy_m2(self) -> float:
        """Mean square (m²) of the TE at the mesh harmonics k·Z1, k >= 1."""
        _, a = self.spectrum()
        return float(np.sum(a[self.mesh_harmonic_bins()] ** 2) / 2.0)

    @property
    def rms_m(self) -> float:
        """RMS of the TE about its mean."""
        return float(np.std(self.te_m))

    @property
    def separated_fraction(self) -> float:
        """Fraction of the record with no tooth pair in contact."""
        return float(np.mean(self.pairs_in_contact == 0))

    def separations(self) -> list[tuple[float, float]]:
        """``(start, end)`` pinion angles (rad, record angle) of each interval with no pair
        in contact; a one-sample interval spans one sample step."""
        sep = np.concatenate([[False], self.pairs_in_contact == 0, [False]])
        edges = np.flatnonzero(np.diff(sep.astype(np.int8)))
        step = 2.0 * math.pi / self.samples_per_revolution
        phi = self.pinion_angle_rad
        return [(float(phi[i]), float(phi[j - 1] + step)) for i, j in zip(edges[::2], edges[1::2])]

    def revolution(self, index: int) -> slice:
        """The samples of revolution ``index`` (0-based) of the record."""
        i = int(index)
        require(0 <= i < self.n_revolutions, "TransmissionError", "revolution", index,
                f"must lie in [0, {self.n_revolutions - 1}]")
        n = self.samples_per_revolution
        return slice(i * n, (i + 1) * n)


def transmission_error_data(pair: GearPair | None = None, *, grades: Sequence[int] = (5, 8),
                            pitted_grade: int | None = None, severity: float = 0.25,
                            seed: int = 0, speed_rpm: float = 300.0, torque_nm: float = 11.9,
                            n_revolutions: int | None = None, settle_revolutions: int = 1,
                            samples_per_revolution: int | None = None
                            ) -> dict[str, TransmissionError]:
    """Simulate the dynamic transmission error of a pair with ISO 1328-1 deviations.

    Cases, by key (each :class:`TransmissionError` also has a longer ``label``), all on ``pair`` (default ``seed_19_48``) with the ``physical``
    dynamics preset (its mesh damping on the pair's mean TVMS) at constant ``speed_rpm`` and
    ``torque_nm``, one-sided tooth contacts (:func:`~gearml.physics.stiffness.mesh_excitation`
    + :func:`~gearml.physics.dynamics.simulate_dynamics_batch`):

    * ``"perfect"``: no deviations (the TE of the TVMS alone, mesh-periodic);
    * ``"grade G"`` for each ``G`` in ``grades``: both gears drawn by
      :func:`~gearml.physics.deviations.draw_pair_deviations` ``(pair, G, seed)``; the same
      seed gives the same deviations, scaled by sqrt(2) per class;
    * ``"grade P pitted"`` (``P = pitted_grade``, default ``grades[0]``; left out when
      ``severity`` is 0): the grade-``P`` pair with ``severity`` of the active flank of pinion
      tooth 0 pitted (:func:`~gearml.physics.faults.random_pitted_tooth`, 0.8 mm pits 0.4 mm
      deep, layout seed ``seed``), ``reference`` = ``"grade P"``.

    The record is ``n_revolutions`` pinion revolutions (default the hunting period
    ``Z2 / gcd(Z1, Z2)``: the wheel's deviations repeat with it, so the spectrum is a line
    spectrum) after ``settle_revolutions`` that let the start transient decay (the coupling
    modes, 5 % damped near 0.37 kHz, fall by e^-20 in one revolution at 300 rpm).
    ``samples_per_revolution`` defaults to the integer at or above one sample per four
    default RK4 steps (40 kHz: the 10 kHz subsampling would alias the TVMS steps' high
    harmonics onto the shaft orders); the step is set so that it divides a revolution.
    """
    pair = gear_pair_preset("seed_19_48") if pair is None else pair
    require(isinstance(pair, GearPair), "", "pair", pair, "must be a GearPair")
    grades = tuple(positive_int("", "grades", g) for g in grades)
    require(len(grades) >= 1 and len(set(grades)) == len(grades), "", "grades", grades,
            "must name at least one class, each once")
    rpm = positive_finite("", "speed_rpm", speed_rpm)
    z1, z2 = pair.pinion.teeth, pair.wheel.teeth
    n_rev = positive_int("", "n_revolutions", z2 // math.gcd(z1, z2) if n_revolutions is None
                         else n_revolutions)
    settle = positive_int("", "settle_revolutions", settle_revolutions, minimum=0)
    rev_s = 60.0 / rpm
    oe = 4
    spr = (math.ceil(rev_s / (DEFAULT_STEP_S["rk4"] * oe) - 1e-9) if samples_per_revolution is None
           else positive_int("", "samples_per_revolution", samples_per_revolution, minimum=16))
    step_s = rev_s / (spr * oe)

    k = mesh_stiffness(pair)
    params = dynamic_preset("physical", pair, k)
    cases: dict[str, tuple] = {"perfect": ("perfect gears", None, False, None, mesh_excitation(pair))}
    devs = {g: draw_pair_deviations(pair, g, seed) for g in grades}
    for g in grades:
        cases[f"grade {g}"] = (f"grade {g}, healthy", g, False, None,
                               mesh_excitation(pair, (), devs[g]))
    if pitted_grade is None:
        pitted_grade = grades[0]
    if severity:
        require(pitted_grade in devs, "", "pitted_grade", pitted_grade, f"must be one of grades {grades}")
        tooth = random_pitted_tooth(pair, severity, radius_m=0.8e-3, depth_m=0.4e-3, seed=seed)
        cases[f"grade {pitted_grade} pitted"] = (
            f"grade {pitted_grade}, {severity:.0%} of tooth 0 pitted", pitted_grade, True,
            f"grade {pitted_grade}",
            mesh_excitation(pair, (tooth,), devs[pitted_grade]))
    total = settle + n_rev
    # half a step past the last sample: the time grid ends at or before the duration
    speed = SpeedProfile.constant(rpm, total * rev_s + 0.5 * step_s)
    res = simulate_dynamics_batch(pair, params, [c[4] for c in cases.values()], speed, torque_nm,
                                  step_s=step_s, method="rk4", output_every=oe)
    keep = slice(settle * spr, total * spr)
    out = {}
    for b, (key, (label, g, pitted, ref, _)) in enumerate(cases.items()):
        phi = res.pinion_angle_rad[b, keep]
        out[key] = TransmissionError(
            label=label, grade=g, pitted=pitted, reference=ref,
            pinion_angle_rad=phi - 2.0 * math.pi * settle, te_m=res.mesh_deflection_m[b, keep].copy(),
            pairs_in_contact=res.pairs_in_contact[b, keep].copy(),
            mesh_force_n=res.mesh_force_n[b, keep].copy(), samples_per_revolution=spr,
            n_revolutions=n_rev, speed_rpm=rpm, torque_nm=float(torque_nm),
            pinion_teeth=z1, wheel_teeth=z2, contact_ratio=float(pair.contact_ratio))
    return out


def _db_re_1um(a_m: np.ndarray) -> np.ndarray:
    return 20.0 * np.log10(np.maximum(np.asarray(a_m, dtype=float), 1e-18) / 1e-6)


def _separation_marks(ax, te: TransmissionError, rev: slice, to_deg, label: bool) -> int:
    """Shade and flag (triangles at the top) the separations inside revolution ``rev``."""
    lo, hi = te.pinion_angle_rad[rev.start], te.pinion_angle_rad[rev.stop - 1]
    spans = [(a, b) for a, b in te.separations() if b > lo and a <= hi]
    for i, (a, b) in enumerate(spans):
        ax.axvspan(to_deg(a), to_deg(b), color="tab:orange", alpha=0.35, lw=0, zorder=1)
        ax.plot([to_deg(0.5 * (a + b))], [1.0], marker="v", ms=5, color="tab:orange",
                transform=ax.get_xaxis_transform(), clip_on=False, zorder=5,
                label="teeth separated (no pair in contact)" if (label and i == 0) else None)
    return len(spans)


def plot_transmission_error(
    data: Mapping[str, TransmissionError],
    path,
    *,
    revolution: int = 0,
    n_harmonics: int = 4,
    title: str | None = None,
    row_height_in: float = 3.0,
    width_in: float = 14.0,
    dpi: int = 100,
) -> Path:
    """Dynamic transmission error and its order spectrum, one row per case of ``data``
    (:func:`transmission_error_data`; its ``"perfect"`` case, if there, is the grey reference
    in the time panels of the healthy cases, not a row of its own).

    Left: the TE (µm along the line of action) over revolution ``revolution`` of the record
    versus pinion angle, tooth engagements dotted, intervals with no pair in contact shaded
    orange and flagged by a triangle. A pitted case (``reference`` set) shows the TE change
    the pit makes, pitted minus its reference, with the mesh of the pitted tooth shaded.
    Right: the amplitude spectrum of the TE (mean removed) in dB re 1 µm versus pinion order,
    0 to ``n_harmonics + 0.5`` mesh orders: every bin as a thin line, the pinion orders
    (integer: the pinion's shaft orders and their sidebands about the mesh harmonics) as
    dots, the wheel orders (multiples of Z1/Z2) as triangles, the mesh harmonics k·Z1 dashed
    and labelled; for a pitted case also the pinion-order lines of the change the pit makes.
    Every row's spectrum has the same dB range. The PNG is ``width_in·dpi`` ×
    ``(n_rows·row_height_in + 0.6)·dpi`` pixels.
    """
    if not isinstance(data, Mapping) or not data:
        raise ValueError("data must be a non-empty mapping {key: TransmissionError}")
    for key, te in data.items():
        if not isinstance(te, TransmissionError):
            raise ValueError(f"data[{key!r}] must be a TransmissionError, got {type(te).__name__}")
    if int(n_harmonics) != n_harmonics or n_harmonics < 1:
        raise ValueError(f"n_harmonics must be an integer >= 1, got {n_harmonics!r}")
    perfect = data.get("perfect")
    rows = [key for key in data if key != "perfect"] or list(data)
    for key in rows:
        ref = data[key].reference
        if ref is not None and ref not in data:
            raise ValueError(f"data[{key!r}].reference = {ref!r} is not in data")
    first = data[rows[0]]
    rev = first.revolution(revolution)
    z1, z2, rpm, n_rev = first.pinion_teeth, first.wheel_teeth, first.speed_rpm, first.n_revolutions
    max_order = (int(n_harmonics) + 0.5) * z1
    mesh_deg = 360.0 / z1

    def to_deg(phi):
        return np.degrees(np.asarray(phi) - 2.0 * math.pi * revolution)

    # the spectra, and which bins are pinion orders (k·n_rev) and wheel orders (k·Z1·n_rev/Z2)
    spectra, changes = {}, {}
    for key in rows:
        te = data[key]
        spectra[key] = te.spectrum()
        if te.reference is not None:
            changes[key] = TransmissionError(**{**te.__dict__, "te_m": te.te_m - data[te.reference].te_m})
    o = spectra[rows[0]][0]
    band = (o > 0) & (o <= max_order)
    k = np.arange(o.size)
    pinion_bins = band & (k % n_rev == 0)
    wheel_step = z1 * n_rev / z2
    wheel_bins = band & np.isclose(np.mod(k / wheel_step + 0.5, 1.0), 0.5) \
        if abs(wheel_step - round(wheel_step)) < 1e-9 else np.zeros_like(band)
    # one dB range for every spectrum: the loudest line (+5 dB) down to 10 dB under the
    # quietest row's median level, in 10 dB steps (the pit's lines included)
    levels = [_db_re_1um(a[band]) for _, a in spectra.values()]
    levels += [_db_re_1um(c.spectrum()[1][pinion_bins]) for c in changes.values()]
    top = 10.0 * math.ceil(max(lv.max() for lv in levels) / 10.0) + 5.0
    bottom = max(10.0 * math.floor(min(np.median(lv) for lv in levels) / 10.0) - 10.0, top - 120.0)

    n_rows = len(rows)
    fig = new_figure((width_in, row_height_in * n_rows + 0.6), dpi)
    axes = fig.subplots(n_rows, 2, squeeze=False, gridspec_kw=dict(width_ratios=(1.0, 1.3)))
    for i, key in enumerate(rows):
        te = data[key]
        ax_t, ax_f = axes[i]
        deg = to_deg(te.pinion_angle_rad[rev])
        for j in range(z1 + 1):
            ax_t.axvline(j * mesh_deg, color="0.75", lw=0.5, ls=":", zorder=0)
        colour = "tab:red" if te.pitted else "tab:blue"
        if key in changes:
            change = changes[key].te_m[rev] * 1e6
            ax_t.axvspan(0.0, te.contact_ratio * mesh_deg, color="tab:red", alpha=0.12, lw=0,
                         zorder=0, label="pitted tooth 0 in mesh")
            ax_t.plot(deg, change, color="tab:red", lw=0.9, zorder=3,
                      label=f"TE change: {te.label} − {data[te.reference].label}")
            ax_t.axhline(0.0, color="0.4", lw=0.5, zorder=1)
            ax_t.set_ylabel("TE change (µm)", fontsize="small")
            ax_t.set_title(f"{te.label}: TE change the pit makes (peak {np.abs(change).max():.2f} µm)",
                           fontsize="small")
            notes = [f"TE RMS {te.rms_m * 1e6:.2f} µm pitted, "
                     f"{data[te.reference].rms_m * 1e6:.2f} µm healthy"]
        else:
            if perfect is not None and perfect is not te:
                ax_t.plot(deg, perfect.te_m[rev] * 1e6, color="0.45", lw=0.8, zorder=2,
                          label=perfect.label)
            ax_t.plot(deg, te.te_m[rev] * 1e6, color=colour, lw=0.9, zorder=3, label=te.label)
            ax_t.set_ylabel("TE (µm)", fontsize="small")
            ax_t.set_title(f"{te.label}: TE p-p {np.ptp(te.te_m[rev]) * 1e6:.1f} µm in this rev, "
                           f"RMS {te.rms_m * 1e6:.2f} µm", fontsize="small")
            notes = []
        n_sep = len(te.separations())
        _separation_marks(ax_t, te, rev, to_deg, label=True)
        notes.append(f"{n_sep} separations in {n_rev} rev ({te.separated_fraction:.2%} of the time)"
                     if n_sep else f"teeth in contact throughout the {n_rev} rev")
        ax_t.annotate("\n".join(notes), xy=(0.99, 0.97), xycoords="axes fraction", va="top", ha="right",
                      fontsize="x-small", color="0.25",
                      bbox=dict(boxstyle="round,pad=0.2", fc="white", ec="none", alpha=0.8))
        ax_t.set_xlim(0.0, 360.0)
        ax_t.set_xticks(np.arange(0.0, 361.0, 45.0))

        o, a = spectra[key]
        db = _db_re_1um(a)
        ax_f.plot(o[band], db[band], color=colour, lw=0.4, alpha=0.35, zorder=1,
                  label=f"{te.label}, all orders")
        ax_f.plot(o[pinion_bins], db[pinion_bins], ls="none", marker="o", ms=2.6, color=colour,
                  zorder=3, label="pinion orders")
        if wheel_bins.any():
            ax_f.plot(o[wheel_bins], db[wheel_bins], ls="none", marker="^", ms=2.6,
                      color="tab:green", zorder=2, label="wheel orders")
        if key in changes:
            ca = _db_re_1um(changes[key].spectrum()[1])
            ax_f.plot(o[pinion_bins], ca[pinion_bins], ls="none", marker="x", ms=3.0, color="0.1",
                      zorder=4, label="TE change the pit makes (pinion orders)")
        for h in range(1, int(n_harmonics) + 1):
            ax_f.axvline(h * z1, color="0.35", lw=0.7, ls="--", zorder=0)
            ax_f.annotate(("$f_m$" if h == 1 else f"${h}f_m$") + f" ({h * z1})", xy=(h * z1, 1.0),
                          xycoords=("data", "axes fraction"), xytext=(3, -11),
                          textcoords="offset points", fontsize="x-small", color="0.25")
        ax_f.set_xlim(0.0, max_order)
        ax_f.set_ylim(bottom, top)
        ax_f.set_ylabel("TE amplitude (dB re 1 µm)", fontsize="small")
        shaft = math.sqrt(te.shaft_order_energy_m2) * 1e6
        mesh = math.sqrt(te.mesh_harmonic_energy_m2) * 1e6
        ax_f.set_title(f"{te.label}: RMS {shaft:.2f} µm at shaft orders + sidebands, "
                       f"{mesh:.2f} µm at mesh harmonics", fontsize="small")
        for ax in (ax_t, ax_f):
            ax.grid(True, lw=0.3, alpha=0.5)
            ax.tick_params(labelsize="x-small")
        ax_t.legend(loc="lower right", fontsize="x-small", ncol=2, framealpha=0.85)
        ax_f.legend(loc="upper right", fontsize="x-small", framealpha=0.85, ncol=2,
                    bbox_to_anchor=(1.0, 0.91))
        if i == n_rows - 1:
            ax_t.set_xlabel(f"Pinion angle in revolution {revolution + 1} of the record (deg; "
                            f"1 rev = {60.0 / rpm * 1e3:.0f} ms, dotted: tooth engagements)",
                            fontsize="small")
            ax_f.set_xlabel(f"Pinion order (1 order = {rpm / 60.0:g} Hz; {n_rev}-rev record, "
                            f"1/{n_rev}-order bins)", fontsize="small")
    fig.suptitle(title or (f"Dynamic transmission error along the line of action: "
                           f"{z1}/{z2} teeth at {rpm:g} rpm, {first.torque_nm:g} N m, ISO 1328-1 "
                           "deviations (one draw, scaled per grade)"), fontsize="medium")
    fig.tight_layout()
    return save_png(fig, path)
