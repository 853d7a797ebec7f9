"""Checks for parameter dataclasses: every message names the field by its full YAML path.

Each params dataclass has `validate(where)`, where `where` is its own path in the scenario
(e.g. "controller.swing"); it calls these and raises ValueError("<where>.<field>: ...").
"""

from __future__ import annotations

import math
from collections.abc import Iterable


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(where: str, name: str, value, *, lo: float | None = None, hi: float | None = None,
           lo_open: bool = False, allow_inf: bool = False) -> None:
    """`value` is a real number (finite unless allow_inf) with lo <= value (< if lo_open) <= hi."""
    path = f"{where}.{name}" if where else name
    if not _is_number(value) or math.isnan(value) or (not allow_inf and math.isinf(value)):
        raise ValueError(f"{path}: expected a finite number, got {value!r}")
    if lo is not None and (value <= lo if lo_open else value < lo):
        raise ValueError(f"{path}: expected a number {'>' if lo_open else '>='} {lo:g}, got {value!r}")
    if hi is not None and value > hi:
        raise ValueError(f"{path}: expected a number <= {hi:g}, got {value!r}")


def positive(where: str, name: str, value) -> None:
    """A finite number > 0."""
    number(where, name, value, lo=0.0, lo_open=True)


def nonnegative(where: str, name: str, value) -> None:
    """A finite number >= 0."""
    number(where, name, value, lo=0.0)


def integer(where: str, name: str, value, *, lo: int | None = None) -> None:
    """An int (not a bool) >= lo."""
    path = f"{where}.{name}" if where else name
    if not isinstance(value, int) or isinstance(value, bool):
        raise ValueError(f"{path}: expected an integer, got {value!r}")
    if lo is not None and value < lo:
        raise ValueError(f"{path}: expected an integer >= {lo}, got {value!r}")


def vector(where: str, name: str, values, n: int, *, lo: float | None = None, lo_open: bool = False) -> None:
    """Exactly `n` finite numbers, each >= lo (> lo if lo_open) if lo is given."""
    path = f"{where}.{name}" if where else name
    if not isinstance(values, Iterable) or isinstance(values, (str, bytes)):
        raise ValueError(f"{path}: expected {n} numbers, got {values!r}")
    values = list(values)
    if len(values) != n:
        raise ValueError(f"{path}: expected {n} numbers, got {len(values)}")
    for i, v in enumerate(values):
        number(where, f"{name}[{i}]", v, lo=lo, lo_open=lo_open)


def choice(where: str, name: str, value, choices: Iterable[str]) -> None:
    """One of `choices`."""
    choices = tuple(choices)
    if value not in choices:
        path = f"{where}.{name}" if where else name
        raise ValueError(f"{path}: expected one of {', '.join(repr(c) for c in choices)}, got {value!r}")
