"""Learning curve: held-out score against the number of training recordings (issue #15).

    .venv/bin/python benchmarks/learning_curve.py [--experiment fleet] [--targets 1000 3000 10000]
        [--model hgb] [-- extra train overrides]

Runs ``python -m gearml.train experiment=<experiment> data.split.train_units=N`` for the
numbers of training gearboxes N that give about ``--targets`` monitored training recordings
(nested subsets, the SNR levels in proportion: ``gearml.datasets.splits.limit_train_units``;
the same validation and test units every time), then logs one MLflow run
``learning-curve|<dataset>|<model>`` in the training experiment with the test metrics at
step = training recordings (overall and per SNR), ``plots/learning_curve.png`` and
``tables/learning_curve.csv``. Prints the table and one ``RESULT`` line with the fitted
exponent of ``1 - AUROC ~ n^-a`` (the score's gain per doubling of the data: is the data
or the model the limit?).

The feature cache is shared by all sizes (it is keyed by the dataset and the feature
config), so the first run pays for the features and the others only train.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]


def _compose(experiment: str, extra: list[str]):
    from gearml._app import compose_config
    from gearml.training.run import RunContext, TrainConfig
    raw = compose_config("train", [f"experiment={experiment}", *extra])
    public, _ = RunContext.split(raw)
    return raw, TrainConfig.from_dict(public)


def _monitored_per_train_unit(cfg) -> tuple[float, int, pd.DataFrame]:
    """Mean monitored (non-baseline) recordings per training unit, the number of training
    units, and the manifest with its split."""
    from gearml.datasets.store import open_dataset
    ds = open_dataset(cfg.data.path(ROOT))
    man = ds.manifest.assign(split=cfg.data.split.assign(ds.manifest).to_numpy())
    train = man[(man.split == "train") & ~man.baseline.astype(bool)]
    n_units = train.unit_id.nunique()
    return len(train) / n_units, n_units, man


def _run_train(experiment: str, n_units: int, model: str, extra: list[str]) -> float:
    cmd = [sys.executable, "-m", "gearml.train", f"experiment={experiment}", f"model={model}",
           f"data.split.train_units={n_units}", *extra]
    print("$", " ".join(cmd[1:]), flush=True)
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, check=True)
    return time.perf_counter() - t0


def _latest_run(client, experiment_id: str, n_units: int, model: str):
    token = f"data.split.train_units={n_units}"
    runs = client.search_runs([experiment_id], filter_string=f"tags.`hydra.overrides` LIKE '%{token}%'",
                              order_by=["attributes.start_time DESC"], max_results=50)
    runs = [r for r in runs if r.data.tags.get("model.name") == model
            and token in r.data.tags.get("hydra.overrides", "").split()]
    if not runs:
        raise RuntimeError(f"no MLflow run found for train_units={n_units}, model {model}")
    return runs[0]


def _per_snr_auroc(client, run) -> dict[float, float]:
    from sklearn.metrics import roc_auc_score
    path = client.download_artifacts(run.info.run_id, "tables/test_predictions.parquet")
    pred = pd.read_parquet(path)
    out = {}
    for snr, g in pred.groupby(pred.snr_db.fillna(np.inf)):
        y = (g.grade > 0).to_numpy()
        if 0 < y.sum() < len(y):
            out[float(snr)] = float(roc_auc_score(y, g.p_faulty))
    return out


def _plot(table: pd.DataFrame, path: Path, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 4.2), constrained_layout=True)
    ax.plot(table.n_train, table.test_detect_auroc, "o-", color="k", lw=2, label="all test units")
    for col in sorted(c for c in table.columns if c.startswith("auroc_snr")):
        ax.plot(table.n_train, table[col], "o--", lw=1, label=f"{col[len('auroc_snr'):]} dB")
    ax.set_xscale("log")
    ax.set_xticks(table.n_train.to_numpy(), [f"{int(v):,}" for v in table.n_train])
    ax.minorticks_off()
    ax.set_xlabel("monitored training recordings (log scale)")
    ax.set_ylabel("test AUROC per recording (held-out units)")
    lo = float(np.nanmin(table.filter(like="auroc").to_numpy()))
    ax.set_ylim(max(0.0, lo - 0.05), 1.0)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(title="SNR", fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    ax.set_title(title, fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--experiment", default="fleet")
    ap.add_argument("--targets", type=int, nargs="+", default=[1000, 3000, 10000],
                    help="monitored training recordings wanted (rounded to whole units)")
    ap.add_argument("--model", default="hgb")
    ap.add_argument("extra", nargs="*", help="further train overrides (after --)")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")

    raw, cfg = _compose(args.experiment, [f"model={args.model}", *args.extra])
    per_unit, n_avail, man = _monitored_per_train_unit(cfg)
    sizes = sorted({min(n_avail, max(1, math.ceil(t / per_unit))) for t in args.targets})
    print(f"{args.experiment}: {n_avail} training units, {per_unit:.1f} monitored recordings "
          f"each; sizes (units) {sizes}", flush=True)
    walls = {n: _run_train(args.experiment, n, args.model, args.extra) for n in sizes}

    import mlflow
    from mlflow.tracking import MlflowClient

    from gearml.datasets.splits import limit_train_units
    uri = cfg.logger.uri(cfg.data_root, str(ROOT))
    client = MlflowClient(uri)
    exp = client.get_experiment_by_name(cfg.logger.experiment)
    rows = []
    for n in sizes:
        run = _latest_run(client, exp.experiment_id, n, args.model)
        split = limit_train_units(man, man.split, n, cfg.data.split.seed)   # the run's exact count
        row = {"train_units": n, "n_train": int(((split == "train") & ~man.baseline.astype(bool)).sum()),
               "run_id": run.info.run_id, "wall_s": walls[n]}
        for k in ("test_detect_auroc", "test_detect_balanced_accuracy", "test_grade_macro_f1",
                  "test_detect_ece"):
            row[k] = run.data.metrics.get(k, float("nan"))
        row.update({f"auroc_snr{s:g}": v for s, v in _per_snr_auroc(client, run).items()})
        rows.append(row)
    table = pd.DataFrame(rows)
    print(table.drop(columns="run_id").to_string(index=False, float_format=lambda v: f"{v:.3f}"))

    err = 1.0 - table.test_detect_auroc.to_numpy()
    slope = (float(np.polyfit(np.log(table.n_train), np.log(np.maximum(err, 1e-6)), 1)[0])
             if len(table) > 1 else float("nan"))
    dataset = Path(cfg.data.dataset).name
    mlflow.set_tracking_uri(uri)
    mlflow.set_experiment(cfg.logger.experiment)
    out = ROOT / "data" / "learning_curve"
    out.mkdir(parents=True, exist_ok=True)
    with mlflow.start_run(run_name=f"learning-curve|{dataset}|{args.model}",
                          tags={"kind": "learning-curve", "dataset.name": dataset,
                                "model.name": args.model,
                                "child_runs": ",".join(table.run_id)},
                          description=(f"Test AUROC of {args.model} against the number of monitored "
                                       f"training recordings of {dataset} (nested unit subsets; "
                                       f"same val/test units). 1 - AUROC ~ n^{slope:.2f}.")):
        for _, r in table.iterrows():
            step = int(r.n_train)
            mlflow.log_metrics({k: float(v) for k, v in r.items()
                                if k.startswith(("test_", "auroc_snr")) and np.isfinite(v)}, step=step)
        mlflow.log_metric("error_exponent", slope)
        csv, png = out / f"{dataset}_{args.model}.csv", out / f"{dataset}_{args.model}.png"
        table.to_csv(csv, index=False)
        _plot(table, png, f"{args.model} on {dataset}: test AUROC vs training data")
        mlflow.log_artifact(str(csv), "tables")
        mlflow.log_artifact(str(png), "plots")
    print(f"figure: {png}")
    print("RESULT " + " ".join([
        "n_train=" + ",".join(str(int(v)) for v in table.n_train),
        "auroc=" + ",".join(f"{v:.3f}" for v in table.test_detect_auroc),
        f"error_exponent={slope:.2f}",
        "wall_s=" + ",".join(f"{v:.0f}" for v in table.wall_s)]))


if __name__ == "__main__":
    main()
