"""Validation of configuration values, shared by every frozen configuration dataclass.

Numbers from numpy (``np.float32(1.0)``, ``np.int64(20)``) are accepted and stored as Python
numbers; text, booleans, complex numbers and NaN are refused with a :class:`ConfigError` that
names the field and says what it accepts.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

from .exceptions import ConfigError


def real(
    obj: Any,
    name: str,
    *,
    low: float | None = None,
    high: float | None = None,
    open_low: bool = False,
    allow_none: bool = False,
    unit: str = "",
) -> None:
    """Check ``obj.<name>`` is a finite real number in range and store it as a ``float``."""
    value = getattr(obj, name)
    if value is None and allow_none:
        return
    bound = _range_text(low, high, open_low) + (f" [{unit}]" if unit else "")
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
        raise ConfigError(name, f"must be a finite number{bound}, got {value!r}")
    f = float(value)
    if low is not None and (f < low or (open_low and f == low)) or high is not None and f > high:
        raise ConfigError(name, f"must be{bound}, got {f:g}")
    object.__setattr__(obj, name, f)


def whole(obj: Any, name: str, *, low: int | None = None, high: int | None = None, allow_none: bool = False) -> None:
    """Check ``obj.<name>`` is an integer in range and store it as an ``int``."""
    value = getattr(obj, name)
    if value is None and allow_none:
        return
    bound = _range_text(low, high, False)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ConfigError(name, f"must be a whole number{bound}, got {value!r}")
    i = int(value)
    if (low is not None and i < low) or (high is not None and i > high):
        raise ConfigError(name, f"must be a whole number{bound}, got {i}")
    object.__setattr__(obj, name, i)


def _range_text(low: float | None, high: float | None, open_low: bool) -> str:
    if low is not None and high is not None:
        return f" in {'(' if open_low else '['}{low:g}, {high:g}]"
    if low is not None:
        return f" {'>' if open_low else '>='} {low:g}"
    if high is not None:
        return f" <= {high:g}"
    return ""
