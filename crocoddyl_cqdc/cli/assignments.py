"""``NAME=VALUE`` options (``--set``, ``--mpc``): parsed as JSON and checked against a field's type.

The library validates a field's range (a ValueError naming it); a value of
the wrong kind, e.g. a word for a number, would reach numpy as a TypeError
that names nothing, so it is caught here, naming the option and the field.
"""

from __future__ import annotations

import json
import types
from collections.abc import Mapping, Sequence
from typing import Any, Literal, Union, get_args, get_origin, get_type_hints

from ..errors import UsageError
from ..planning.config import MPCConfig


def assignments(items: Sequence[str], option: str, hints: Mapping[str, Any]) -> dict[str, Any]:
    """``["w_qd=5", "torque_limit=null"]`` -> ``{"w_qd": 5, "torque_limit": None}``.

    VALUE is read as JSON, else as a string. A name in ``hints`` must get a
    value of its type (an unknown name is left to the library, which lists
    the valid ones).
    """
    values: dict[str, Any] = {}
    for item in items:
        name, sep, text = item.partition("=")
        if not sep or not name:
            raise UsageError(f"{option} wants NAME=VALUE, got {item!r}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        if name in hints and not _matches(value, hints[name]):
            raise UsageError(f"{option} {name} wants {_describe(hints[name])}, got {text!r}")
        values[name] = value
    return values


def mpc_assignments(items: Sequence[str], option: str = "--mpc") -> dict[str, Any]:
    """``NAME=VALUE`` items as `MPCConfig` fields (`assignments`), a list as the tuple the
    frozen config holds."""
    return {name: tuple(value) if isinstance(value, list) else value
            for name, value in assignments(items, option, get_type_hints(MPCConfig)).items()}


def _is_union(origin: Any) -> bool:
    return origin is Union or origin is types.UnionType


def _matches(value: Any, hint: Any) -> bool:
    """Whether a JSON value fits a type hint (a kind this module does not know fits)."""
    origin, args = get_origin(hint), get_args(hint)
    if _is_union(origin):
        return any(_matches(value, arg) for arg in args)
    if origin is Literal:
        return value in args
    if origin in (tuple, list):
        return isinstance(value, (list, tuple)) and all(_matches(v, args[0]) for v in value)
    if hint is type(None):
        return value is None
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if hint is str:
        return isinstance(value, str)
    return True


_KINDS = {type(None): "null", bool: "true or false", int: "an integer", float: "a number",
          str: "a string"}


def _describe(hint: Any) -> str:
    origin, args = get_origin(hint), get_args(hint)
    if _is_union(origin):
        return " or ".join(_describe(arg) for arg in args)
    if origin is Literal:
        return "one of " + ", ".join(json.dumps(arg) for arg in args)
    if origin in (tuple, list):
        return f"a list of {_describe(args[0]).removeprefix('a ').removeprefix('an ')}s"
    return _KINDS.get(hint, getattr(hint, "__name__", str(hint)))
