"""Validators of the core's frozen config dataclasses: errors name the field and say what to fix.

``where`` is the config section (``gains``, ``vehicle``, ``plant``, ``limits``, ...), so a message
reads ``vehicle.mass: must be a finite number > 0, got -1``.
"""

from __future__ import annotations

import math


def require(cond: bool, where: str, msg: str) -> None:
    """ValueError('<where>: <msg>') unless ``cond``."""
    if not cond:
        raise ValueError(f'{where}: {msg}')


def finite_nonneg(name: str, value, where: str) -> float:
    """``value`` as a float; ValueError unless finite and >= 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{where}.{name}: expected a number, got {value!r}') from None
    require(
        math.isfinite(v) and v >= 0.0,
        f'{where}.{name}',
        f'must be a finite number >= 0, got {value!r}',
    )
    return v


def finite_positive(name: str, value, where: str) -> float:
    """``value`` as a float; ValueError unless finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{where}.{name}: expected a number, got {value!r}') from None
    require(
        math.isfinite(v) and v > 0.0,
        f'{where}.{name}',
        f'must be a finite number > 0, got {value!r}',
    )
    return v


def vec3(name: str, value, where: str, positive: bool = False, nonneg: bool = False) -> tuple:
    """``value`` as a tuple of 3 finite floats (> 0 with ``positive``, >= 0 with ``nonneg``)."""
    try:
        arr = [float(x) for x in value]
    except (TypeError, ValueError):
        raise ValueError(f'{where}.{name}: expected 3 numbers, got {value!r}') from None
    require(len(arr) == 3, f'{where}.{name}', f'expected 3 numbers, got {len(arr)}')
    require(all(math.isfinite(x) for x in arr), f'{where}.{name}', f'must be finite, got {arr}')
    if positive:
        require(all(x > 0 for x in arr), f'{where}.{name}', f'every entry must be > 0, got {arr}')
    if nonneg:
        require(
            all(x >= 0 for x in arr), f'{where}.{name}', f'every entry must be >= 0, got {arr}'
        )
    return tuple(arr)
