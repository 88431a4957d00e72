"""A small multi-task CNN on spectrogram (or order-map) images, trainable on 2 CPU cores.

One shared convolutional trunk, three heads: detection (healthy / faulty), severity
grade (ordinal classes as a softmax) and pitted-area fraction (regression). Inputs are
``(batch, 1, n_freq, n_time)`` float32 images, standardised per image inside the network
(so a housing gain or sensor sensitivity does not carry over as a cue).

:class:`CNNEstimator` (configured by one :class:`CNNConfig`) is the estimator used by
both ``python -m gearml.train`` (through :class:`CNNFamily`, ``model.family: cnn``) and
the rig experiments (:mod:`gearml.validation.rig`, detection head only). It trains with
AdamW, class-weighted cross-entropy, early stopping on the validation loss, and is
deterministic for a given seed (single-threaded data loading,
``torch.use_deterministic_algorithms``). Data are read batch by batch from the arrays it
is given, which may be ``numpy.memmap`` (nothing is loaded up front), and moved to the
configured device (``CNNConfig.device``: ``cpu``, or ``cuda`` -- see :func:`resolve_device`);
a logged model is always a CPU copy, so it loads and predicts where there is no GPU.

A calibrated detector (:meth:`CNNFamily.calibrate`) carries its calibration as a torch
module (:class:`DetectCalibration`) after the detection logit, so the logged ``detect``
model (exported with ``torch.export``) returns the calibrated P(faulty).
"""

from __future__ import annotations

import copy
import json
import logging
import math
import os
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import ClassVar

import numpy as np
import torch
from sklearn.metrics import roc_auc_score
from torch import nn
from tqdm.auto import tqdm

from gearml.common.checks import choice
from gearml.models.calibration import (CalibrationChoice, LogitScore, ScoreMap, calibrated_classifier, recording_weights,
                                       resolve_calibration, score_map)
from gearml.models.family import Predictions, Split, pip_requirements
from gearml.plots.ml import examples_figure, learning_curve_figure

log = logging.getLogger("gearml.models.cnn")

__all__ = ["DEVICES", "CNNConfig", "CNNEstimator", "CNNFamily", "CNNHistory", "DetectCalibration", "GearCNN",
           "TaskHead", "adapt_batchnorm", "resolve_device"]

#: ``trainer.device``: ``auto`` is cuda where torch sees a CUDA device, else cpu
DEVICES = ("auto", "cpu", "cuda")


def resolve_device(setting: str) -> str:
    """The torch device ``trainer.device = setting`` trains on: ``cpu``, ``cuda``, or for
    ``auto`` cuda when ``torch.cuda.is_available()`` else cpu. ``cuda`` where torch sees no
    CUDA device is a ValueError naming the setting (no silent fall-back to the CPU)."""
    choice("trainer", "device", setting, DEVICES)
    available = torch.cuda.is_available()
    if setting == "auto":
        return "cuda" if available else "cpu"
    if setting == "cuda" and not available:
        raise ValueError(f"trainer.device = 'cuda': torch {torch.__version__} sees no CUDA device "
                         "(torch.cuda.is_available() is False: no GPU, no driver, or a CPU-only torch "
                         "build); use trainer.device=auto or cpu")
    return setting


