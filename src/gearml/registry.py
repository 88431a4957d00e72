"""``python -m gearml.registry``: list registered gearml models and promote a version.

    python -m gearml.registry list
    python -m gearml.registry promote gearml-detector 3            # alias champion -> v3
    python -m gearml.registry promote gearml-grader 2 --alias staging

Uses ``$MLFLOW_TRACKING_URI`` or ``sqlite:///<abs data>/mlflow.db`` (``--data-root``).
"""

from __future__ import annotations

import argparse
import sys


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gearml.registry", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--data-root", default="data", help="where mlflow.db lives (default data)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="registered models, versions, aliases and test metrics")
    pr = sub.add_parser("promote", help="point an alias (default champion) at a version")
    pr.add_argument("name")
    pr.add_argument("version")
    pr.add_argument("--alias", default="champion")
    args = ap.parse_args(argv)

    from mlflow import MlflowClient
    from mlflow.exceptions import MlflowException

    from .tracking import default_tracking_uri
    client = MlflowClient(default_tracking_uri(args.data_root))
    if args.cmd == "list":
        for rm in client.search_registered_models():
            print(rm.name)
            for mv in sorted(client.search_model_versions(f"name='{rm.name}'"), key=lambda m: int(m.version)):
                run = client.get_run(mv.run_id)
                key = "test_detect_balanced_accuracy" if "detector" in rm.name else "test_grade_macro_f1"
                val = run.data.metrics.get(key, float("nan"))
                alias = ",".join(a for a, v in (rm.aliases or {}).items() if v == mv.version)
                print(f"  v{mv.version:<4} {run.info.run_name:<40} {key}={val:.3f} {alias}")
        return 0
    try:
        client.get_model_version(args.name, args.version)
        client.set_registered_model_alias(args.name, args.alias, args.version)
    except MlflowException as exc:
        print(f"error: {args.name} version {args.version}: {exc.message}", file=sys.stderr)
        return 2
    print(f"{args.name}@{args.alias} -> version {args.version}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
