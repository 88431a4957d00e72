"""Dataset overview figure: class balance, design coverage (one colour scale and bar for
every class), one spectrum per grade."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from gearml.features.spectral import amplitude_spectrum
from gearml.plots.canvas import colour_bar, new_figure

__all__ = ["plot_dataset_overview"]


#: operating-point values per axis drawn as grid cells; more (drawn duty points) are binned
_MAX_GRID = 12


def _bin_centres(values: pd.Series, n: int = 8) -> list[float]:
    """Centres of ``n`` equal bins over the range of ``values`` (3 significant figures: the labels)."""
    edges = np.linspace(float(values.min()), float(values.max()), n + 1)
    return [float(f"{0.5 * (a + b):.3g}") for a, b in zip(edges[:-1], edges[1:])]


def _binned(values: pd.Series, centres: list[float]) -> np.ndarray:
    """Each value replaced by the centre of its bin (:func:`_bin_centres`)."""
    c = np.asarray(centres)
    return c[np.argmin(np.abs(values.to_numpy()[:, None] - c[None, :]), axis=1)]


def plot_dataset_overview(root, path) -> Path:
    """Write ``path`` (PNG) for the dataset at ``root`` (its manifest and shards).

    Works before ``dataset.json`` exists (reads ``manifest.parquet`` and the shards).
    """
    root = Path(root)
    manifest = pd.read_parquet(root / "manifest.parquet")
    classes = (manifest[["grade", "grade_name"]].drop_duplicates()
               .sort_values("grade").grade_name.tolist())
    n_cls = len(classes)
    fig = new_figure((4 + 3.2 * n_cls, 7.5), 100)
    gs = fig.add_gridspec(2, max(n_cls, 2) + 1)

    ax = fig.add_subplot(gs[0, 0])
    counts = manifest.groupby("grade_name").size().reindex(classes)
    ax.bar(range(n_cls), counts.values, color="tab:blue")
    ax.set_xticks(range(n_cls), classes, rotation=30, ha="right", fontsize=8)
    ax.set_ylabel("recordings")
    ax.set_title("class balance", fontsize=10)

    speeds = sorted(manifest.speed_rpm.unique())
    torques = sorted(manifest.torque_nm.unique())
    cells = manifest
    if len(speeds) > _MAX_GRID or len(torques) > _MAX_GRID:
        # drawn operating points (a fleet's per-unit duty points): counts in equal bins of
        # the speed and torque ranges, labelled by the bins' centres
        speeds, torques = _bin_centres(manifest.speed_rpm), _bin_centres(manifest.torque_nm)
        cells = manifest.assign(speed_rpm=_binned(manifest.speed_rpm, speeds),
                                torque_nm=_binned(manifest.torque_nm, torques))
    grids = {name: (cells[cells.grade_name == name].groupby(["torque_nm", "speed_rpm"]).size()
                    .unstack(fill_value=0).reindex(index=torques, columns=speeds, fill_value=0))
             for name in classes}
    # one scale for every class, twice the largest count, so that the counts printed in the
    # cells stay legible on the darkest cell
    top = 2 * max(1, max(int(g.values.max()) for g in grids.values()))
    cover = []
    for j, name in enumerate(classes):
        ax = fig.add_subplot(gs[0, j + 1])
        grid = grids[name]
        im = ax.imshow(grid.values, origin="lower", aspect="auto", cmap="Blues", vmin=0, vmax=top)
        cover.append(ax)
        for (r, c), v in np.ndenumerate(grid.values):
            ax.text(c, r, str(v), ha="center", va="center", fontsize=7)
        ax.set_xticks(range(len(speeds)), [f"{s:g}" for s in speeds], fontsize=7)
        ax.set_yticks(range(len(torques)), [f"{t:g}" for t in torques], fontsize=7)
        ax.set_xlabel("speed (rpm)", fontsize=8)
        if j == 0:
            ax.set_ylabel("torque (N m)", fontsize=8)
        ax.set_title(f"coverage: {name}", fontsize=9)

    ax = fig.add_subplot(gs[1, :])
    ref_speed = sorted(manifest.speed_rpm.unique())[manifest.speed_rpm.nunique() // 2]
    for name in classes:
        sub = manifest[(manifest.grade_name == name)]
        pick = sub[sub.speed_rpm == ref_speed]
        row = (pick if len(pick) else sub).iloc[0]
        arr = np.load(root / row["shard"], mmap_mode="r")[int(row["shard_row"])]
        f, a = amplitude_spectrum(np.asarray(arr[0], dtype=float), float(row["fs_hz"]))
        ax.semilogy(f, a + 1e-12, lw=0.6, label=f"{name} ({row['speed_rpm']:g} rpm, "
                                                 f"{row['pitted_area_fraction']:.0%} pitted)")
    ax.set_xlim(0.0, float(f[-1]))
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("amplitude (m/s²)")
    ax.set_title("one example spectrum per class", fontsize=10)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    # after the layout: a bar taking space from several grid cells defeats tight_layout
    colour_bar(fig, im, cover, "recordings per speed and torque", fontsize=7)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    tmp.replace(path)
    return path