@dataclass(frozen=True)
class CNNConfig:
    """The network and its training: the ``model`` group of ``conf/train/model/cnn.yaml`` and
    the rig's ``cnn:`` block (``conf/rig/config.yaml``) resolve to one of these.

    ``standardize``: standardise each input image (for raw spectrograms, whose level is a
    sensor/housing gain); False for inputs already in noise-referenced units (the whitened
    TSA residual image), whose level above noise is the evidence. ``global_pool``: "avg",
    or "max" for a fault that lights up a few cells (one tooth) of an otherwise quiet image.
    ``area_weight``: weight of the pitted-area MSE in the loss (0: no area task).
    ``num_threads``: torch threads while training (None: leave torch's setting).
    ``device``: where the network trains and predicts, ``cpu`` or ``cuda`` (resolved from
    ``trainer.device`` by :func:`resolve_device`).
    """

    channels: tuple[int, ...] = (8, 16, 32, 64)   # per conv block; the last feeds the heads
    dropout: float = 0.2
    standardize: bool = True
    global_pool: str = "avg"
    epochs: int = 30
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 1e-4
    patience: int = 5                               # epochs without a better selection score
    # which epoch is kept: the lowest validation loss, or the highest validation detection
    # AUROC (ties: lower loss). Either way an epoch whose validation P(faulty) is constant
    # (an untrained or collapsed network) is kept only if every epoch is
    select_on: str = "val_loss"
    area_weight: float = 10.0
    num_threads: int | None = None
    device: str = "cpu"

    def __post_init__(self):
        def bad(name, why):
            raise ValueError(f"{name} = {getattr(self, name)!r}: {why}")
        if not self.channels or not all(isinstance(c, int) and c > 0 for c in self.channels):
            bad("channels", "must be a non-empty list of positive integers")
        if self.global_pool not in ("avg", "max"):
            bad("global_pool", "must be 'avg' or 'max'")
        if self.select_on not in ("val_loss", "val_auroc"):
            bad("select_on", "must be 'val_loss' or 'val_auroc'")
        for name in ("epochs", "batch_size", "patience"):
            if getattr(self, name) < 1:
                bad(name, "must be at least 1")
        if not 0.0 <= self.dropout < 1.0:
            bad("dropout", "must be in [0, 1)")
        if self.device not in ("cpu", "cuda"):
            bad("device", "must be 'cpu' or 'cuda'")

    @classmethod
    def from_dict(cls, d: dict, where: str = "model") -> CNNConfig:
        """Typed from a config mapping (``where`` names it in errors); an unknown key, or
        a value of the wrong type, is a ValueError naming ``where.key``."""
        known = {f.name: f for f in fields(cls)}
        unknown = sorted(set(d) - set(known))
        if unknown:
            raise ValueError(f"{where}.{unknown[0]} = {d[unknown[0]]!r}: not a CNN setting; "
                             f"known: {sorted(known)}")
        conv = {"channels": lambda v: tuple(int(c) for c in v), "standardize": bool,
                "global_pool": str, "select_on": str, "num_threads": lambda v: None if v is None else int(v),
                "device": str,
                "epochs": int, "batch_size": int, "patience": int,
                "dropout": float, "lr": float, "weight_decay": float, "area_weight": float}
        kw = {}
        for k, v in d.items():
            try:
                kw[k] = conv[k](v)
            except (TypeError, ValueError):
                raise ValueError(f"{where}.{k} = {v!r}: wrong type for a CNN setting") from None
        try:
            return cls(**kw)
        except ValueError as exc:
            raise ValueError(f"{where}.{exc}") from None


class _Standardize(nn.Module):
    def forward(self, x):
        mean = x.mean(dim=(1, 2, 3), keepdim=True)
        std = x.std(dim=(1, 2, 3), keepdim=True)
        return (x - mean) / (std + 1e-6)


class GearCNN(nn.Module):
    """Conv(3x3)-BN-ReLU-MaxPool blocks, global pool, three heads.

    ``standardize``: standardise each input image (for raw spectrograms, whose level is a
    sensor/housing gain); False for inputs already in noise-referenced units (the whitened
    TSA residual image), whose level above noise is the evidence. ``global_pool``: "avg", or
    "max" for a fault that lights up a few cells (one tooth) of an otherwise quiet image.
    """

    def __init__(self, n_grades: int, channels=CNNConfig.channels, dropout: float = CNNConfig.dropout,
                 standardize: bool = True, global_pool: str = "avg"):
        super().__init__()
        choice("", "global_pool", global_pool, ("avg", "max"), "must be 'avg' or 'max'")
        layers: list[nn.Module] = [_Standardize()] if standardize else []
        c_in = 1
        for i, c in enumerate(channels):
            layers += [nn.Conv2d(c_in, c, 3, padding=1, bias=False), nn.BatchNorm2d(c), nn.ReLU()]
            if i < len(channels) - 1:
                layers.append(nn.MaxPool2d(2))
            c_in = c
        pool = nn.AdaptiveAvgPool2d(1) if global_pool == "avg" else nn.AdaptiveMaxPool2d(1)
        layers += [pool, nn.Flatten(), nn.Dropout(dropout)]
        self.trunk = nn.Sequential(*layers)
        self.detect = nn.Linear(c_in, 2)
        self.grade = nn.Linear(c_in, n_grades)
        self.area = nn.Linear(c_in, 1)

    def forward(self, x):
        z = self.trunk(x)
        return self.detect(z), self.grade(z), self.area(z).squeeze(-1)


