"""Unit markers of YAML values: ``"250 mm"``, ``"3000 rpm"``, ``"90 deg"`` -> SI floats.

A plain YAML number is SI. A string ``"<number> <marker>"`` is accepted only for the quantity
kinds below (a :class:`~windmill_fe.element.Field` names its kind in ``unit``); a string holding
just a number (``"211e9"``) is read as that number. Booleans are not numbers.

Examples
--------
>>> to_si("250 mm", "length")
0.25
>>> to_si("90 deg", "angle") == math.pi / 2
True
"""
from __future__ import annotations

import math
import re
import sys

from windmill_fe.io.wording import did_you_mean, with_article

#: kind -> marker -> (numerator, denominator): SI value = number * numerator / denominator
UNITS: dict[str, dict[str, tuple[float, float]]] = {
    "length": {"m": (1.0, 1.0), "mm": (1.0, 1000.0), "cm": (1.0, 100.0)},
    "speed": {"rad/s": (1.0, 1.0), "rpm": (2.0 * math.pi, 60.0), "Hz": (2.0 * math.pi, 1.0)},
    "frequency": {"rad/s": (1.0, 1.0), "Hz": (2.0 * math.pi, 1.0)},
    "angle": {"rad": (1.0, 1.0), "deg": (math.pi, 180.0)},
    "mass": {"kg": (1.0, 1.0), "g": (1.0, 1000.0)},
}

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d[\d_]*(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S.*?)?\s*$")


class UnitError(ValueError):
    """A value that is not a number of the expected kind; the message says expected vs found."""


def describe(value) -> str:
    """A short description of a found value for error messages."""
    if value is None:
        return "nothing (null)"
    if isinstance(value, bool):
        return f"{'true' if value else 'false'} (a boolean)"
    if isinstance(value, str):
        return f"{value!r} (a string)"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return format(value, ".12g")
    if isinstance(value, list):
        return f"a list of {len(value)} item{'s' * (len(value) != 1)}"
    if isinstance(value, dict):
        return "a mapping"
    return f"{value!r}"


def markers(kind: str) -> str:
    """The markers of ``kind`` as text: ``"m, mm, cm"``."""
    return ", ".join(UNITS[kind])


def expected(kind: str | None) -> str:
    """What a number of ``kind`` looks like, for messages."""
    if kind is None:
        return "a number (SI units)"
    example = {"length": "50 mm", "speed": "3000 rpm", "frequency": "50 Hz",
               "angle": "90 deg", "mass": "250 g"}.get(kind, f"1 {next(iter(UNITS[kind]))}")
    return f"a number ({kind} in SI, or with a unit marker {markers(kind)}, e.g. {example!r})"


def to_si(value, kind: str | None = None) -> float:
    """``value`` (a YAML number or a ``"<number> <marker>"`` string) as an SI float.

    ``kind`` is the quantity ('length', 'speed', 'frequency', 'angle', 'mass') whose markers are
    accepted, or None for a plain number only. Raises :class:`UnitError`.
    """
    if kind is not None and kind not in UNITS:
        raise UnitError(f"unknown unit kind {kind!r} (known: {', '.join(UNITS)})")
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        raise UnitError(f"expected {expected(kind)}, found {describe(value)}")
    if isinstance(value, str):
        m = _QUANTITY.match(value)
        if m is None:
            raise UnitError(f"expected {expected(kind)}, found {describe(value)}")
        number, marker = float(m.group(1).replace("_", "")), m.group(2)
        if marker is not None:
            number = _convert(number, marker, kind, value)
        value = number
    try:
        value = float(value)
    except OverflowError:  # an integer beyond the float range
        raise UnitError(f"expected a finite number, found an integer of {len(str(value))} "
                        "digits") from None
    if not math.isfinite(value):
        raise UnitError(f"expected a finite number, found {value!r}")
    if value != 0.0 and abs(value) < sys.float_info.min:
        raise UnitError(f"expected a number of normal magnitude, found {value!r} (below "
                        f"{sys.float_info.min:.4g}: it underflows)")
    return value


def _convert(number: float, marker: str, kind: str | None, text: str) -> float:
    if kind is None:
        raise UnitError(f"expected a plain number in SI units (no unit marker is accepted "
                        f"here), found {text!r}")
    table = UNITS[kind]
    if marker in table:
        num, den = table[marker]
        return number * num / den if num != 1.0 else number / den
    other = [k for k, t in UNITS.items() if marker in t and k != kind]
    if other:
        raise UnitError(f"{marker!r} is {with_article(other[0])} unit, not "
                        f"{with_article(kind)} unit; {with_article(kind)} takes {markers(kind)} "
                        f"(found {text!r})")
    hint = did_you_mean(marker, table, cutoff=0.5)
    raise UnitError(f"unknown unit marker {marker!r} in {text!r}{hint}; {with_article(kind)} "
                    f"takes {markers(kind)}")
