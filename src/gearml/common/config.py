"""Typed config objects from the plain dicts Hydra resolves.

Each app's job resolves its config once, at the boundary, into frozen dataclasses
(``PredictConfig``, ``DesignConfig``, ...) and computes with their attributes; no
``cfg["..."]`` look-up survives past that point. :func:`from_dict` does the conversion
from the dataclass's type hints, with the message format of :mod:`gearml.common.checks`::

    >>> from dataclasses import dataclass
    >>> @dataclass(frozen=True)
    ... class Executor:
    ...     kind: str = "local"
    ...     n_jobs: int = -1
    >>> from_dict(Executor, {"kind": "dask", "n_job": 2}, owner="executor")
    Traceback (most recent call last):
    ...
    ValueError: executor.n_job = 2: unknown setting (did you mean 'n_jobs'?); known: kind, n_jobs

Supported field types: ``bool``, ``int`` (integral floats accepted, ``bool`` refused),
``float`` (ints accepted), ``str``, ``Any``, ``X | None``, ``Literal[...]``,
``tuple[X, ...]`` and ``tuple[X, Y]`` (from lists), ``list[X]``, ``dict`` / ``dict[str, X]``
and nested dataclasses (their owner is ``owner.field``). Field validation beyond the type
belongs in the dataclass's ``__post_init__``, which runs as usual.
"""

from __future__ import annotations

import dataclasses
import difflib
import types
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from gearml.common.checks import error, field_label

__all__ = ["RUNTIME_KEYS", "closest", "from_dict", "to_dict", "without_runtime"]

#: The keys ``gearml._app.run_hydra_app`` adds to an app's resolved config: the run's
#: context (start directory, command-line overrides, Hydra output folder), not settings.
RUNTIME_KEYS = ("_cwd", "_overrides", "_hydra_dir")

T = TypeVar("T")


def without_runtime(raw: Mapping) -> dict:
    """The resolved config ``raw`` less :data:`RUNTIME_KEYS`: what ``from_dict`` types."""
    return {k: v for k, v in raw.items() if k not in RUNTIME_KEYS}


def closest(name: str, known) -> str | None:
    """The entry of ``known`` nearest to ``name`` by spelling, or None when none is close."""
    match = difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)
    return match[0] if match else None


def from_dict(cls: type[T], data: Any, *, owner: str = "", error_cls: type[ValueError] = ValueError) -> T:
    """``cls`` (a dataclass) built from the mapping ``data``, converted by its type hints.

    Keys missing from ``data`` take the field's default; a key that is no field, a missing
    field without a default, or a value of the wrong type raises ``error_cls`` naming
    ``owner.field``, the value and (for a mistyped key) the closest field name.
    """
    if not isinstance(data, Mapping):
        raise error("", owner or cls.__name__, data, "must be a mapping of settings", cls=error_cls)
    hints = get_type_hints(cls)
    known = [f.name for f in dataclasses.fields(cls) if f.init]
    for key in data:
        if key not in known:
            near = closest(str(key), known)
            hint = f" (did you mean {near!r}?)" if near else ""
            raise error(owner, str(key), data[key], f"unknown setting{hint}; known: {', '.join(known)}",
                        cls=error_cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        if not f.init:
            continue
        if f.name in data:
            kwargs[f.name] = _convert(hints[f.name], data[f.name], field_label(owner, f.name), error_cls)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise error(owner, f.name, None, "required setting is missing", cls=error_cls)
    try:
        return cls(**kwargs)
    except error_cls:
        raise
    except ValueError as exc:    # a __post_init__ check: keep its message, raise the app's error
        raise error_cls(str(exc)) from None


def to_dict(obj: Any) -> Any:
    """A config object back as plain dicts, lists and scalars (tuples become lists), e.g.
    for logging it as MLflow params or writing it into a dataset card."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_dict(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (list, tuple)):
        return [to_dict(v) for v in obj]
    if isinstance(obj, Mapping):
        return {k: to_dict(v) for k, v in obj.items()}
    return obj


def _convert(tp: Any, value: Any, label: str, error_cls: type[ValueError]) -> Any:
    """``value`` converted to the type ``tp`` (a type hint), or ``error_cls`` naming ``label``."""
    if tp is Any:
        return value
    origin, args = get_origin(tp), get_args(tp)
    if origin in (Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        options = [a for a in args if a is not type(None)]
        errors = []
        for a in options:
            try:
                return _convert(a, value, label, error_cls)
            except error_cls as exc:
                errors.append(exc)
        if len(errors) == 1:
            raise errors[0]
        raise error("", label, value, f"must be {' or '.join(_name(a) for a in args)}", cls=error_cls)
    if origin is Literal:
        if value not in args:
            raise error("", label, value, f"must be one of {list(args)}", cls=error_cls)
        return value
    if dataclasses.is_dataclass(tp):
        return from_dict(tp, value, owner=label, error_cls=error_cls)
    if origin in (tuple, list):
        if not isinstance(value, (list, tuple)):
            raise error("", label, value, f"must be a list ({_name(tp)})", cls=error_cls)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise error("", label, value, f"must be a list of {len(args)} values ({_name(tp)})", cls=error_cls)
            items = [_convert(a, v, f"{label}[{i}]", error_cls) for i, (a, v) in enumerate(zip(args, value))]
        else:
            item = args[0] if args else Any
            items = [_convert(item, v, f"{label}[{i}]", error_cls) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin in (dict, Mapping) or tp in (dict, Mapping):
        if not isinstance(value, Mapping):
            raise error("", label, value, "must be a mapping", cls=error_cls)
        vt = args[1] if len(args) == 2 else Any
        return {k: _convert(vt, v, f"{label}.{k}", error_cls) for k, v in value.items()}
    if tp is bool:
        if not isinstance(value, bool):
            raise error("", label, value, "must be true or false", cls=error_cls)
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or int(value) != value:
            raise error("", label, value, "must be an integer", cls=error_cls)
        return int(value)
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise error("", label, value, "must be a number", cls=error_cls)
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise error("", label, value, "must be a string", cls=error_cls)
        return value
    raise TypeError(f"{label}: field type {tp!r} is not supported by gearml.common.config")


def _name(tp: Any) -> str:
    if tp is type(None):
        return "null"
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")

