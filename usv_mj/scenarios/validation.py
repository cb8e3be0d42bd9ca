"""Validation helpers of the scenario specs: each raises a ValueError naming ``Owner.field``, value and range."""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from usv_mj.validation import check_range
from usv_mj.vessels import get_vessel


@functools.lru_cache(maxsize=None)
def vessel_dimensions(name: str) -> tuple[float, float, float]:
    """``(length m, beam m, max_speed m/s)`` of a bundled vessel class (cached; ValueError if unknown)."""
    params = get_vessel(name)
    return params.length, params.beam, params.max_speed


def number(owner: str, name: str, value: Any, low: float = -math.inf, high: float = math.inf, unit: str = "") -> float:
    """``value`` as a float in ``[low, high]`` (:func:`usv_mj.validation.check_range`)."""
    return float(check_range(owner, name, value, low, high, unit=unit))


def integer(owner: str, name: str, value: Any, low: int, high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]`` (``high=None``: unbounded; :func:`usv_mj.validation.check_range`)."""
    return int(check_range(owner, name, value, low, math.inf if high is None else high, integer=True))


def point(owner: str, name: str, value: Any) -> tuple[float, float]:
    arr = np.asarray(value, dtype=float) if not isinstance(value, str) else np.array([])
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ValueError(f"{owner}.{name} must be a finite [north, east] pair in m, got {value!r}")
    return float(arr[0]), float(arr[1])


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
