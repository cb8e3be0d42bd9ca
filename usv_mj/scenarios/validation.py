"""Validation helpers of the scenario specs: each raises a ValueError naming ``Owner.field``, value and range."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from usv_mj.vessels import get_vessel


@functools.lru_cache(maxsize=None)
def vessel_dimensions(name: str) -> tuple[float, float, float]:
    """``(length m, beam m, max_speed m/s)`` of a bundled vessel class (cached; ValueError if unknown)."""
    params = get_vessel(name)
    return params.length, params.beam, params.max_speed


def number(owner: str, name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = "") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.number) or not (
        math.isfinite(value) and low <= value <= high
    ):
        allowed = "a finite number" + ("" if low == -math.inf and high == math.inf else f" in [{low:g}, {high:g}]")
        raise ValueError(f"{owner}.{name} must be {allowed}{' ' + unit if unit else ''}, got {value!r}")
    return float(value)


def integer(owner: str, name: str, value: Any, low: int, high: int | None = None) -> int:
    ok = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not ok or value < low or (high is not None and value > high):
        allowed = f">= {low}" if high is None else f"in {low}..{high}"
        raise ValueError(f"{owner}.{name} must be an integer {allowed}, got {value!r}")
    return int(value)


def point(owner: str, name: str, value: Any) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else np.array([])
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ValueError(f"{owner}.{name} must be a finite [north, east] pair in m, got {value!r}")
    return float(arr[0]), float(arr[1])


def choice(owner: str, name: str, value: Any, allowed: Sequence[str]) -> str:
    if value not in allowed:
        raise ValueError(f"{owner}.{name} must be one of {', '.join(allowed)}, got {value!r}")
    return value


def heading(owner: str, value: Any) -> float:
    return number(owner, "heading", value, -math.pi - 1e-9, math.pi + 1e-9, "rad (clockwise from north)")


def set_field(obj: Any, name: str, value: Any) -> None:
    """Set a field of a frozen dataclass (normalisation in ``__post_init__``)."""
    object.__setattr__(obj, name, value)


def polygon(owner: str, name: str, i: int, poly: Any) -> tuple[tuple[float, float], ...]:
    arr = np.asarray(poly, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 3 or not np.isfinite(arr).all():
        raise ValueError(f"{owner}.{name}[{i}] must be at least 3 finite [north, east] vertices in m, got shape "
                         f"{arr.shape}")
    return tuple((float(n), float(e)) for n, e in arr)
