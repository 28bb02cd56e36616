"""Parameter fields with their range and unit in one place, and the validation they drive.

A parameter dataclass declares each numeric field with `parameter(default, minimum=...,
greater_than=..., unit=...)`; `validate_fields` checks every field against its range and
raises ValueError naming the key (`controller.mpc.dt: must be > 0 s, got -0.01`).
`require_finite` walks any configuration tree and refuses NaN and infinity in every numeric
field, whether or not it declares a range.
"""

import dataclasses
import math
import numbers

RANGE = "range"
"""The dataclass field metadata key that holds a field's Range."""


@dataclasses.dataclass(frozen=True)
class Range:
    """Allowed values of a number (or of each number of a list), and its unit.

    minimum, maximum: inclusive bounds; greater_than, less_than: exclusive bounds (None: no
    bound). integer: the value must be a whole number. unit: printed after the bounds.
    """

    minimum: float | None = None
    maximum: float | None = None
    greater_than: float | None = None
    less_than: float | None = None
    integer: bool = False
    unit: str = ""

    def describe(self) -> str:
        """The range in words, e.g. 'in (0, 0.1] s' or '>= 0 N'."""
        low = (
            f"[{self.minimum:g}"
            if self.minimum is not None
            else f"({self.greater_than:g}"
            if self.greater_than is not None
            else None
        )
        high = (
            f"{self.maximum:g}]"
            if self.maximum is not None
            else f"{self.less_than:g})"
            if self.less_than is not None
            else None
        )
        kind = "an integer" if self.integer else "a number"
        if low and high:
            words = f"{kind} in {low}, {high}"
        elif low:
            words = f"{kind} {'>=' if self.minimum is not None else '>'} {low[1:]}"
        elif high:
            words = f"{kind} {'<=' if self.maximum is not None else '<'} {high[:-1]}"
        else:
            words = f"a finite {'integer' if self.integer else 'number'}"
        return f"{words} {self.unit}".rstrip()

    def contains(self, value) -> bool:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            return False
        if not math.isfinite(value):
            return False
        if self.integer and value != int(value):
            return False
        return not (
            (self.minimum is not None and value < self.minimum)
            or (self.maximum is not None and value > self.maximum)
            or (self.greater_than is not None and value <= self.greater_than)
            or (self.less_than is not None and value >= self.less_than)
        )


def parameter(
    default=dataclasses.MISSING,
    *,
    default_factory=dataclasses.MISSING,
    minimum: float | None = None,
    maximum: float | None = None,
    greater_than: float | None = None,
    less_than: float | None = None,
    integer: bool = False,
    unit: str = "",
):
    """A dataclass field with its Range (dataclasses.field with RANGE metadata)."""
    return dataclasses.field(
        default=default,
        default_factory=default_factory,
        metadata={
            RANGE: Range(
                minimum=minimum,
                maximum=maximum,
                greater_than=greater_than,
                less_than=less_than,
                integer=integer,
                unit=unit,
            )
        },
    )


def validate_fields(params, prefix: str) -> None:
    """Raises ValueError naming `prefix + field` for the first field of the dataclass
    `params` that is not finite or lies outside its Range (a list: any of its values)."""
    for field in dataclasses.fields(params):
        value = getattr(params, field.name)
        key = prefix + field.name
        require_finite(value, key)
        allowed = field.metadata.get(RANGE)
        if allowed is None:
            continue
        values = value if isinstance(value, (list, tuple)) else [value]
        for item in values:
            if not allowed.contains(item):
                raise ValueError(f"{key}: must be {allowed.describe()}, got {value!r}")


def require_finite(value, key: str) -> None:
    """Raises ValueError naming the key of the first NaN or infinity in `value`: a number,
    a list or dict of them, or a dataclass (or Drake config struct) of any of these."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return
    if isinstance(value, numbers.Real):
        if not math.isfinite(value):
            raise ValueError(f"{key}: must be a finite number, got {value!r}")
        return
    if isinstance(value, (list, tuple)):
        for index, item in enumerate(value):
            require_finite(item, f"{key}[{index}]")
        return
    if isinstance(value, dict):
        for name, item in value.items():
            require_finite(item, f"{key}.{name}")
        return
    for name in _field_names(value):
        require_finite(getattr(value, name), f"{key}.{name}" if key else name)


def _field_names(value) -> list[str]:
    if dataclasses.is_dataclass(value):
        return [field.name for field in dataclasses.fields(value)]
    if hasattr(type(value), "__fields__"):  # Drake's bound config structs
        return [field.name for field in type(value).__fields__]
    return []
