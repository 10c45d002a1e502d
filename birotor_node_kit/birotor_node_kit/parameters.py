"""Parameter tables of the birotor nodes, without ROS: one row per parameter, validated once.

The generate_parameter_library pattern: one table per node, each row with name, default,
description, unit and valid range. The nodes declare their tables through
birotor_node_kit.node_support.declare_parameters (a ParameterDescriptor per row); code that runs
the same cores without ROS (the in-process engine, tests) resolves a table with
:func:`resolve_parameters`, which applies the same coercions and checks, so a value a node
refuses is refused there too, with the same message.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
import enum
import math
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rcl_interfaces.msg import ParameterDescriptor


class ParameterError(ValueError):
    """A parameter value outside its valid range (the message names both)."""


@dataclass(frozen=True)
class ParameterSpec:
    """One row of a node's parameter table.

    `default` fixes the type (bool, int, float, str, or a list of float/int/str). For lists,
    `length` fixes the number of elements (None = any) and the range applies to each element.
    `read_only`: the node reads the value once, at start-up, so a change at run time
    (`ros2 param set`) is refused by rclpy ("Trying to set a read-only parameter") instead of
    being accepted and ignored. Only a parameter that its node handles at run time (the
    simulator's `paused`) sets it to False.
    """

    name: str
    default: Any
    description: str
    unit: str = ''
    minimum: float | None = None
    maximum: float | None = None
    choices: tuple[str, ...] | None = None
    length: int | None = None
    read_only: bool = True

    def range_text(self) -> str:
        """The valid range in words, for descriptors and error messages."""
        parts = []
        if self.choices is not None:
            parts.append('one of ' + ', '.join(repr(c) for c in self.choices))
        if self.minimum is not None or self.maximum is not None:
            low = '-inf' if self.minimum is None else f'{self.minimum:g}'
            high = 'inf' if self.maximum is None else f'{self.maximum:g}'
            parts.append(f'in [{low}, {high}]')
        if self.length is not None:
            parts.append(f'{self.length} elements')
        return ', '.join(parts) or 'any value of its type'

    def descriptor(self) -> ParameterDescriptor:
        """The rcl_interfaces/ParameterDescriptor of this row (imported here: ROS only)."""
        from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
        unit = f' [{self.unit}]' if self.unit else ''
        descriptor = ParameterDescriptor(
            name=self.name, description=f'{self.description}{unit}',
            additional_constraints=f'valid: {self.range_text()}', read_only=self.read_only)
        scalar_float = isinstance(self.default, float)
        scalar_int = isinstance(self.default, int) and not isinstance(self.default, bool)
        if self.minimum is not None and self.maximum is not None:
            if scalar_float:
                descriptor.floating_point_range = [FloatingPointRange(
                    from_value=float(self.minimum), to_value=float(self.maximum), step=0.0)]
            elif scalar_int:
                descriptor.integer_range = [IntegerRange(
                    from_value=int(self.minimum), to_value=int(self.maximum), step=1)]
        return descriptor

    def validate(self, value: Any) -> Any:
        """Return value if it is valid, else raise ParameterError naming the parameter."""
        values = value if isinstance(value, (list, tuple)) else [value]
        if isinstance(self.default, (list, tuple)):
            values = list(value)
            if self.length is not None and len(values) != self.length:
                raise ParameterError(
                    f"parameter '{self.name}' has {len(values)} elements; valid: "
                    f'{self.range_text()}')
        for item in values:
            if isinstance(item, float) and not math.isfinite(item) and (
                    self.minimum is not None or self.maximum is not None):
                raise ParameterError(
                    f"parameter '{self.name}' = {value!r} is not finite; valid: "
                    f'{self.range_text()}')
            if self.choices is not None and item not in self.choices:
                raise ParameterError(
                    f"parameter '{self.name}' = {value!r}; valid: {self.range_text()}")
            if isinstance(item, (int, float)) and not isinstance(item, bool):
                if (self.minimum is not None and item < self.minimum) or (
                        self.maximum is not None and item > self.maximum):
                    raise ParameterError(
                        f"parameter '{self.name}' = {value!r} is out of range; valid: "
                        f'{self.range_text()}')
        return value


def dataclass_parameter_table(prefix: str, defaults: Any,
                              descriptions: dict[str, tuple[str, str]]
                              ) -> tuple[ParameterSpec, ...]:
    """ParameterSpecs '<prefix>.<field>' for every field of a frozen config dataclass.

    descriptions maps fields to (description, unit); a field without one points the reader to
    the dataclass's docstring, where every field is documented. Defaults come from the
    dataclass instance (tuples become
    lists); the ranges are the dataclass's own validation, which the node maps to
    ParameterError when it builds the dataclass from the values.
    """
    table = []
    for field in fields(defaults):
        description, unit = descriptions.get(
            field.name, (f'see the docstring of {type(defaults).__name__}.{field.name}', ''))
        value = getattr(defaults, field.name)
        if isinstance(value, enum.Enum):
            value = value.value
        if isinstance(value, tuple):
            value = [float(v) for v in value]
        table.append(ParameterSpec(f'{prefix}.{field.name}', value, description, unit,
                                   length=len(value) if isinstance(value, list) else None))
    return tuple(table)


def section(values: dict[str, Any], prefix: str) -> dict[str, Any]:
    """{field: value} of the '<prefix>.<field>' entries (lists become tuples)."""
    start = prefix + '.'
    return {key[len(start):]: tuple(value) if isinstance(value, list) else value
            for key, value in values.items() if key.startswith(start)}


def coerce(spec: ParameterSpec, value: Any) -> Any:
    """The value as the node reads it: an int where a float is declared becomes a float
    (YAML writes 1 for 1.0), tuples become lists; a value of another type than the default's
    raises ParameterError (what rclpy's declare_parameter refuses)."""
    default = spec.default
    if isinstance(value, tuple):
        value = list(value)
    if isinstance(default, list):
        if not isinstance(value, list):
            raise _wrong_type(spec, value)
        kind = type(default[0]) if default else None
        if kind is float:
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
                raise _wrong_type(spec, value)
            return [float(v) for v in value]
        if kind is not None and not all(isinstance(v, kind) and (
                kind is bool or not isinstance(v, bool)) for v in value):
            raise _wrong_type(spec, value)
        return list(value)
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise _wrong_type(spec, value)
        return value
    if isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise _wrong_type(spec, value)
        return float(value)
    if isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise _wrong_type(spec, value)
        return value
    if not isinstance(value, type(default)):
        raise _wrong_type(spec, value)
    return value


def _wrong_type(spec: ParameterSpec, value: Any) -> ParameterError:
    return ParameterError(
        f"parameter '{spec.name}' has the wrong type ({type(value).__name__} {value!r}); "
        f'expected {type(spec.default).__name__}, valid: {spec.range_text()}')


def resolve_parameters(table: Iterable[ParameterSpec],
                       overrides: Mapping[str, Any]) -> dict[str, Any]:
    """{name: value} of a node's table: the defaults, with overrides applied and validated.

    What declare_parameters gives the node for the same parameters file, without ROS: the
    same coercion and ranges; ParameterError names a bad parameter, or every unknown name.
    """
    table = tuple(table)
    known = {spec.name for spec in table}
    unknown = sorted(set(overrides) - known)
    if unknown:
        raise ParameterError(
            'unknown parameter(s) ' + ', '.join(f"'{name}'" for name in unknown)
            + ' (known: ' + ', '.join(sorted(known)) + ')')
    return {spec.name: spec.validate(coerce(spec, overrides[spec.name]))
            if spec.name in overrides else spec.validate(coerce(spec, spec.default))
            for spec in table}


#: The stamp check's two tolerances, in every table of a node that steps on received stamps.
STAMP_PARAMETERS = (
    ParameterSpec('stamp_max_lead_s', 0.25,
                  "a received stamp (odometry, flight mode, setpoint) further ahead of this "
                  "node's clock is refused; it must cover the graph's own lead: a state is "
                  'published just before its /clock tick, heartbeats and setpoints are stamped '
                  'the lookahead periods ahead', 's', 0.0, 10.0),
    ParameterSpec('stamp_max_lag_s', 1.0,
                  "a received stamp further behind this node's clock is refused (a message "
                  'that old would step the node on a state of the past)', 's', 0.0, 3600.0),
)
