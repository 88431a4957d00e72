"""A machine's healthy baseline, for baseline-relative models (``gearml.predict baseline=...``).

A model whose card says ``monitoring: baseline`` was trained on each recording's statistics
against its own gearbox's healthy baseline at the same operating point
(:mod:`gearml.features.baseline`). On real files the user gives that baseline: the
machine's first healthy recordings, as a folder or glob, or a table (``.csv`` /
``.parquet``) with a ``file`` column and optionally ``fs_hz``, ``speed_rpm``, ``torque_nm``
per file. :func:`build_baseline` reads them as the recordings to be scored are read
(channels, rate, speed, resampling of the predict settings), takes each one's pinion and
wheel TSA, and groups them by operating point: speed within :data:`POINT_MARGIN` (and
torque, where the table gives it). A recording is then compared with the baseline group at
its own speed (:meth:`MachineBaseline.columns`) -- leaving itself out if it is one of the
baseline files, as training does -- with the code the training features use
(:func:`gearml.features.baseline.baseline_columns`), so the inputs are the training inputs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from gearml.features.baseline import baseline_columns, recording_tsas, tsa_baseline
from gearml.features.modulation import ModulationSubspace, modulation_columns
from gearml.inference.recordings import (FileError, channel_specs, per_sample_rpm, read_table,
                                        recording_signals)
from gearml.io.readers import RecordingReadError, collect_paths, iter_recordings
from gearml.physics.geometry import gear_pair_preset

__all__ = ["POINT_MARGIN", "BaselinePoint", "MachineBaseline", "build_baseline"]

#: Two recordings are at the same operating point when their speeds (and torques, where
#: known) differ by less than this, relative: a speed-controlled machine holds its set
#: point far closer; a different duty point of a fleet is further apart.
POINT_MARGIN = 0.05


def _within(value: float, reference: float) -> bool:
    """``value`` within :data:`POINT_MARGIN` of ``reference`` (relative; False for NaN)."""
    return abs(value - reference) <= POINT_MARGIN * max(abs(reference), 1e-9)


@dataclass(frozen=True)
class BaselinePoint:
    """The baseline recordings of one operating point and their TSAs."""

    speed_rpm: float
    torque_nm: float                      # NaN where no table gave it
    files: tuple[str, ...]
    tsas: tuple[tuple, ...]               # per file: (pinion, wheel) TSAResult or None

    def baselines(self, exclude: str | None = None):
        """``(pinion, wheel)`` TSABaseline of the point's files (less ``exclude``), None for a
        shaft none of them covers; and the number of files used."""
        keep = [t for f, t in zip(self.files, self.tsas) if f != exclude]
        out = []
        for shaft in range(2):
            got = [t[shaft] for t in keep if t[shaft] is not None]
            out.append(tsa_baseline(got) if got else None)
        return tuple(out), len(keep)


@dataclass(frozen=True)
class MachineBaseline:
    """A machine's baseline: its operating points, and the files that could not be used."""

    points: tuple[BaselinePoint, ...]
    rejected: tuple[tuple[str, str], ...]   # (file, reason)
    source: str

    def point_for(self, speed_rpm: float, torque_nm: float = math.nan) -> BaselinePoint:
        """The point nearest in speed within :data:`POINT_MARGIN` (torques compared where both
        are known), else FileError ``no_baseline`` naming the points there are."""
        ok = [p for p in self.points
              if _within(p.speed_rpm, speed_rpm)
              and (math.isnan(torque_nm) or math.isnan(p.torque_nm) or _within(torque_nm, p.torque_nm))]
        if not ok:
            have = ", ".join(f"{p.speed_rpm:.1f} rpm" + ("" if math.isnan(p.torque_nm) else f" / {p.torque_nm:g} N m")
                             for p in self.points)
            raise FileError("no_baseline", f"no baseline recording within {POINT_MARGIN:.0%} of "
                                           f"{speed_rpm:.1f} rpm in baseline={self.source!r} (it has: {have})")
        return min(ok, key=lambda p: abs(p.speed_rpm - speed_rpm))

    def shafts_for(self, path: str, speed_rpm: float, torque_nm: float = math.nan):
        """``((pinion, wheel) TSABaseline, n files)`` of the point of one recording (itself
        left out if it is a baseline file); FileError ``no_baseline`` where none is usable."""
        point = self.point_for(speed_rpm, torque_nm)
        shafts, n = point.baselines(exclude=str(Path(path).resolve()))
        if n == 0 or shafts[0] is None:
            raise FileError("no_baseline", f"baseline={self.source!r}: the point at {point.speed_rpm:.1f} rpm "
                                           "holds only this recording (or none of its files covers 2 revolutions)")
        return shafts, n, point

    def columns(self, path: str, tsas, teeth, speed_rpm: float, torque_nm: float = math.nan,
                modulation: ModulationSubspace | None = None) -> tuple[dict, tuple]:
        """``(columns, shafts)``: the baseline-relative columns of one recording, whose
        ``(pinion, wheel)`` TSAs are ``tsas`` (:func:`~gearml.features.baseline.recording_tsas`),
        against its point, with ``n_baseline`` and ``baseline_speed_rpm`` (and, with the
        card's learned ``modulation`` subspace, :data:`~gearml.features.modulation.MODULATION_KEYS`);
        and the point's ``(pinion, wheel)`` TSABaseline (:meth:`shafts_for`)."""
        shafts, n, point = self.shafts_for(path, speed_rpm, torque_nm)
        cols = baseline_columns(tsas, shafts, teeth)
        if modulation is not None:
            cols.update(modulation_columns(tsas[0], shafts[0], teeth[0], modulation))
        return {**cols, "n_baseline": n, "baseline_speed_rpm": point.speed_rpm}, shafts