class DetectCalibration(nn.Module):
    """A fitted calibration (:class:`~gearml.models.calibration.ScoreMap`) of the detection
    logit ``z = det[:, 1] - det[:, 0]`` (the log-odds of the softmax) as a torch module:
    ``forward(det)`` -> P(faulty). In torch, not numpy, so a :class:`TaskHead` with it
    still exports (``torch.export``, MLflow's pt2 format) and runs on the input's device.

    sigmoid: ``1 / (1 + exp(a z + b))``; isotonic: ``z`` interpolated linearly in the
    step function's knots, clipped to the end values outside them (scikit-learn's
    ``IsotonicRegression(out_of_bounds="clip")``); none: the softmax's P(faulty).
    """

    def __init__(self, m: ScoreMap):
        super().__init__()
        self.method = m.method
        self.a, self.b = float(m.a), float(m.b)
        x, y = np.asarray(m.x, np.float64), np.asarray(m.y, np.float64)
        if self.method == "isotonic" and len(x) == 1:   # a constant map: two equal knots
            x, y = np.array([x[0] - 1.0, x[0] + 1.0]), np.array([y[0], y[0]])
        self.register_buffer("knots_x", torch.tensor(x, dtype=torch.float32))
        self.register_buffer("knots_y", torch.tensor(y, dtype=torch.float32))

    def forward(self, det: torch.Tensor) -> torch.Tensor:
        z = det[:, 1] - det[:, 0]
        if self.method == "sigmoid":
            return torch.sigmoid(-(self.a * z + self.b))
        if self.method == "isotonic":
            kx, ky = self.knots_x, self.knots_y
            i = torch.clamp(torch.searchsorted(kx, z.contiguous()), 1, kx.shape[0] - 1)
            x0, x1, y0, y1 = kx[i - 1], kx[i], ky[i - 1], ky[i]
            t = torch.clamp((z - x0) / (x1 - x0), 0.0, 1.0)
            return y0 + t * (y1 - y0)
        return torch.softmax(det, dim=-1)[:, 1]


class TaskHead(nn.Module):
    """One task of a trained :class:`GearCNN` as a stand-alone model for logging/serving:
    ``"detect"`` -> P(healthy), P(faulty), calibrated by ``calibration`` when given;
    ``"grade"`` -> grade probabilities."""

    def __init__(self, net: GearCNN, task: str, calibration: DetectCalibration | None = None):
        super().__init__()
        choice("", "task", task, ("detect", "grade"), "must be 'detect' or 'grade'")
        self.net = net
        self.task = task
        self.calibration = calibration if task == "detect" else None

    def forward(self, x):
        det, grade, _ = self.net(x)
        if self.task == "grade":
            return torch.softmax(grade, dim=-1)
        if self.calibration is None:
            return torch.softmax(det, dim=-1)
        p = self.calibration(det)
        return torch.stack([1.0 - p, p], dim=-1)


@dataclass
class CNNHistory:
    epochs: list[dict] = field(default_factory=list)
    best_epoch: int = -1
    stopped_early: bool = False
    #: the kept network's validation P(faulty) is constant (every epoch's was): it has not
    #: learned to tell recordings apart, and callers should not promote it
    degenerate: bool = False


#: validation P(faulty) with a smaller standard deviation than this is "constant"
_CONSTANT_OUTPUT_STD = 1e-3


def _auroc(y: np.ndarray, p: np.ndarray) -> float:
    """Detection AUROC (ties counted half); NaN without both classes."""
    if len(np.unique(y)) < 2:
        return float("nan")
    return float(roc_auc_score(y, p))


def _score(row: dict, select_on: str) -> tuple:
    """Larger is better: (eligible, primary, secondary) for the epoch's validation row."""
    eligible = row["val_p_faulty_std"] >= _CONSTANT_OUTPUT_STD
    if select_on == "val_auroc":
        auc = row["val_detect_auroc"]
        return (eligible, -math.inf if math.isnan(auc) else round(auc, 4), -row["val_loss"])
    return (eligible, -row["val_loss"], 0.0)


def _class_weights(y: np.ndarray, n: int) -> torch.Tensor:
    counts = np.bincount(y, minlength=n).astype(float)
    w = np.where(counts > 0, counts.sum() / (n * np.maximum(counts, 1)), 0.0)
    return torch.tensor(w, dtype=torch.float32)


