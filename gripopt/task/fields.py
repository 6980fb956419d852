"""The declaration language of task fields, and the reading of a value against it.

Every field of a task is declared once, as a field of a frozen dataclass made by one of
:func:`quantity`, :func:`integer`, :func:`choice`, :func:`flag`, :func:`text`,
:func:`vector` or :func:`section`: its dimension, default (:data:`REQUIRED` when it must
be given), accepted range and help text sit in the field's metadata. The readers below
interpret that metadata, so the one declaration drives parsing, validation and every
error message (``FILE: FIELD must be in the range [LOW, HIGH]; got VALUE``), for a task
file, an override and a command-line value alike. The sections themselves are in
:mod:`gripopt.task.sections`.
"""

from __future__ import annotations

import dataclasses
import difflib
from dataclasses import field
from pathlib import Path
from typing import Any

from gripopt.common.units import UnitError, format_si, quoted, to_si
from gripopt.task.errors import TaskError

REQUIRED = object()  # sentinel default: the field must be given


# ---------------------------------------------------------------------------------------
# Field declarations


def quantity(
    dimension, default, lower=None, upper=None, help="", lower_open=False, allows_auto=False
):
    """A physical quantity: a number (SI) or a string with a unit.

    ``allows_auto``: the value may also be ``auto`` (stored as None: gripopt estimates it).
    """
    return field(
        default=default,
        metadata=dict(
            kind="quantity",
            dimension=dimension,
            lower=lower,
            upper=upper,
            lower_open=lower_open,
            allows_auto=allows_auto,
            help=help,
        ),
    )


def integer(default, lower=None, upper=None, help=""):
    return field(
        default=default, metadata=dict(kind="integer", lower=lower, upper=upper, help=help)
    )


def choice(default, choices, help=""):
    return field(default=default, metadata=dict(kind="choice", choices=tuple(choices), help=help))


def flag(default, help=""):
    """A yes/no switch: YAML true or false."""
    return field(default=default, metadata=dict(kind="flag", help=help))


def text(default, help=""):
    return field(default=default, metadata=dict(kind="text", help=help))


def vector(dimension, default, help=""):
    return field(default=default, metadata=dict(kind="vector", dimension=dimension, n=3, help=help))


def section(cls, help=""):
    return field(default_factory=cls, metadata=dict(kind="section", cls=cls, help=help))


def declared_field(section: type, name: str) -> dataclasses.Field:
    """The declaration of a task field, e.g. ``declared_field(Evaluation, "seed")``."""
    return {f.name: f for f in dataclasses.fields(section)}[name]


# ---------------------------------------------------------------------------------------
# Reading values against their declarations


def did_you_mean(key: str, allowed: list[str]) -> str:
    close = difflib.get_close_matches(key, allowed, n=1, cutoff=0.6) if len(key) <= 100 else []
    hint = f" — did you mean {close[0]!r}?" if close else ""
    return f"{hint} (accepted: {', '.join(allowed)})"


def check_keys(raw: dict, allowed: list[str], prefix: str, path: Path) -> None:
    for key in raw:
        if key not in allowed:
            where = f"{prefix}{key}"
            raise TaskError(f"{path}: unknown key {quoted(where)}{did_you_mean(str(key), allowed)}")


def parse_section(cls, raw, prefix: str, path: Path, extra_keys=()):
    if not isinstance(raw, dict):
        raise TaskError(f"{path}: {prefix} must be a mapping of fields; got {quoted(raw)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    check_keys(raw, list(fields) + list(extra_keys), f"{prefix}.", path)
    values = {}
    for name, f in fields.items():
        where = f"{prefix}.{name}"
        if name in raw:
            values[name] = parse_value(f.metadata, raw[name], where, path)
        elif f.metadata["kind"] == "section":
            values[name] = f.metadata["cls"]()
        elif f.default is REQUIRED:
            raise TaskError(
                f"{path}: missing required field {quoted(where)} ({f.metadata['help']})"
            )
    return cls(**values)


def parse_value(meta: dict, value: Any, where: str, path: Path):
    kind = meta["kind"]
    if kind == "section":
        return parse_section(meta["cls"], value if value is not None else {}, where, path)
    if kind == "quantity":
        return parse_quantity(value, meta, where, path)
    if kind == "integer":
        if isinstance(value, bool) or not isinstance(value, int):
            raise TaskError(f"{path}: {where} must be an integer; got {quoted(value)}")
        _check_range(value, meta, where, path, str)
        return value
    if kind == "choice":
        if value not in meta["choices"]:
            accepted = ", ".join(repr(c) for c in meta["choices"])
            hint = ""
            if isinstance(value, str) and len(value) <= 100:
                close = difflib.get_close_matches(value, meta["choices"], n=1)
                hint = f" — did you mean {close[0]!r}?" if close else ""
            raise TaskError(f"{path}: {where} must be one of {accepted}; got {quoted(value)}{hint}")
        return value
    if kind == "flag":
        if not isinstance(value, bool):
            raise TaskError(f"{path}: {where} must be true or false; got {value!r}")
        return value
    if kind == "text":
        if not isinstance(value, str) or not value.strip():
            raise TaskError(f"{path}: {where} must be a non-empty string; got {quoted(value)}")
        return value
    if kind == "vector":
        if not isinstance(value, (list, tuple)) or len(value) != meta["n"]:
            raise TaskError(
                f"{path}: {where} must be a list of {meta['n']} {meta['dimension']} values; "
                f"got {quoted(value)}"
            )
        return tuple(parse_quantity(v, meta, f"{where}[{i}]", path) for i, v in enumerate(value))
    if kind == "list":
        if not isinstance(value, (list, tuple)):
            raise TaskError(
                f"{path}: {where} must be a list of mappings ({_fields_of(meta['cls'])}); "
                f"got {quoted(value)}"
            )
        return tuple(
            parse_section(meta["cls"], item, f"{where}[{i}]", path) for i, item in enumerate(value)
        )
    if kind == "paths":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise TaskError(f"{path}: {where} must be a list of mesh paths; got {quoted(value)}")
        return tuple(value)
    raise AssertionError(f"unknown field kind {kind}")


def _fields_of(cls) -> str:
    return ", ".join(f.name for f in dataclasses.fields(cls))


def parse_quantity(value, meta: dict, where: str, path: Path) -> float | None:
    dimension = meta["dimension"]
    if meta.get("allows_auto") and value == "auto":
        return None
    try:
        number = to_si(value, dimension)
    except UnitError as error:
        alternative = " (or 'auto')" if meta.get("allows_auto") else ""
        raise TaskError(f"{path}: {where}: {error}{alternative}") from None
    _check_range(number, meta, where, path, lambda v: format_si(v, dimension))
    return number


def _check_range(number, meta: dict, where: str, path: Path, show) -> None:
    lower, upper = meta.get("lower"), meta.get("upper")
    is_open = meta.get("lower_open", False)
    too_low = lower is not None and (number <= lower if is_open else number < lower)
    too_high = upper is not None and number > upper
    if too_low or too_high:
        low = "-inf" if lower is None else show(lower)
        high = "inf" if upper is None else show(upper)
        bracket = "(" if is_open else "["
        raise TaskError(
            f"{path}: {where} must be in the range {bracket}{low}, {high}]; got {show(number)}"
        )