def _baseline_files(spec: str, cwd: Path) -> tuple[list[str], dict[str, dict]]:
    """The baseline's files and, for a table, its per-file rows."""
    p = Path(spec) if Path(spec).is_absolute() else cwd / spec
    if p.is_file() and p.suffix.lower() in (".csv", ".parquet"):
        table = read_table(p)
        if "file" not in table.columns:
            raise ValueError(f"baseline = {spec!r}: a table needs a 'file' column (and optionally "
                             "fs_hz, speed_rpm, torque_nm)")
        files, meta = [], {}
        for row in table.to_dict("records"):
            f = Path(str(row["file"]))
            f = (f if f.is_absolute() else p.parent / f).resolve()
            files.append(str(f))
            meta[str(f)] = row
        return files, meta
    try:
        found, errors = collect_paths(str(p))
    except RecordingReadError as exc:
        raise ValueError(f"baseline = {spec!r}: {exc}") from None
    if errors:
        raise ValueError(f"baseline = {spec!r}: {errors[0]}")
    return [str(Path(f).resolve()) for f in found], {}


def build_baseline(spec: str, settings, card, cwd: Path = Path("."), manifest_entry=None) -> MachineBaseline:
    """Read the baseline ``spec`` (folder, glob, file or table; see the module docstring)
    with the predict ``settings`` for the model of ``card``. ``manifest_entry(path)`` gives a
    file's row of the predict manifest, if any (a baseline table's own rows come first).
    Raises ValueError when no file gives a usable baseline (every reason listed)."""
    files, meta = _baseline_files(spec, cwd)
    pair = gear_pair_preset(card.gear_pair)
    teeth = (pair.pinion.teeth, pair.wheel.teeth)
    tsa_angle = card.features.get("tsa_angle", "speed")
    rejected, rows = [], []
    kw = dict(channels=channel_specs(settings.channels), fs_hz=settings.fs_hz,
              fs_policy=getattr(settings, "fs_policy", "strict"), min_samples=getattr(settings, "min_samples", 256))
    for path, rec in iter_recordings(files, **kw):
        path = str(Path(path).resolve())
        if isinstance(rec, RecordingReadError):
            rejected.append((path, f"{rec.reason}: {rec}"))
            continue
        m = meta.get(path) or (manifest_entry(path) if manifest_entry else None) or {}
        try:
            sig = recording_signals(rec, settings, m, float(card.fs_hz))
            acc = np.asarray(sig.acc, float)
            rpm = per_sample_rpm(sig, acc.size)
            tsas = recording_tsas(acc, sig.fs_hz, teeth, tach_v=sig.tach, rpm=rpm, tsa_angle=tsa_angle)
        except FileError as exc:
            rejected.append((path, f"{exc.reason}: {exc}"))
            continue
        except ValueError as exc:
            rejected.append((path, f"tsa: {exc}"))
            continue
        if tsas[0] is None:
            rejected.append((path, "too_short: fewer than 2 pinion revolutions"))
            continue
        torque = m.get("torque_nm")
        rows.append({"file": path, "speed_rpm": float(np.mean(rpm)),
                     "torque_nm": float(torque) if torque is not None and not pd.isna(torque) else math.nan,
                     "tsas": tsas})
    points: list[BaselinePoint] = []
    for r in sorted(rows, key=lambda r: r["speed_rpm"]):
        last = points[-1] if points else None
        same_point = last is not None and _within(r["speed_rpm"], last.speed_rpm) and (
            _within(r["torque_nm"], last.torque_nm) or (math.isnan(r["torque_nm"]) and math.isnan(last.torque_nm)))
        if same_point:
            n = len(last.files)
            points[-1] = BaselinePoint((last.speed_rpm * n + r["speed_rpm"]) / (n + 1), last.torque_nm,
                                       last.files + (r["file"],), last.tsas + (r["tsas"],))
        else:
            points.append(BaselinePoint(r["speed_rpm"], r["torque_nm"], (r["file"],), (r["tsas"],)))
    if not points:
        why = "; ".join(f"{Path(f).name}: {reason}" for f, reason in rejected[:5]) or "no files"
        raise ValueError(f"baseline = {spec!r}: no usable baseline recording ({why})")
    return MachineBaseline(tuple(points), tuple(rejected), spec)
