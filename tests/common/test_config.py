"""gearml.common.config: typed config objects from Hydra's plain dicts."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import pytest

from gearml.common.config import closest, from_dict, to_dict


class AppError(ValueError):
    pass


@dataclass(frozen=True)
class Executor:
    kind: Literal["local", "dask"] = "local"
    n_jobs: int | None = -1
    address: str | None = None


@dataclass(frozen=True)
class Job:
    input: str
    rate_hz: float = 10e3
    plots: bool = False
    speeds_rpm: tuple[float, ...] = (100.0, 300.0)
    pair: tuple[int, int] = (19, 48)
    channels: dict[str, int | str | None] = field(default_factory=dict)
    executor: Executor = Executor()

    def __post_init__(self):
        if self.rate_hz <= 0:
            raise ValueError(f"Job.rate_hz = {self.rate_hz!r}: must be positive")


def test_converts_by_type_hints_and_keeps_defaults():
    job = from_dict(Job, {"input": "a.wav", "rate_hz": 20000, "speeds_rpm": [1, 2.5], "pair": [20, 40],
                          "channels": {"acceleration": 0, "tach": None},
                          "executor": {"kind": "dask", "n_jobs": 4.0}})
    assert job == Job("a.wav", 20000.0, False, (1.0, 2.5), (20, 40), {"acceleration": 0, "tach": None},
                      Executor("dask", 4, None))
    assert isinstance(job.rate_hz, float) and isinstance(job.executor.n_jobs, int)
    assert to_dict(job)["speeds_rpm"] == [1.0, 2.5] and to_dict(job)["executor"]["kind"] == "dask"
    assert from_dict(Job, to_dict(job)) == job      # round trip


def test_unknown_key_names_closest_field():
    with pytest.raises(AppError, match=r"^executor\.n_job = 2: unknown setting \(did you mean 'n_jobs'\?\)"):
        from_dict(Job, {"input": "x", "executor": {"n_job": 2}}, error_cls=AppError)
    with pytest.raises(AppError, match=r"^zzz = 1: unknown setting; known: input"):
        from_dict(Job, {"input": "x", "zzz": 1}, error_cls=AppError)


@pytest.mark.parametrize("data, message", [
    ({}, r"^input = None: required setting is missing"),
    ({"input": 3}, r"^input = 3: must be a string"),
    ({"input": "x", "plots": "yes"}, r"^plots = 'yes': must be true or false"),
    ({"input": "x", "rate_hz": True}, r"^rate_hz = True: must be a number"),
    ({"input": "x", "executor": {"n_jobs": 1.5}}, r"^executor\.n_jobs = 1\.5: must be an integer"),
    ({"input": "x", "executor": {"kind": "slurm"}}, r"^executor\.kind = 'slurm': must be one of \['local', 'dask'\]"),
    ({"input": "x", "pair": [19]}, r"^pair = \[19\]: must be a list of 2 values"),
    ({"input": "x", "speeds_rpm": [1, "fast"]}, r"^speeds_rpm\[1\] = 'fast': must be a number"),
    ({"input": "x", "executor": 3}, r"^executor = 3: must be a mapping"),
    ({"input": "x", "rate_hz": -1}, r"^Job\.rate_hz = -1\.0: must be positive"),   # __post_init__, as AppError
])
def test_bad_values_name_field_and_value(data, message):
    with pytest.raises(AppError, match=message):
        from_dict(Job, data, error_cls=AppError)


def test_closest():
    assert closest("acceleraton", ["acceleration", "tach"]) == "acceleration"
    assert closest("qqq", ["acceleration", "tach"]) is None



def test_without_runtime_drops_only_the_apps_runtime_keys():
    from gearml.common.config import RUNTIME_KEYS, without_runtime
    raw = {"seed": 0, "_cwd": "/w", "_overrides": ["a=1"], "_hydra_dir": None, "data": {"_cwd": "kept"}}
    assert without_runtime(raw) == {"seed": 0, "data": {"_cwd": "kept"}} and set(RUNTIME_KEYS) <= set(raw)
