"""The conformal columns of a prediction row (``gearml.predict`` with a grader that
carries conformal calibration, :mod:`gearml.models.conformal`).

Kept apart from the row's other columns so that predict calls it in one place:

- ``grade_set``: the grades whose conformal p-value is at least ``1 - coverage``, as their
  names joined by ``|`` in grade order (e.g. ``moderate|severe``); it holds the true grade
  of ``coverage`` of recordings exchangeable with the calibration ones. ``grade_set_size``:
  how many.
- ``pitted_area_low`` / ``pitted_area_high``: the conformal interval of the pitted-area
  fraction (fraction of the tooth flank area, 0-1) around ``pitted_area_fraction``, scaled
  by ``pitted_area_fraction_std`` (normalized intervals, the default).
- Both per noise level when the grader was calibrated so (Mondrian bins over the row's
  ``tsa_noise_db``, the recording's TSA noise estimate); pooled over the levels when the row
  has none.
- ``conformal_coverage``: the nominal coverage of both.
"""

from __future__ import annotations

import numpy as np

from gearml.models.conformal import NOISE_COLUMN, set_labels

__all__ = ["CONFORMAL_COLUMNS", "conformal_columns"]

CONFORMAL_COLUMNS = ("grade_set", "grade_set_size", "pitted_area_low", "pitted_area_high", "conformal_coverage")


def conformal_columns(row: dict, grader) -> dict:
    """The :data:`CONFORMAL_COLUMNS` of a predict row that holds the grader's
    ``p_grade_<name>`` columns and ``pitted_area_fraction``; ``{}`` without a grader or
    when the grader carries no conformal calibration."""
    cp = getattr(grader, "conformal", None) if grader is not None else None
    if cp is None:
        return {}
    names = list(grader.card.grade_names)
    proba = np.array([[float(row[f"p_grade_{n}"]) for n in names]])
    noise = row.get(NOISE_COLUMN)
    if cp.mondrian and (noise is None or not np.isfinite(noise)):
        cp, noise = cp.without_bins(), None     # no noise estimate: the pooled (marginal) sets
    noise = None if noise is None else [float(noise)]
    in_set = cp.grade_sets(proba, noise)
    out = {"grade_set": set_labels(in_set, names)[0], "grade_set_size": int(in_set.sum()),
           "pitted_area_low": float("nan"), "pitted_area_high": float("nan"),
           "conformal_coverage": float(cp.coverage)}
    if row.get("pitted_area_fraction") is not None:
        spread = [float(row["pitted_area_fraction_std"])] if cp.area_normalized else None
        lo, hi = cp.area_intervals([float(row["pitted_area_fraction"])], spread, noise)[0]
        out.update(pitted_area_low=float(lo), pitted_area_high=float(hi))
    return out
