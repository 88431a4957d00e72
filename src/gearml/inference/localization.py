"""The faulty-tooth columns of a ``gearml.predict`` row (issue #17).

For a recording called faulty, :func:`tooth_columns` names the pinion tooth with
:func:`gearml.features.localization.locate_tooth` (the convention is stated there and in
``--help``): against the machine's healthy baseline at the operating point when
``baseline=`` is given, else from the TSA residual alone (cold). Where no tooth can be
named, the columns are empty and ``faulty_tooth_reason`` says why -- never a guess:

* ``not_faulty``: the verdict is healthy;
* ``no_tach``: no once-per-revolution tach channel, so the TSA has no fixed origin (a speed
  channel alone starts it wherever the file starts);
* ``too_short``: fewer than 2 pinion revolutions (no noise estimate);
* ``no_estimate``: the TSA carries no noise to reference the scores to.
"""

from __future__ import annotations

import numpy as np

from gearml.features.localization import locate_tooth

__all__ = ["TOOTH_COLUMNS", "tooth_columns"]

#: the columns :func:`tooth_columns` fills, in order
TOOTH_COLUMNS = ("faulty_tooth", "faulty_tooth_angle_deg", "faulty_tooth_score", "faulty_tooth_runner_up",
                 "faulty_tooth_runner_up_score", "faulty_tooth_method", "tooth_scores", "faulty_tooth_reason")


def _empty(reason: str) -> dict:
    out = {k: None for k in TOOTH_COLUMNS}
    out.update(faulty_tooth_method="", tooth_scores="", faulty_tooth_reason=reason)
    return out


def tooth_columns(called_faulty: bool, has_tach: bool, pinion_tsa, pinion_baseline, teeth: int,
                  subspace=None):
    """``(columns, location)``: the :data:`TOOTH_COLUMNS` of one recording and the
    :class:`~gearml.features.localization.ToothLocation` (None when no tooth is named).

    ``pinion_tsa``: the recording's pinion TSA referenced to the tach (None: fewer than 2
    revolutions); ``pinion_baseline``: the machine's pinion :class:`TSABaseline` at this
    operating point, or None (cold); ``subspace``: the model card's learned modulation
    subspace, if any (scores the teeth with it against the baseline). ``tooth_scores``: every tooth's z-score, tooth 0
    first, ``;``-separated."""
    if not called_faulty:
        return _empty("not_faulty"), None
    if not has_tach:
        return _empty("no_tach"), None
    if pinion_tsa is None:
        return _empty("too_short"), None
    loc = locate_tooth(pinion_tsa, teeth, pinion_baseline, subspace=subspace)   # used only with a baseline
    if loc is None:
        return _empty("no_estimate"), None
    return {"faulty_tooth": loc.tooth, "faulty_tooth_angle_deg": loc.angle_deg,
            "faulty_tooth_score": loc.score, "faulty_tooth_runner_up": loc.runner_up,
            "faulty_tooth_runner_up_score": loc.runner_up_score, "faulty_tooth_method": loc.method,
            "tooth_scores": ";".join(f"{v:.2f}" for v in np.asarray(loc.scores)),
            "faulty_tooth_reason": ""}, loc
