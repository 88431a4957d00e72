"""``python -m gearml.registry``: list registered gearml models and promote a version.

    python -m gearml.registry list
    python -m gearml.registry promote gearml-detector 3            # alias champion -> v3
    python -m gearml.registry promote gearml-detector @candidate   # champion -> the candidate
    python -m gearml.registry promote gearml-grader 2 --alias staging

Uses ``$MLFLOW_TRACKING_URI`` or ``sqlite:///<abs data>/mlflow.db`` (``--data-root``).
"""

from __future__ import annotations

import argparse
import sys

from mlflow import MlflowClient

from gearml.tracking.conventions import default_tracking_uri
from gearml.tracking.registry import RegistryError, list_models, promote


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m gearml.registry", description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--data-root", default="data", help="where mlflow.db lives (default data)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("list", help="registered models, versions, family, aliases and test metrics")
    pr = sub.add_parser("promote", help="point an alias (default champion) at a version")
    pr.add_argument("name")
    pr.add_argument("version", help="a version number, or @ALIAS for the version an alias points at")
    pr.add_argument("--alias", default="champion")
    args = ap.parse_args(argv)
    client = MlflowClient(default_tracking_uri(args.data_root))
    if args.cmd == "list":
        name = None
        for row in list_models(client):
            if row["name"] != name:
                name = row["name"]
                print(name)
            print(f"  v{row['version']:<4} {row['family'] + ' (' + row['model'] + ')':<20} {row['run_name']:<40} "
                  f"{row['metric']}={row['value']:.3f} "
                  f"{','.join(row['aliases'])}")
        return 0
    try:
        number = promote(client, args.name, args.version, args.alias)
    except RegistryError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{args.name}@{args.alias} -> version {number}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