def _batches(n: int, batch_size: int, rng: np.random.Generator | None):
    idx = np.arange(n) if rng is None else rng.permutation(n)
    for i in range(0, n, batch_size):
        yield np.sort(idx[i:i + batch_size])  # sorted: sequential reads of a memmap


def _tensor(images, idx, device="cpu") -> torch.Tensor:
    return torch.from_numpy(np.ascontiguousarray(images[idx], dtype=np.float32)).to(device)


def _device(net: nn.Module) -> torch.device:
    """The device a network's weights are on."""
    return next(net.parameters()).device


def _deterministic(device: str) -> None:
    """Deterministic kernels: required on the CPU; on CUDA the max-pool and adaptive-pool
    backward passes have no deterministic kernel, so there they only warn (a CUDA run is
    not bit-reproducible), and cuBLAS needs a fixed workspace (set before CUDA starts)."""
    if device == "cuda":
        os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
        torch.backends.cudnn.benchmark = False
        torch.use_deterministic_algorithms(True, warn_only=True)
    else:
        torch.use_deterministic_algorithms(True)


def _loss(out, yd, yg, ya, wd, wg, area_weight):
    det, grade, area = out
    return (nn.functional.cross_entropy(det, yd, weight=wd)
            + nn.functional.cross_entropy(grade, yg, weight=wg)
            + area_weight * nn.functional.mse_loss(area, ya))


