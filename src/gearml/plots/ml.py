"""Figures for model evaluation (Agg canvas, returned as matplotlib Figures for MLflow).

Where colour carries a value (counts, accuracies, AUROCs, image levels) a colour bar names
it; the values are printed in the cells as well where there are few.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from gearml.plots.canvas import colour_bar, new_figure

__all__ = ["confusion_figure", "roc_figure", "reliability_figure", "coverage_figure", "condition_heatmap_figure",
           "learning_curve_figure",
           "importance_figure", "examples_figure", "indicator_auroc_figure", "modulation_subspace_figure"]


def _fig(w=5.0, h=4.0) -> Figure:
    return new_figure((w, h), 100)


def confusion_figure(cm: np.ndarray, labels, title: str, value_label: str = "count") -> Figure:
    """Confusion matrix ``cm`` (rows true, columns predicted ``labels``), counts in the cells
    and on the colour bar (``value_label``: what is counted)."""
    fig = _fig(2.2 + 0.7 * len(labels), 1.2 + 0.6 * len(labels))
    ax = fig.add_subplot()
    im = ax.imshow(cm, cmap="Blues", vmin=0)
    colour_bar(fig, im, ax, value_label)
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


def coverage_figure(table: pd.DataFrame, coverage: float, title: str, band: float = 0.02) -> Figure:
    """Empirical coverage of the conformal grade sets and area intervals per SNR and over
    all recordings (``table``: :func:`gearml.models.conformal.coverage_table`), with the
    nominal ``coverage`` line and the ``coverage +- band`` goal band; each bar is labelled
    with its mean set size (grades) or mean interval width (area fraction)."""
    t = table.reset_index(drop=True)
    fig = _fig(max(4.5, 1.6 + 1.1 * len(t)), 4.0)
    ax = fig.add_subplot()
    x = np.arange(len(t))
    w = 0.38
    # over the bars (translucent), so the band shows where a bar ends inside it
    ax.axhspan(coverage - band, coverage + band, color="C2", alpha=0.25, zorder=3,
               label=f"goal {coverage - band:.2f}-{coverage + band:.2f}")
    ax.axhline(coverage, color="k", ls=":", lw=0.9, zorder=4, label=f"nominal {coverage:.2f}")
    for off, col, extra, fmt, color, name in (
            (-w / 2, "set_coverage", "mean_set_size", "{:.2f} gr.", "C0", "grade set (label: mean size, grades)"),
            (w / 2, "area_coverage", "mean_area_width", "w {:.3f}", "C1",
             "area interval (label: mean width, area fraction)")):
        vals = t[col].to_numpy(float)
        if not np.isfinite(vals).any():
            continue
        ax.bar(x + off, np.nan_to_num(vals), w, color=color, label=name)
        for xi, v, e in zip(x + off, vals, t[extra].to_numpy(float)):
            if np.isfinite(v):
                ax.text(xi, min(v, 1.0) + 0.01, fmt.format(e), ha="center", va="bottom", fontsize=6, rotation=90)
    ax.set_xticks(x, [("all" if s == "all" else f"{s} dB" if s != "clean" else "clean") + f"\n(n={int(n)})"
                      for s, n in zip(t.snr_db, t.n)])
    ax.set_ylim(min(0.5, float(np.nanmin(t[["set_coverage", "area_coverage"]].to_numpy(float))) - 0.05), 1.3)
    ax.set_xlabel("SNR of the recordings (dB)")
    ax.set_ylabel("empirical coverage (fraction of recordings)")
    ax.set_title(f"conformal coverage, {title}", fontsize=9)
    ax.legend(fontsize=6, loc="upper center", ncol=2)
    fig.tight_layout()
    return fig


#: more distinct speeds or torques than this and the condition heat map bins them
CONDITION_MAX_LEVELS = 10
#: bins per axis of a binned condition heat map
CONDITION_BINS = 8


def _binned_conditions(table: pd.DataFrame) -> pd.DataFrame:
    """``table`` with an axis of more than :data:`CONDITION_MAX_LEVELS` distinct values
    (drawn operating points: each gearbox its own duty point) put into
    :data:`CONDITION_BINS` equal-width bins labelled by their range, the accuracy
    recording-weighted within a cell: one cell per distinct value made the full-size
    design's figure tens of thousands of cells (15 GB to render)."""
    t = table.copy()
    for col in ("speed_rpm", "torque_nm"):
        v = t[col].to_numpy(float)
        if len(np.unique(v)) <= CONDITION_MAX_LEVELS:
            continue
        edges = np.linspace(np.nanmin(v), np.nanmax(v), CONDITION_BINS + 1)
        idx = np.clip(np.digitize(v, edges[1:-1]), 0, CONDITION_BINS - 1)
        labels = np.array([f"{edges[i]:.3g}-{edges[i + 1]:.3g}" for i in range(CONDITION_BINS)])
        order = {lab: i for i, lab in enumerate(labels)}
        t[col] = pd.Categorical(labels[idx], categories=sorted(order, key=order.get), ordered=True)
    n = t["n"].to_numpy(float)
    t = t.assign(_hits=np.nan_to_num(t["accuracy"].to_numpy(float)) * n, _n=n)
    g = t.groupby(["torque_nm", "speed_rpm"], observed=True)[["_hits", "_n"]].sum().reset_index()
    return g.assign(accuracy=np.where(g._n > 0, g._hits / g._n.where(g._n > 0, 1.0), np.nan), n=g._n)


