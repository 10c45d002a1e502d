"""Checks of configuration values, ROS-free: a bad value is refused with its name and range.

The cores' frozen configuration dataclasses (the simulator's, the vehicle's, the mode
manager's, the control laws') check their fields with these in ``__post_init__``, so that every
core refuses a bad value the same way: ``ValueError('<name> must be <valid>, got <value>')``.
The parameter tables (parameters.py) refuse a bad ROS parameter before it reaches a core.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields
import math
from numbers import Integral, Real
from typing import Any


def is_real(value: Any) -> bool:
    """True for a real number (int, float, numpy scalar), not a bool."""
    # float first: some checks run every control step, and an ABC isinstance costs microseconds
    return type(value) is float or (isinstance(value, Real) and not isinstance(value, bool))


def is_integer(value: Any) -> bool:
    """True for an integer (int, numpy integer), not a bool."""
    return isinstance(value, Integral) and not isinstance(value, bool)


def finite(x: float) -> bool:
    """Predicate for check_real: x is finite."""
    return math.isfinite(x)


def finite_positive(x: float) -> bool:
    """Predicate for check_real: x is finite and > 0."""
    return math.isfinite(x) and x > 0.0


def finite_non_negative(x: float) -> bool:
    """Predicate for check_real: x is finite and >= 0."""
    return math.isfinite(x) and x >= 0.0


def check_real(name: str, value: Any, valid: str, ok: Callable[[float], bool],
               allow_inf: bool = False) -> float:
    """``value`` as a float if it is a real number, not NaN (nor infinite unless allow_inf),
    for which ok(value) holds; else ValueError naming ``name`` and ``valid``."""
    if (not is_real(value) or math.isnan(value)
            or (math.isinf(value) and not allow_inf) or not ok(float(value))):
        raise ValueError(f'{name} must be {valid}, got {value!r}')
    return float(value)


def check_real_tuple(name: str, value: Any, n: int, valid: str,
                     ok: Callable[[float], bool]) -> tuple[float, ...]:
    """``value`` as a tuple of n floats, each as check_real checks it (named name[i])."""
    if isinstance(value, (str, bytes)) or not hasattr(value, '__len__') or len(value) != n:
        raise ValueError(f'{name} must be a sequence of {n} numbers, {valid}, got {value!r}')
    return tuple(check_real(f'{name}[{i}]', v, valid, ok) for i, v in enumerate(value))


def check_positive(name: str, value: Any) -> float:
    """``value`` as a float if it is finite and > 0."""
    return check_real(name, value, 'finite and > 0 (range (0, inf))', finite_positive)


def check_non_negative(name: str, value: Any) -> float:
    """``value`` as a float if it is finite and >= 0."""
    return check_real(name, value, 'finite and >= 0 (range [0, inf))', finite_non_negative)


def check_range(name: str, value: Any, low: float, high: float) -> float:
    """``value`` as a float if it is finite and in the closed range [low, high]."""
    return check_real(name, value, f'in [{low}, {high}]', lambda x: low <= x <= high)


def from_mapping(cls: type, mapping: Mapping[str, Any], what: str,
                 ignored: frozenset[str] = frozenset()) -> Any:
    """``cls(**mapping)`` for a dataclass, lists and tuples as tuples (their numbers as
    floats); ValueError naming the keys that are not fields of cls (``ignored`` keys are
    dropped); ``what`` says whose parameters they are."""
    names = {f.name for f in fields(cls)}
    unknown = set(mapping) - names - ignored
    if unknown:
        raise ValueError(f'unknown {what} parameter(s) {sorted(unknown)} '
                         f'(known: {sorted(names)})')
    return cls(**{key: tuple(float(v) if is_real(v) else v for v in value)
                  if isinstance(value, (list, tuple)) else value
                  for key, value in mapping.items() if key in names})