class CNNEstimator:
    """:class:`GearCNN` trained and applied, scikit-learn style.

    ``fit`` keeps the weights of the best validation epoch (model selection only: report
    test metrics of this model, never the val score) in ``net_`` and the per-epoch
    losses in ``history_``. ``y_grade`` are class indices 0..n_grades-1, ``y_area``
    pitted-area fractions; a detection-only model has ``n_grades=1``, zero grades and
    areas and ``config.area_weight = 0``.
    """

    def __init__(self, config: CNNConfig | None = None, n_grades: int = 1, seed: int = 0):
        self.config = config if config is not None else CNNConfig()
        self.n_grades, self.seed = n_grades, seed

    def fit(self, images, y_detect, y_grade, y_area, *, val, on_epoch=None,
            progress: bool = False) -> CNNEstimator:
        """``val = (images, y_detect, y_grade, y_area)``: the early-stopping set, from
        recordings other than the test ones. ``on_epoch(epoch, metrics)`` is called after
        each epoch (for MLflow logging)."""
        if val is None or len(val) != 4:
            raise ValueError("val: (images, y_detect, y_grade, y_area) of the early-stopping set")
        c = self.config
        images_val, yv_detect, yv_grade, yv_area = val
        dev = c.device
        _deterministic(dev)
        torch.manual_seed(self.seed)          # seeds CUDA's generators too
        if c.num_threads:
            torch.set_num_threads(int(c.num_threads))
        rng = np.random.default_rng(self.seed)
        net = GearCNN(self.n_grades, c.channels, c.dropout, standardize=c.standardize,
                      global_pool=c.global_pool).to(dev)
        opt = torch.optim.AdamW(net.parameters(), lr=c.lr, weight_decay=c.weight_decay)
        y_detect, y_grade = np.asarray(y_detect, int), np.asarray(y_grade, int)
        y_area = np.asarray(y_area, np.float32)
        yv = (np.asarray(yv_detect, int), np.asarray(yv_grade, int), np.asarray(yv_area, np.float32))
        wd, wg = _class_weights(y_detect, 2).to(dev), _class_weights(y_grade, self.n_grades).to(dev)
        on = lambda a: torch.from_numpy(a).to(dev)   # noqa: E731  labels of a batch, on the device
        hist = CNNHistory()
        best, best_state, bad = None, None, 0
        for epoch in tqdm(range(c.epochs), desc="cnn epochs", disable=not progress, leave=False):
            net.train()
            total, n_seen = 0.0, 0
            for idx in _batches(len(y_detect), c.batch_size, rng):
                x = _tensor(images, idx, dev)
                opt.zero_grad()
                loss = _loss(net(x), on(y_detect[idx]), on(y_grade[idx]), on(y_area[idx]), wd, wg,
                             c.area_weight)
                loss.backward()
                opt.step()
                total += float(loss.detach()) * len(idx)
                n_seen += len(idx)
            val_loss, val_acc, p_val = _evaluate(net, images_val, yv, wd, wg, c.area_weight, c.batch_size)
            row = {"train_loss": total / n_seen, "val_loss": val_loss, "val_detect_accuracy": val_acc,
                   "val_detect_auroc": _auroc(yv[0], p_val), "val_p_faulty_std": float(np.std(p_val))}
            hist.epochs.append(row)
            if on_epoch is not None:
                on_epoch(epoch, row)
            score = _score(row, c.select_on)
            if best is None or score > best:
                best, best_state, bad = score, copy.deepcopy(net.state_dict()), 0
                hist.best_epoch = epoch
            else:
                bad += 1
                if bad >= c.patience:
                    hist.stopped_early = True
                    break
        net.load_state_dict(best_state)
        net.eval()
        hist.degenerate = not best[0]
        if hist.degenerate:
            log.warning("cnn: every epoch's validation P(faulty) is constant (std < %g): the network "
                        "has not learned to tell the validation recordings apart", _CONSTANT_OUTPUT_STD)
        self.net_, self.history_ = net, hist
        return self

    @torch.no_grad()
    def predict(self, images, batch_size: int = 256,
                calibration: DetectCalibration | None = None) -> Predictions:
        """P(faulty) (calibrated by ``calibration`` when given), grade probabilities and area
        estimate for every image."""
        net = self._fitted()
        net.eval()
        dev = _device(net)
        cal = (calibration if calibration is not None else DetectCalibration(ScoreMap("none"))).to(dev)
        p_det, p_grade, area = [], [], []
        for idx in _batches(len(images), batch_size, None):
            det, grade, a = net(_tensor(images, idx, dev))
            p_det.append(cal(det).cpu().numpy())
            p_grade.append(torch.softmax(grade, -1).cpu().numpy())
            area.append(a.cpu().numpy())
        return Predictions(np.concatenate(p_det), np.concatenate(p_grade), np.concatenate(area))

    @torch.no_grad()
    def detect_logits(self, images, batch_size: int = 256) -> np.ndarray:
        """The detection logit ``det[:, 1] - det[:, 0]`` (log-odds of P(faulty)) of every
        image, in float64: the score a calibration is fitted on (the softmax saturates)."""
        net = self._fitted()
        net.eval()
        dev = _device(net)
        out = []
        for idx in _batches(len(images), batch_size, None):
            det = net(_tensor(images, idx, dev))[0].double()
            out.append((det[:, 1] - det[:, 0]).cpu().numpy())
        return np.concatenate(out)

    def fine_tuned_detector(self, images, y, *, epochs: int, lr: float, seed: int = 0) -> CNNEstimator:
        """A copy trained further on labelled ``images`` for exactly ``epochs`` epochs
        (class-weighted cross-entropy on the detection head only, AdamW at ``lr``, the
        config's batch size and weight decay), e.g. to adapt a simulation-trained detector
        to a few real recordings. No early stopping: the caller decides what data it may
        spend. Batches of one are skipped (BatchNorm needs two)."""
        net = self._fitted()
        torch.manual_seed(seed)
        rng = np.random.default_rng(seed)
        out = copy.deepcopy(net)
        dev = _device(out)
        y = np.asarray(y, int)
        w = _class_weights(y, 2).to(dev)
        opt = torch.optim.AdamW(out.parameters(), lr=lr, weight_decay=self.config.weight_decay)
        out.train()
        for _ in range(int(epochs)):
            for idx in _batches(len(y), self.config.batch_size, rng):
                if len(idx) < 2:
                    continue
                opt.zero_grad()
                det = out(_tensor(images, idx, dev))[0]
                nn.functional.cross_entropy(det, torch.from_numpy(y[idx]).to(dev), weight=w).backward()
                opt.step()
        out.eval()
        return self._with_net(out)

    def adapted_batchnorm(self, images) -> CNNEstimator:
        """A copy whose BatchNorm statistics are those of ``images`` (AdaBN,
        :func:`adapt_batchnorm`)."""
        return self._with_net(adapt_batchnorm(self._fitted(), images))

    def _fitted(self) -> GearCNN:
        if not hasattr(self, "net_"):
            raise RuntimeError("CNNEstimator is not fitted: call fit first")
        return self.net_

    def _with_net(self, net: GearCNN) -> CNNEstimator:
        out = copy.copy(self)
        out.net_ = net
        return out