def _level_label(v) -> str:
    return f"{v:g}" if isinstance(v, (int, float, np.floating, np.integer)) else str(v)


def condition_heatmap_figure(table: pd.DataFrame, title: str) -> Figure:
    """Accuracy per operating condition: ``table`` has columns speed_rpm, torque_nm, accuracy
    (fraction correct, 0-1) and n (recordings); the colour scale is the whole 0-1 range, so
    that colours compare between runs. Drawn operating points (more than
    :data:`CONDITION_MAX_LEVELS` distinct values on an axis) are binned
    (:data:`CONDITION_BINS` ranges)."""
    binned = any(table[c].nunique() > CONDITION_MAX_LEVELS for c in ("speed_rpm", "torque_nm"))
    if binned:
        table = _binned_conditions(table)
    grid = table.pivot(index="torque_nm", columns="speed_rpm", values="accuracy").sort_index()
    counts = table.pivot(index="torque_nm", columns="speed_rpm", values="n").reindex_like(grid)
    fig = _fig(max(4.5, 2.5 + 1.0 * grid.shape[1]), 1.6 + 0.7 * grid.shape[0])
    ax = fig.add_subplot()
    im = ax.imshow(grid.values, cmap="RdYlGn", vmin=0, vmax=1, origin="lower", aspect="auto")
    colour_bar(fig, im, ax, "accuracy (fraction correct)")
    for (i, j), v in np.ndenumerate(grid.values):
        if np.isfinite(v):
            ax.text(j, i, f"{v:.2f}\n(n={int(counts.values[i, j])})", ha="center", va="center", fontsize=7)
    ax.set_xticks(range(grid.shape[1]), [_level_label(c) for c in grid.columns],
                  rotation=30 if binned else 0, fontsize=7 if binned else None)
    ax.set_yticks(range(grid.shape[0]), [_level_label(r) for r in grid.index], fontsize=7 if binned else None)
    ax.set_xlabel("speed (rpm)" + (", binned" if binned else ""))
    ax.set_ylabel("torque (N m)" + (", binned" if binned else ""))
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


def importance_figure(names, values, title: str, top: int = 20, xlabel: str = "importance") -> Figure:
    """The ``top`` features by ``values`` (largest at the top), as bars along ``xlabel`` (say
    which importance and its unit). Features at exactly zero are left out and counted in a
    note: a bar of zero length says nothing."""
    v = np.asarray(values, dtype=float)
    if v.ndim != 1 or len(names) != v.size:
        raise ValueError(f"names ({len(names)}) and values ({v.shape}) must be one value per name")
    nonzero = np.flatnonzero(v != 0.0)
    order = nonzero[np.argsort(v[nonzero], kind="stable")[::-1][:top]][::-1]
    fig = _fig(7, 1.3 + 0.25 * max(len(order), 2))
    ax = fig.add_subplot()
    ax.barh(np.arange(len(order)), v[order])
    ax.set_yticks(np.arange(len(order)), [names[i] for i in order], fontsize=7)
    ax.set_xlabel(xlabel, fontsize=8)
    n_zero = v.size - nonzero.size
    shown = (f"top {len(order)} of {nonzero.size} non-zero" if len(order) < nonzero.size
             else f"all {nonzero.size} non-zero")
    if not len(order):
        ax.set_title(f"{title}\nall {v.size} features at zero", fontsize=9)
        ax.annotate("no feature changes the score when permuted", xy=(0.5, 0.5), xycoords="axes fraction",
                    ha="center", va="center", fontsize=8, color="0.3")
        ax.set_xticks([])
    else:
        ax.axvline(0.0, color="0.3", lw=0.6)
        ax.set_title(f"{title}\n{shown}; {n_zero} of {v.size} at zero, not drawn" if n_zero else title,
                     fontsize=9)
    fig.tight_layout()
    return fig


