"""Figures for model evaluation (Agg canvas, returned as matplotlib Figures for MLflow)."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from gearml.plots.canvas import new_figure

__all__ = ["confusion_figure", "roc_figure", "reliability_figure", "condition_heatmap_figure", "learning_curve_figure",
           "importance_figure", "examples_figure", "indicator_auroc_figure"]


def _fig(w=5.0, h=4.0) -> Figure:
    return new_figure((w, h), 100)


def confusion_figure(cm: np.ndarray, labels, title: str) -> Figure:
    fig = _fig(1.2 + 0.7 * len(labels), 1.0 + 0.6 * len(labels))
    ax = fig.add_subplot()
    ax.imshow(cm, cmap="Blues")
    for (i, j), v in np.ndenumerate(cm):
        ax.text(j, i, str(v), ha="center", va="center",
                color="white" if v > cm.max() / 2 else "black", fontsize=8)
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right", fontsize=8)
    ax.set_yticks(range(len(labels)), labels, fontsize=8)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def roc_figure(curves: dict[str, tuple[np.ndarray, np.ndarray, float]]) -> Figure:
    fig = _fig()
    ax = fig.add_subplot()
    for name, (fpr, tpr, auc) in curves.items():
        ax.plot(fpr, tpr, label=f"{name} (AUROC {auc:.3f})")
    ax.plot([0, 1], [0, 1], "k:", lw=0.8)
    ax.set_xlabel("false positive rate")
    ax.set_ylabel("true positive rate")
    ax.set_title("detection ROC, test recordings", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return fig


def reliability_figure(table: pd.DataFrame, ece: float, raw: tuple[pd.DataFrame, float] | None = None) -> Figure:
    """Reliability diagram of P(faulty) per test recording: observed faulty fraction against
    the mean predicted probability per bin (``gearml.models.metrics.reliability_table``),
    marker area by the bin's count, the diagonal = perfectly calibrated. ``raw``: the
    table and ECE of the probabilities before calibration, drawn beside them."""
    fig = _fig()
    ax = fig.add_subplot()
    ax.plot([0, 1], [0, 1], "k:", lw=0.8, label="perfectly calibrated")
    curves = [(table, ece, "C0", "model")]
    if raw is not None:
        curves = [(raw[0], raw[1], "C7", "before calibration"), (table, ece, "C0", "calibrated model")]
    for t, e, color, name in curves:
        if not len(t):
            continue
        ax.plot(t.p_mean, t.faulty_fraction, "-", color=color, lw=1)
        ax.scatter(t.p_mean, t.faulty_fraction, s=12 + 60 * t.n / t.n.max(), color=color,
                   label=f"{name} (ECE {e:.3f}; marker area: recordings per bin)")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1)
    ax.set_xlabel("mean predicted P(faulty) in the bin")
    ax.set_ylabel("observed fraction faulty")
    ax.set_title("detection reliability, test recordings (10 equal-width bins)", fontsize=9)
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return fig


def condition_heatmap_figure(table: pd.DataFrame, title: str) -> Figure:
    """``table``: columns speed_rpm, torque_nm, accuracy, n."""
    grid = table.pivot(index="torque_nm", columns="speed_rpm", values="accuracy").sort_index()
    counts = table.pivot(index="torque_nm", columns="speed_rpm", values="n").reindex_like(grid)
    fig = _fig(1.5 + 1.0 * grid.shape[1], 1.2 + 0.7 * grid.shape[0])
    ax = fig.add_subplot()
    ax.imshow(grid.values, cmap="RdYlGn", vmin=0, vmax=1, origin="lower", aspect="auto")
    for (i, j), v in np.ndenumerate(grid.values):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2f}\n(n={int(counts.values[i, j])})", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(grid.shape[1]), [f"{c:g}" for c in grid.columns])
    ax.set_yticks(range(grid.shape[0]), [f"{r:g}" for r in grid.index])
    ax.set_xlabel("speed (rpm)")
    ax.set_ylabel("torque (N m)")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def learning_curve_figure(epochs: list[dict], best_epoch: int) -> Figure:
    fig = _fig(6, 3.5)
    ax = fig.add_subplot()
    e = np.arange(len(epochs))
    ax.plot(e, [r["train_loss"] for r in epochs], label="train loss")
    ax.plot(e, [r["val_loss"] for r in epochs], label="validation loss")
    ax.axvline(best_epoch, color="k", ls=":", lw=0.8, label=f"kept epoch {best_epoch}")
    ax.set_xlabel("epoch")
    ax.set_ylabel("loss")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def importance_figure(names, values, title: str, top: int = 20) -> Figure:
    order = np.argsort(values)[::-1][:top][::-1]
    fig = _fig(6, 0.8 + 0.25 * len(order))
    ax = fig.add_subplot()
    ax.barh(np.arange(len(order)), np.asarray(values)[order])
    ax.set_yticks(np.arange(len(order)), [names[i] for i in order], fontsize=7)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    return fig


def examples_figure(images: np.ndarray, rows: pd.DataFrame, pred_labels, title: str) -> Figure:
    """One example image per true class, titled with true and predicted label."""
    n = len(rows)
    fig = _fig(2.2 * n, 2.6)
    for k in range(n):
        ax = fig.add_subplot(1, n, k + 1)
        ax.imshow(np.asarray(images[k][0]), origin="lower", aspect="auto", cmap="magma")
        r = rows.iloc[k]
        ax.set_title(f"true {r['grade_name']}\npred {pred_labels[k]}", fontsize=7)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    return fig


def indicator_auroc_figure(table: pd.DataFrame) -> Figure:
    """``table``: one row per ``indicator``, AUROC columns ending in ``_auroc`` (gearml.validation.indicators)."""
    show = [c for c in table.columns if c.endswith("_auroc")]
    v = table[show].to_numpy(float)
    fig = _fig(1.6 + 0.8 * len(show), 1.0 + 0.22 * len(table))
    ax = fig.add_subplot()
    ax.imshow(v, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    for (i, j), x in np.ndenumerate(v):
        ax.text(j, i, f"{x:.2f}", ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(show)), [c.removesuffix("_auroc") for c in show], rotation=35,
                  ha="right", fontsize=7)
    ax.set_yticks(range(len(table)), table.indicator, fontsize=6)
    ax.set_title("fault-indicator AUROC (fault raises every indicator)", fontsize=8)
    fig.tight_layout()
    return fig