def _image_axes(run) -> dict:
    """The axes of the CNN images of MLflow ``run`` as :func:`~gearml.plots.ml.examples_figure`
    keywords, from the ``features.image`` params it logged and its dataset's sample rate
    (the ``dataset.path`` tag): the family is given the images, not how they were made."""
    p = run.data.params
    if p.get("features.image.kind") == "tsa_residual":
        n = int(p["features.image.n_freq"])
        return dict(extent=(0.0, 360.0, -0.5, n - 0.5), xlabel="pinion angle (deg)",
                    ylabel="order band (row; lowest first)",
                    value_label="whitened TSA residual (dB re its noise level)")
    try:
        card = json.loads((Path(run.data.tags["dataset.path"]) / "dataset.json").read_text())
        fs, duration = float(card["fs_hz"]), float(card["duration_s"])
        f_lo, f_hi, window = (p.get(f"features.{k}") for k in ("image.f_min_hz", "image.f_max_hz", "window_s"))
    except (KeyError, OSError, ValueError):
        return {}   # a run logged without them: the figure keeps its generic image-cell axes
    span = duration if window in (None, "None") else float(window)
    top = fs / 2.0 if f_hi in (None, "None") else float(f_hi)
    return dict(extent=(0.0, span, float(f_lo or 0.0), top), xlabel="time in the window (s)",
                ylabel="frequency (Hz)", value_label="STFT level (dB re 1 m/s²)")


class CNNFamily:
    """``model.family: cnn`` of ``python -m gearml.train``: one :class:`CNNEstimator` for
    the three tasks, logged as two MLflow pytorch models (:class:`TaskHead` ``detect`` and
    ``grade``) whose signature is an image tensor."""

    name: ClassVar[str] = "cnn"
    input_kind: ClassVar[str] = "images"

    def __init__(self, config: CNNConfig, seed: int = 0):
        self.config, self.seed = config, seed
        self.calibration_ = DetectCalibration(ScoreMap("none"))

    @property
    def device(self) -> str:
        """Where the network trains and predicts (``cpu`` or ``cuda``)."""
        return self.config.device

    @classmethod
    def from_config(cls, model: dict, seed: int, num_threads: int, device: str = "cpu") -> CNNFamily:
        """``device``: the ``trainer.device`` setting (auto, cpu, cuda; :func:`resolve_device`)."""
        # only the CNN's own keys: an experiment file shared by every family may set
        # another family's (experiment=train_ci sets model.n_estimators); threads and
        # device are the trainer's
        known = {f.name for f in fields(CNNConfig)} - {"num_threads", "device"}
        settings = {k: v for k, v in model.items() if k in known}
        return cls(CNNConfig.from_dict({**settings, "num_threads": num_threads,
                                        "device": resolve_device(device)}), seed=int(seed))

    def fit(self, train: Split, val: Split, n_grades: int, *, on_epoch=None, progress: bool = False):
        # ungraded windows train the grade head as grade 0 (the area and detection heads
        # carry their information); their grade is never scored
        self.estimator_ = CNNEstimator(self.config, n_grades, self.seed).fit(
            train.inputs, train.labels.detect, np.maximum(train.labels.grade, 0), train.labels.area,
            val=(val.inputs, val.labels.detect, np.maximum(val.labels.grade, 0), val.labels.area),
            on_epoch=on_epoch, progress=progress)
        self.calibration_ = DetectCalibration(ScoreMap("none"))
        self.calibration_choice_ = CalibrationChoice("none", "none")
        return self

    def calibrate(self, val: Split, method: str) -> CNNFamily:
        """Calibrate P(faulty) on ``val`` (:mod:`gearml.models.calibration`): the score is
        the detection logit, fitted by the same scikit-learn code as a boosting detector
        (:class:`~gearml.models.calibration.LogitScore`), then carried as a
        :class:`DetectCalibration` by ``predict`` and the logged detector. auto: the map
        with the lowest out-of-fold Brier score on the validation units (``calibration_choice_``)."""
        score = z = y = w = None
        if method != "none":             # none fits nothing: no pass over the validation images
            z = self.estimator_.detect_logits(val.inputs)[:, None]
            y, w = val.labels.detect, recording_weights(val.rows.recording_id)
            score = LogitScore().fit(z, y)
        self.calibration_choice_ = resolve_calibration(method, score, z, y, val.rows, w)
        method = self.calibration_choice_.method
        if method == "none":
            self.calibration_ = DetectCalibration(ScoreMap("none"))
            return self
        cal = calibrated_classifier(score, z, y, method, sample_weight=w)
        self.calibration_ = DetectCalibration(score_map(cal))
        return self

    def predict(self, inputs) -> Predictions:
        return self.estimator_.predict(inputs, calibration=self.calibration_)

    def log_diagnostics(self, val: Split, test: Split, test_pred: Predictions, grade_names) -> None:
        import mlflow   # lazy: about 2 s to import, and only a run logging needs it
        hist = self.estimator_.history_
        mlflow.log_metric("best_epoch", hist.best_epoch)
        mlflow.log_figure(learning_curve_figure(hist.epochs, hist.best_epoch), "plots/learning_curves.png")
        rows = test.rows.reset_index(drop=True)
        first = rows.drop_duplicates("grade_name").sort_values("grade")   # one per grade, in order
        ex_imgs = np.stack([test.inputs[i] for i in first.index])
        predicted = [grade_names[int(np.argmax(test_pred.grade_proba[i]))] for i in first.index]
        mlflow.log_figure(examples_figure(ex_imgs, first, predicted,
                                          "test images, the first of each true grade: true vs predicted grade",
                                          **_image_axes(mlflow.get_run(mlflow.active_run().info.run_id))),
                          "plots/example_spectrograms.png")

    def log_models(self, test_inputs, extra_files: dict[str, list[str]]) -> dict:
        example = np.ascontiguousarray(test_inputs[:2], dtype=np.float32)
        # a CPU copy, whatever the training device: the logged model loads without a GPU
        net = copy.deepcopy(self.estimator_.net_).cpu()
        cal = copy.deepcopy(self.calibration_).cpu()
        return {task: _log_torch(TaskHead(net, task, cal), name, example, extra_files[task])
                for task, name in (("detect", "detector"), ("grade", "grader"))}