def examples_figure(images: np.ndarray, rows: pd.DataFrame, pred_labels, title: str, *,
                    extent=None, xlabel: str = "image column", ylabel: str = "image row",
                    value_label: str = "image value") -> Figure:
    """One example image per row of ``rows`` (e.g. one per true grade), titled with the true
    (``grade_name``) and predicted label (green when they agree, red when not). ``extent``
    ``(x0, x1, y0, y1)`` places the images on their axes (``xlabel``, ``ylabel``, with units);
    one colour scale, fitted to all panels, on one colour bar (``value_label``)."""
    n = len(rows)
    imgs = [np.asarray(images[k][0], dtype=float) for k in range(n)]
    lo = min(float(np.min(im)) for im in imgs)
    hi = max(float(np.max(im)) for im in imgs)
    fig = _fig(1.2 + 2.3 * n, 3.0)
    axes = [fig.add_subplot(1, n, k + 1) for k in range(n)]
    for k, ax in enumerate(axes):
        im = ax.imshow(imgs[k], origin="lower", aspect="auto", cmap="magma", vmin=lo,
                       vmax=hi if hi > lo else lo + 1.0, extent=extent)
        true, pred = str(rows.iloc[k]["grade_name"]), str(pred_labels[k])
        ax.set_title(f"true {true}\npredicted {pred}", fontsize=7,
                     color="tab:green" if true == pred else "tab:red")
        ax.set_xlabel(xlabel, fontsize=7)
        ax.tick_params(labelsize=6)
        if k == 0:
            ax.set_ylabel(ylabel, fontsize=7)
        else:
            ax.tick_params(labelleft=False)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    colour_bar(fig, im, axes, value_label)
    return fig


def indicator_auroc_figure(table: pd.DataFrame) -> Figure:
    """``table``: one row per ``indicator``, AUROC columns ending in ``_auroc`` (gearml.validation.indicators)."""
    show = [c for c in table.columns if c.endswith("_auroc")]
    v = table[show].to_numpy(float)
    fig = _fig(2.6 + 0.8 * len(show), 1.0 + 0.22 * len(table))
    ax = fig.add_subplot()
    im = ax.imshow(v, cmap="RdYlGn", vmin=0, vmax=1, aspect="auto")
    colour_bar(fig, im, ax, "AUROC (0.5: chance)")
    for (i, j), x in np.ndenumerate(v):
        ax.text(j, i, f"{x:.2f}", ha="center", va="center", fontsize=6)
    ax.set_xticks(range(len(show)), [c.removesuffix("_auroc") for c in show], rotation=35,
                  ha="right", fontsize=7)
    ax.set_yticks(range(len(table)), table.indicator, fontsize=6)
    ax.set_title("fault-indicator AUROC (fault raises every indicator)", fontsize=8)
    fig.tight_layout()
    return fig


def modulation_subspace_figure(subspace, contact_ratio: float | None = None) -> Figure:
    """The learned modulation subspace (:class:`gearml.features.modulation.ModulationSubspace`):
    each direction's amplitude and phase modulation against the pinion angle after the
    tooth's engagement (mesh periods), with its share of the training vectors' variance, and
    the mean direction of the one-sided matched filter where the subspace has one (each
    direction then drawn with the sign that agrees with it: an SVD direction has none of its
    own, so runs are comparable); the tooth's contact (``contact_ratio`` mesh periods) shaded
    when given; the legend below the panels, clear of the curves."""
    from gearml.features.modulation import mean_modulation_functions, modulation_functions
    u = np.linspace(-0.5, 2.5, 301)
    f = modulation_functions(subspace, u)
    mean = None
    if subspace.mean_direction is not None:
        mean = mean_modulation_functions(subspace, u)
        signs = np.sign(np.asarray(subspace.directions, float) @ np.asarray(subspace.mean_direction, float))
        f = f * np.where(signs == 0, 1.0, signs)[:, None, None]
    fig = _fig(7.0, 5.4)
    axes = fig.subplots(2, 1, sharex=True)
    for ax, row, what in zip(axes, (0, 1), ("amplitude modulation a(u) (relative)",
                                            "phase modulation φ(u) (mesh periods)")):
        for i in range(subspace.dims):
            ax.plot(u, f[i, row], lw=1.4, label=f"direction {i + 1} ({subspace.variance_fraction[i]:.0%} of variance)")
        if mean is not None:
            ax.plot(u, mean[row], lw=1.2, ls="--", color="k",
                    label=f"mean direction: matched filter (resultant length {subspace.mean_resultant_length:.2f})")
        if contact_ratio is not None:
            ax.axvspan(0.0, contact_ratio, color="0.9", zorder=0,
                       label=f"tooth in contact (contact ratio {contact_ratio:.2f})")
        ax.axhline(0.0, color="0.5", lw=0.5)
        ax.set_ylabel(what, fontsize="small")
        ax.grid(True, lw=0.3, alpha=0.5)
    axes[1].set_xlabel("pinion angle after the tooth engages (mesh periods)")
    axes[0].set_title(f"Learned modulation subspace ({subspace.n_fitted} training recordings; unit-norm directions)",
                      fontsize="small")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize="x-small", frameon=False)
    fig.tight_layout(rect=(0, 0.09, 1, 1))
    return fig
