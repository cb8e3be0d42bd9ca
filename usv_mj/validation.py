"""Validation of config fields: every config dataclass checks its fields with these, so a bad value raises a
``ValueError`` that names the field (``Owner.field``), the allowed range or choices, and the value given."""

from __future__ import annotations

import math
import numbers
from collections.abc import Collection
from typing import Any


def check_range(owner: str, name: str, value: Any, low: float, high: float, *, low_open: bool = False,
                high_open: bool = False, integer: bool = False, unit: str = "") -> float | int:
    """Return ``value`` if it is a finite number (an integer if ``integer``) in the interval from ``low`` to ``high``.

    Args:
        owner, name: Where the value lives, for the message (``"ShieldConfig"``, ``"k1"``).
        value: The value to check; a ``bool`` is not a number here.
        low, high: Bounds; ``-math.inf`` / ``math.inf`` for an unbounded side (always open: the value is finite).
        low_open, high_open: Exclude the bound (``(low, ...`` / ``..., high)``).
        integer: Require an integral type (``int`` or a NumPy integer).
        unit: Appended to the interval in the message (``"m"``, ``"s"``).

    Raises:
        ValueError: ``"{owner}.{name} must be a finite number in (low, high] unit, got value"``.
    """
    low_open, high_open = low_open or low == -math.inf, high_open or high == math.inf
    kind = numbers.Integral if integer else numbers.Real
    ok = isinstance(value, kind) and not isinstance(value, bool) and math.isfinite(value)
    if not (ok and (value > low if low_open else value >= low) and (value < high if high_open else value <= high)):
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise ValueError(f"{owner}.{name} must be {'an integer' if integer else 'a finite number'} in "
                         f"{interval}{' ' + unit if unit else ''}, got {value!r}")
    return value


def check_bool(owner: str, name: str, value: Any) -> bool:
    """Return ``value`` if it is a ``bool`` (not merely truthy), else raise a ``ValueError`` naming the field."""
    if not isinstance(value, bool):
        raise ValueError(f"{owner}.{name} must be a bool, got {value!r}")
    return value


def check_choice(owner: str, name: str, value: Any, choices: Collection) -> Any:
    """Return ``value`` if it is one of ``choices``, else raise a ``ValueError`` listing them."""
    try:
        known = value in choices
    except TypeError:  # an unhashable value tested against a set or mapping
        known = False
    if not known:
        raise ValueError(f"{owner}.{name} must be one of {choices!r}, got {value!r}")
    return value


def check_interval(owner: str, name: str, value: Any, low: float = -math.inf, high: float = math.inf, *,
                   unit: str = "") -> tuple[float, float]:
    """Return ``value`` as a ``(lo, hi)`` pair of finite floats with ``low <= lo <= hi <= high`` (a sampling range).

    Raises:
        ValueError: ``"{owner}.{name} = value must be a (low, high) pair with 0 <= low <= high <= 2 s"``.
    """
    try:
        lo, hi = (float(v) for v in value)
        ok = math.isfinite(lo) and math.isfinite(hi) and low <= lo <= hi <= high
    except (TypeError, ValueError):  # not a pair of numbers
        ok = False
    if not ok:
        raise ValueError(f"{owner}.{name} = {value!r} must be a (low, high) pair with {low:g} <= low <= high <= "
                         f"{high:g}{' ' + unit if unit else ''}")
    return lo, hi
