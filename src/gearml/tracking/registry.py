"""The model registry: list registered gearml models and point an alias at a version."""

from __future__ import annotations

from mlflow import MlflowClient
from mlflow.exceptions import MlflowException

__all__ = ["RegistryError", "list_models", "promote"]


class RegistryError(ValueError):
    """A registry request that cannot be met (unknown model or version)."""


def list_models(client: MlflowClient) -> list[dict]:
    """One row per registered version: model name, version, its family and model (version
    tags; ``?`` for versions registered before they were written), run name, the version's
    headline test metric (detectors: balanced accuracy, graders: macro-F1) and aliases."""
    rows = []
    for rm in client.search_registered_models():
        for mv in sorted(client.search_model_versions(f"name='{rm.name}'"), key=lambda m: int(m.version)):
            run = client.get_run(mv.run_id)
            key = "test_detect_balanced_accuracy" if "detector" in rm.name else "test_grade_macro_f1"
            rows.append({"name": rm.name, "version": int(mv.version), "family": mv.tags.get("family", "?"),
                         "model": mv.tags.get("model", "?"), "run_name": run.info.run_name,
                         "metric": key, "value": run.data.metrics.get(key, float("nan")),
                         "aliases": sorted(a for a, v in (rm.aliases or {}).items() if v == mv.version)})
    return rows


def promote(client: MlflowClient, name: str, version: str | int, alias: str = "champion") -> str:
    """Point ``name@alias`` at ``version`` -- a number, or ``@other`` for the version another
    alias points at (``@candidate``: promote the candidate); returns the version number.
    :class:`RegistryError` if the model, version or alias is unknown."""
    try:
        if str(version).startswith("@"):
            number = client.get_model_version_by_alias(name, str(version)[1:]).version
        else:
            number = client.get_model_version(name, str(version)).version
        client.set_registered_model_alias(name, alias, str(number))
    except MlflowException as exc:
        raise RegistryError(f"{name} version {version}: {exc.message}") from None
    return str(number)
