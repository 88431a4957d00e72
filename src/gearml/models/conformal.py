"""Split conformal prediction of the grade and the pitted area, by crepes.

The grader's probabilities and the pitted-area estimate are turned into a **grade set**
and an **area interval** per recording that hold the true grade / area with a stated
probability (``conformal.coverage``, 90 % by default) over recordings exchangeable with
the calibration ones (Vovk, Gammerman & Shafer 2005; Angelopoulos & Bates 2023, "A gentle
introduction to conformal prediction"). The guarantee is marginal and finite-sample:
``coverage <= P(covered) <= coverage + 1 / (n + 1)`` for ``n`` calibration recordings.

The library is crepes (Boström 2024, "Conformal prediction in Python with crepes",
PMLR 230): its :class:`crepes.ConformalClassifier` and :class:`crepes.ConformalRegressor`
are fitted on *score arrays* -- non-conformity scores and residuals -- not on estimators,
so the boosting family (scikit-learn estimators) and the CNN family (a torch module
whose logged grader returns probabilities) are served by the same code, at train time
and at inference from the logged model alike.

- Grade sets: non-conformity ``1 - p(true grade)`` (crepes' ``hinge``, the "LAC" score of
  Sadinle, Lei & Wasserman 2019: the smallest sets on average), non-smoothed p-values so
  that a recording always gets the same set (the smoothed ones draw a random number per
  recording); a grade is in the set when its p-value is at least ``1 - coverage``.
- Area intervals: normalized split conformal (crepes' ``sigmas``, Papadopoulos et al.
  2008): ``estimate +- q (spread + floor)`` with ``q`` the conformal quantile of the
  calibration residuals ``|true - estimate| / (spread + floor)``, clipped to [0, 1] (an area
  fraction; the clip loses no coverage). The estimate and the spread are the ones
  ``gearml.predict`` writes as ``pitted_area_fraction`` and ``pitted_area_fraction_std``:
  the mean and standard deviation of the grades' area ranges under the grade
  probabilities (:func:`grade_area_estimate`, :func:`grade_area_spread`) -- the logged
  models are the detector and the grader; the family's own area regressor is a training
  metric and is not logged. The spread makes the interval adapt: narrow where the grader
  is sure, wide where it hesitates between grades. On the fleet design it moved the
  coverage per SNR from 0.70 / 0.92 / 0.98 / 1.00 (0 / 10 / 20 / 30 dB; one width for all)
  to 0.85 / 0.90 / 0.89 / 0.90 at the same overall coverage and a 12 % narrower mean
  interval (README, "Calibrated uncertainty"). ``floor`` (:data:`AREA_SIGMA_FLOOR`) keeps a
  sure "healthy" (spread 0) from a zero-width interval. ``conformal.area_normalized=false``
  gives the plain ``estimate +- q`` of absolute residuals.

Everything is per recording: the grade probabilities of a recording's windows averaged,
as in the per-recording metrics and in predict. :class:`ConformalPredictor` keeps the
calibration scores themselves (a few thousand numbers at most), written beside the
logged grader as ``extra_files/conformal.json``, and rebuilds the crepes predictors from
them where it is loaded.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np
import pandas as pd

__all__ = ["CONFORMAL_FILE", "CONFORMAL_SPLITS", "NOISE_COLUMN", "ConformalConfig", "ConformalEvaluation", "ConformalPredictor",
           "coverage_table", "evaluate_conformal",
           "AREA_SIGMA_FLOOR", "grade_area_estimate", "grade_area_spread", "set_labels"]

#: The calibration scores' file among the logged grader's ``extra_files``.
CONFORMAL_FILE = "conformal.json"
#: the feature the Mondrian bins are taken over: the noise left in the pinion TSA relative to
#: its power, dB (gearml.features.tsa.tooth_sector_statistics ``noise_db``), an SNR estimate
NOISE_COLUMN = "tsa_noise_db"
#: Added to the grade-mixture spread before it scales an area residual: a tenth of the
#: narrowest grade's area range (slight: 0.03-0.08), so a confident "healthy" (spread 0)
#: still gets an interval of a few tenths of a percent rather than none
AREA_SIGMA_FLOOR = 0.005
#: What the calibration units are (ConformalConfig.split): ``auto`` uses the data split's
#: calibration units when it has them, else the validation units
CONFORMAL_SPLITS = ("auto", "calibration", "val")


@dataclass(frozen=True)
class ConformalConfig:
    """The ``conformal`` config group of ``python -m gearml.train`` (``conf/train/config.yaml``).

    ``coverage``: the nominal coverage of the grade sets and area intervals (null: no
    conformal prediction). ``split``: where they are calibrated -- ``calibration`` (the
    units of ``data.split.calibration_fraction``, never trained, early-stopped or tested
    on: exchangeable with the test units), ``val`` (the validation units, which also chose
    the early-stopping epoch, the sigmoid calibration and the detection threshold: only
    approximately exchangeable), or ``auto`` (calibration when the split has it, else val).
    """

    coverage: float | None = 0.9
    split: str = "auto"
    area_normalized: bool = True      # area intervals scaled by the grade-mixture spread
    # Mondrian bins over the TSA's own noise estimate (feature tsa_noise_db, known at
    # inference): coverage holds within each noise level, not only over their mix; 1: none
    noise_bins: int = 4

    def __post_init__(self):
        c = self.coverage
        if c is not None and (isinstance(c, bool) or not isinstance(c, (int, float)) or not 0.0 < float(c) < 1.0):
            raise ValueError(f"conformal.coverage = {c!r}: must be a probability in (0, 1) or null")
        if self.split not in CONFORMAL_SPLITS:
            raise ValueError(f"conformal.split = {self.split!r}: must be one of {list(CONFORMAL_SPLITS)}")
        b = self.noise_bins
        if isinstance(b, bool) or not isinstance(b, int) or b < 1:
            raise ValueError(f"conformal.noise_bins = {b!r}: must be an integer >= 1 (1: no bins)")


def grade_area_estimate(grade_proba, grade_area_fraction) -> np.ndarray:
    """The pitted-area estimate of grade probabilities ``(n, n_grades)``: their mean over
    the grades' area-fraction ranges' mid-points (the ``pitted_area_fraction`` of
    ``gearml.predict``). ``grade_area_fraction``: one ``[low, high]`` per grade."""
    mid = np.array([0.5 * (float(lo) + float(hi)) for lo, hi in grade_area_fraction])
    return np.asarray(grade_proba, dtype=float) @ mid


def grade_area_spread(grade_proba, grade_area_fraction) -> np.ndarray:
    """The standard deviation of the pitted area under grade probabilities ``(n, n_grades)``,
    each grade's area uniform over its range (``pitted_area_fraction_std`` of predict):
    within-range variance plus between-grade variance."""
    p = np.asarray(grade_proba, dtype=float)
    lo_hi = np.asarray(grade_area_fraction, dtype=float)
    mid, width = lo_hi.mean(1), lo_hi[:, 1] - lo_hi[:, 0]
    mean = p @ mid
    return np.sqrt(np.maximum(p @ (width ** 2 / 12 + mid ** 2) - mean ** 2, 0.0))


def set_labels(in_set: np.ndarray, names) -> list[str]:
    """Each row of a boolean ``(n, n_grades)`` set as the ``|``-joined grade names in it
    (grade order; an empty set is ``""``)."""
    names = list(names)
    return ["|".join(n for n, keep in zip(names, row) if keep) for row in np.asarray(in_set, bool)]


@dataclass(frozen=True)
class ConformalPredictor:
    """Split-conformal grade sets and area intervals at ``coverage``, from the calibration
    recordings' ``grade_scores`` (``1 - p(true grade)``), ``area_residuals``
    (``|true - estimated area|``) and, for normalized intervals, ``area_sigmas`` (each
    one's spread + ``area_sigma_floor``; empty: absolute intervals) -- :meth:`fit` computes
    them. ``split``, ``n_units`` and ``n_recordings`` say what they were calibrated on (the
    model card repeats them)."""

    coverage: float
    grade_scores: tuple[float, ...]
    area_residuals: tuple[float, ...]
    split: str = "calibration"
    n_units: int | None = None
    n_recordings: int = 0
    area_sigmas: tuple[float, ...] = ()
    area_sigma_floor: float | None = None
    #: Mondrian bins: interior edges (dB) of the noise-estimate bins, and the bin of each
    #: calibration grade score / area residual (empty: one bin, marginal coverage)
    noise_edges_db: tuple[float, ...] = ()
    grade_bins: tuple[int, ...] = ()
    area_bins: tuple[int, ...] = ()

    @property
    def area_normalized(self) -> bool:
        return bool(self.area_sigmas)

    def __post_init__(self):
        if not 0.0 < float(self.coverage) < 1.0:
            raise ValueError(f"ConformalPredictor.coverage = {self.coverage!r}: must lie in (0, 1)")
        if not self.grade_scores:
            raise ValueError("ConformalPredictor.grade_scores = (): needs the scores of at least one "
                             "calibration recording")
        if self.area_sigmas and len(self.area_sigmas) != len(self.area_residuals):
            raise ValueError(f"ConformalPredictor.area_sigmas: {len(self.area_sigmas)} for "
                             f"{len(self.area_residuals)} area residuals")
        if self.area_sigmas and (self.area_sigma_floor is None or not self.area_sigma_floor > 0):
            raise ValueError(f"ConformalPredictor.area_sigma_floor = {self.area_sigma_floor!r}: normalized "
                             "intervals need a positive floor")
        if self.noise_edges_db and (len(self.grade_bins) != len(self.grade_scores)
                                    or len(self.area_bins) != len(self.area_residuals)):
            raise ValueError("ConformalPredictor: with noise_edges_db every grade score and area residual "
                             f"needs its bin ({len(self.grade_bins)} bins for {len(self.grade_scores)} scores, "
                             f"{len(self.area_bins)} for {len(self.area_residuals)} residuals)")
        for name in ("grade_scores", "area_residuals", "area_sigmas", "noise_edges_db"):
            v = np.asarray(getattr(self, name), dtype=float)
            if v.size and not np.all(np.isfinite(v)):
                raise ValueError(f"ConformalPredictor.{name}: {int(np.sum(~np.isfinite(v)))} non-finite values")

    @classmethod
    def fit(cls, grade_proba, grade_true, area_estimate=None, area_true=None, area_spread=None, *,
            coverage: float = 0.9, split: str = "calibration", n_units: int | None = None,
            area_sigma_floor: float = AREA_SIGMA_FLOOR, noise_db=None, noise_bins: int = 1) -> ConformalPredictor:
        """Calibrate on recordings: ``grade_proba`` ``(n, n_grades)``, ``grade_true`` their
        grade indices (``-1``: ungraded, left out), ``area_estimate`` / ``area_true`` their
        estimated and true pitted-area fractions (None: no area intervals), ``area_spread``
        the estimate's spread (:func:`grade_area_spread`; None: absolute intervals).

        ``noise_db`` (each recording's noise estimate, the ``tsa_noise_db`` feature) with
        ``noise_bins`` > 1: Mondrian conformal (Vovk et al. 2005, ch. 4; crepes ``bins``)
        over ``noise_bins`` bins of equal calibration counts, so the coverage holds at each
        noise level (the marginal guarantee held over the SNR mix only: 0.85 at 0 dB, 0.92
        at 30 dB on the fleet design)."""
        from crepes.extras import hinge
        p = np.asarray(grade_proba, dtype=float)
        y = np.asarray(grade_true).astype(int)
        if p.ndim != 2 or len(p) != len(y):
            raise ValueError(f"ConformalPredictor.fit: grade_proba of shape {p.shape} and {len(y)} grades")
        g = y >= 0
        if not g.any():
            raise ValueError(f"conformal.split = {split!r}: no graded recording to calibrate the grade sets on")
        scores = hinge(p[g], np.arange(p.shape[1]), y[g])
        res: tuple[float, ...] = ()
        sig: tuple[float, ...] = ()
        if area_estimate is not None and area_true is not None:
            r = np.abs(np.asarray(area_true, float) - np.asarray(area_estimate, float))
            ok = np.isfinite(r)
            res = tuple(float(v) for v in r[ok])
            if area_spread is not None:
                sig = tuple(float(v) + float(area_sigma_floor) for v in np.asarray(area_spread, float)[ok])
        edges: tuple[float, ...] = ()
        gb: tuple[int, ...] = ()
        ab: tuple[int, ...] = ()
        if noise_db is not None and int(noise_bins) > 1:
            nd = np.asarray(noise_db, dtype=float)
            if nd.shape != y.shape or not np.all(np.isfinite(nd)):
                raise ValueError(f"ConformalPredictor.fit: noise_db must be {len(y)} finite values (one per recording)")
            edges = tuple(float(v) for v in np.unique(np.quantile(nd, np.arange(1, int(noise_bins)) / int(noise_bins))))
            bins = np.digitize(nd, edges)
            gb = tuple(int(v) for v in bins[g])
            if res:
                r_ok = np.isfinite(np.abs(np.asarray(area_true, float) - np.asarray(area_estimate, float)))
                ab = tuple(int(v) for v in bins[r_ok])
        return cls(coverage=float(coverage), grade_scores=tuple(float(s) for s in scores), area_residuals=res,
                   split=split, n_units=n_units, n_recordings=int(len(y)), area_sigmas=sig,
                   area_sigma_floor=float(area_sigma_floor) if sig else None,
                   noise_edges_db=edges, grade_bins=gb, area_bins=ab)

    # --- prediction (crepes) -----------------------------------------------------------

    @property
    def mondrian(self) -> bool:
        """Calibrated per noise-estimate bin (predictions then need ``noise_db``)."""
        return bool(self.noise_edges_db)

    def without_bins(self) -> ConformalPredictor:
        """The same calibration scores as one bin: marginal coverage over the calibration
        mix (for recordings without a noise estimate)."""
        return replace(self, noise_edges_db=(), grade_bins=(), area_bins=())

    def _bins(self, noise_db, n: int) -> np.ndarray | None:
        """The noise bin of ``n`` recordings (None without Mondrian bins)."""
        if not self.mondrian:
            return None
        if noise_db is None:
            raise ValueError("ConformalPredictor: calibrated per noise level (noise_edges_db); the "
                             "recordings' noise estimate (tsa_noise_db) is needed")
        nd = np.atleast_1d(np.asarray(noise_db, dtype=float))
        if nd.shape != (n,) or not np.all(np.isfinite(nd)):
            raise ValueError(f"ConformalPredictor: noise_db must be {n} finite values, got {nd.tolist()[:4]}")
        return np.digitize(nd, self.noise_edges_db)

    def _classifier(self):
        from crepes import ConformalClassifier
        bins = np.asarray(self.grade_bins, dtype=int) if self.mondrian else None
        return ConformalClassifier().fit(np.asarray(self.grade_scores, dtype=float), bins=bins)

    def grade_sets(self, grade_proba, noise_db=None) -> np.ndarray:
        """Boolean ``(n, n_grades)``: the grades in each recording's set (``noise_db``: the
        recordings' noise estimates, needed when calibrated per noise level). With too few
        calibration recordings for the coverage (``n < 1 / (1 - coverage) - 1``, in the
        recording's bin) every grade is in every set."""
        from crepes.extras import hinge
        p = np.atleast_2d(np.asarray(grade_proba, dtype=float))
        bins = self._bins(noise_db, len(p))
        return self._classifier().predict_set(hinge(p), confidence=self.coverage, smoothing=False,
                                              bins=bins).astype(bool)

    def area_intervals(self, area_estimate, area_spread=None, noise_db=None) -> np.ndarray:
        """``(n, 2)`` ``[low, high]`` area-fraction intervals around ``area_estimate``
        (normalized intervals: scaled by ``area_spread`` + the floor, which they need;
        ``noise_db`` as for :meth:`grade_sets`), clipped to [0, 1]; ``[0, 1]`` with too few
        calibration recordings (or none with an area: a NaN interval)."""
        est = np.atleast_1d(np.asarray(area_estimate, dtype=float))
        if not self.area_residuals:
            return np.full((len(est), 2), np.nan)
        from crepes import ConformalRegressor
        bins = self._bins(noise_db, len(est))
        cal_bins = np.asarray(self.area_bins, dtype=int) if self.mondrian else None
        kw = {} if bins is None else {"bins": bins}
        if self.area_normalized:
            if area_spread is None:
                raise ValueError("ConformalPredictor.area_intervals: normalized intervals need area_spread "
                                 "(pitted_area_fraction_std)")
            kw["sigmas"] = np.atleast_1d(np.asarray(area_spread, dtype=float)) + self.area_sigma_floor
            cr = ConformalRegressor().fit(np.asarray(self.area_residuals, dtype=float),
                                          sigmas=np.asarray(self.area_sigmas, dtype=float), bins=cal_bins)
        else:
            cr = ConformalRegressor().fit(np.asarray(self.area_residuals, dtype=float), bins=cal_bins)
        with warnings.catch_warnings():
            # too few calibration recordings: crepes warns and gives the widest interval,
            # here [0, 1] after the clip -- said in the docstring, not once per recording
            warnings.filterwarnings("ignore", message=".*calibration examples is too small")
            return cr.predict_int(est, confidence=self.coverage, y_min=0.0, y_max=1.0, **kw)

    # --- serialisation -----------------------------------------------------------------

    def to_dict(self) -> dict:
        return json.loads(json.dumps(asdict(self)))

    def write(self, path) -> Path:
        path = Path(path)
        path.write_text(json.dumps(self.to_dict()))
        return path

    @classmethod
    def from_dict(cls, d: dict, source: str = CONFORMAL_FILE) -> ConformalPredictor:
        if not isinstance(d, dict):
            raise ValueError(f"{source}: a conformal predictor is a JSON object, got {type(d).__name__}")
        known = {"coverage", "grade_scores", "area_residuals", "split", "n_units", "n_recordings",
                 "area_sigmas", "area_sigma_floor", "noise_edges_db", "grade_bins", "area_bins"}
        unknown = sorted(set(d) - known)
        if unknown:
            raise ValueError(f"{source}: unknown field {unknown[0]!r}")
        try:
            return cls(**{**d, "grade_scores": tuple(d.get("grade_scores", ())),
                          "area_residuals": tuple(d.get("area_residuals", ())),
                          "area_sigmas": tuple(d.get("area_sigmas", ())),
                          "noise_edges_db": tuple(d.get("noise_edges_db", ())),
                          "grade_bins": tuple(d.get("grade_bins", ())), "area_bins": tuple(d.get("area_bins", ()))})
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def read(cls, path) -> ConformalPredictor:
        path = Path(path)
        try:
            d = json.loads(path.read_text())
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not valid JSON ({exc})") from None
        return cls.from_dict(d, str(path))


def coverage_table(covered_set, set_size, covered_area=None, area_width=None, snr_db=None) -> pd.DataFrame:
    """Empirical coverage per SNR and overall (row ``snr_db`` = ``"all"``): ``n``,
    ``set_coverage``, ``mean_set_size``, ``area_coverage``, ``mean_area_width`` (NaN where
    a quantity is not given). ``snr_db``: each recording's SNR (None or NaN: "clean")."""
    n = len(np.asarray(covered_set))
    df = pd.DataFrame({"set": np.asarray(covered_set, float), "size": np.asarray(set_size, float),
                       "area": np.full(n, np.nan) if covered_area is None else np.asarray(covered_area, float),
                       "width": np.full(n, np.nan) if area_width is None else np.asarray(area_width, float)})
    snr = pd.Series(np.full(n, np.nan) if snr_db is None else np.asarray(snr_db, float))

    def summary(part: pd.DataFrame) -> dict:
        return {"n": len(part), "set_coverage": part.set.mean(), "mean_set_size": part["size"].mean(),
                "area_coverage": part.area.mean() if part.area.notna().any() else np.nan,
                "mean_area_width": part.width.mean() if part.width.notna().any() else np.nan}

    rows = [{"snr_db": "all", **summary(df)}]
    if snr.notna().any():
        for v, part in df.groupby(snr.fillna(np.inf).to_numpy(), sort=True):
            rows.append({"snr_db": "clean" if np.isinf(v) else f"{v:g}", **summary(part)})
    return pd.DataFrame(rows)


@dataclass(frozen=True)
class ConformalEvaluation:
    """What :func:`evaluate_conformal` measures on labelled recordings: ``metrics``
    (``set_coverage``, ``mean_set_size``, ``area_coverage``, ``mean_area_width``, and the
    same per SNR as ``<name>_snr<db>``), the per-SNR ``table`` (:func:`coverage_table`),
    and per recording ``in_set`` (boolean, n x n_grades) and ``intervals`` (n x 2)."""

    metrics: dict
    table: pd.DataFrame
    in_set: np.ndarray
    intervals: np.ndarray


def evaluate_conformal(cp: ConformalPredictor, grade_proba, grade_true, area_estimate=None, area_true=None,
                       snr_db=None, area_spread=None, noise_db=None) -> ConformalEvaluation:
    """Empirical coverage of ``cp``'s sets and intervals on recordings with known grades
    (``grade_true`` indices, ``-1``: ungraded, not scored for the sets) and, where given,
    known pitted areas (NaN: not scored for the intervals); ``noise_db``: the recordings'
    noise estimates (needed for a predictor calibrated per noise level)."""
    p = np.asarray(grade_proba, dtype=float)
    y = np.asarray(grade_true).astype(int)
    in_set = cp.grade_sets(p, noise_db)
    g = y >= 0
    covered = np.where(g, in_set[np.arange(len(y)), np.maximum(y, 0)], np.nan)
    size = np.where(g, in_set.sum(1), np.nan)
    ca = width = None
    intervals = np.full((len(y), 2), np.nan)
    if area_estimate is not None and area_true is not None and cp.area_residuals:
        intervals = cp.area_intervals(area_estimate, area_spread, noise_db)
        a = np.asarray(area_true, dtype=float)
        ok = np.isfinite(a)
        ca = np.where(ok, (intervals[:, 0] <= a) & (a <= intervals[:, 1]), np.nan)
        width = np.where(ok, intervals[:, 1] - intervals[:, 0], np.nan)
    # the set columns of ungraded recordings are NaN: each quantity over its own recordings
    table = coverage_table(covered, size, ca, width, snr_db)
    metrics: dict = {}
    for _, r in table.iterrows():
        suffix = "" if r.snr_db == "all" else f"_snr{r.snr_db}"
        for k in ("set_coverage", "mean_set_size", "area_coverage", "mean_area_width"):
            if np.isfinite(r[k]):
                metrics[f"{k}{suffix}"] = float(r[k])
    return ConformalEvaluation(metrics, table, in_set, intervals)