def _log_torch(head: TaskHead, name: str, example: np.ndarray, extra_files: list[str]):
    import mlflow   # lazy, as above
    from mlflow.models import infer_signature
    head.eval()  # stack.md: logging in train mode bakes in BatchNorm/Dropout behaviour
    with torch.no_grad():
        out = head(torch.from_numpy(example)).numpy()
    sig = infer_signature(example, out)
    return mlflow.pytorch.log_model(head, name=name, signature=sig, input_example=example,
                                    pip_requirements=pip_requirements("cnn"),
                                    extra_files=extra_files)


@torch.no_grad()
def _evaluate(net, images, y, wd, wg, area_weight, batch_size):
    net.eval()
    dev = _device(net)
    yd, yg, ya = y
    on = lambda a: torch.from_numpy(a).to(dev)   # noqa: E731
    total, correct, probs = 0.0, 0, []
    for idx in _batches(len(yd), batch_size, None):
        out = net(_tensor(images, idx, dev))
        total += float(_loss(out, on(yd[idx]), on(yg[idx]), on(ya[idx]), wd, wg, area_weight)) * len(idx)
        correct += int((out[0].argmax(-1).cpu().numpy() == yd[idx]).sum())
        probs.append(torch.softmax(out[0], -1)[:, 1].cpu().numpy())
    return total / len(yd), correct / len(yd), np.concatenate(probs)


@torch.no_grad()
def adapt_batchnorm(net: GearCNN, images, batch_size: int = 256) -> GearCNN:
    """A copy of ``net`` whose BatchNorm running statistics are recomputed on ``images``
    (unlabelled target-domain inputs), all weights unchanged: AdaBN (Li et al. 2018,
    "Adaptive Batch Normalization for practical domain adaptation", Pattern Recognition 80).
    The statistics are the cumulative average over all batches, not a running one."""
    out = copy.deepcopy(net)
    bns = [m for m in out.modules() if isinstance(m, nn.modules.batchnorm._BatchNorm)]
    out.eval()
    for m in bns:
        m.reset_running_stats()
        m.momentum = None
        m.train()
    dev = _device(out)
    for idx in _batches(len(images), batch_size, None):
        out(_tensor(images, idx, dev))
    out.eval()
    return out
