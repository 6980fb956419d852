"""Quantities with units at the input edge: ``"1 mm"`` → ``0.001``.

Everything inside gripopt is SI (m, kg, s, N, Pa, rad). Task files may write plain
numbers (taken as SI) or strings with a unit; :func:`to_si` converts them once, in
:func:`gripopt.task.load_task`, and nothing downstream converts again.
"""

from __future__ import annotations

import math
import re
import reprlib

from gripopt.common.errors import GripoptError

#: Accepted units per physical dimension, as factors to the SI unit.
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "um": 1e-6, "µm": 1e-6},
    "angle": {"rad": 1.0, "deg": math.pi / 180.0, "°": math.pi / 180.0},
    "force": {"N": 1.0, "kN": 1e3, "mN": 1e-3},
    "pressure": {"Pa": 1.0, "kPa": 1e3, "MPa": 1e6, "GPa": 1e9, "N/mm^2": 1e6},
    "mass": {"kg": 1.0, "g": 1e-3, "mg": 1e-6},
    "time": {"s": 1.0, "ms": 1e-3, "min": 60.0},
    "speed": {"m/s": 1.0, "mm/s": 1e-3, "mm/min": 1e-3 / 60.0, "m/min": 1.0 / 60.0},
    "acceleration": {"m/s^2": 1.0, "mm/s^2": 1e-3},
    "volume": {"m^3": 1.0, "cm^3": 1e-6, "mm^3": 1e-9, "l": 1e-3},
    "stiffness": {"N/m": 1.0, "N/mm": 1e3},
    "density": {"kg/m^3": 1.0, "g/cm^3": 1e3},
    "dimensionless": {"": 1.0, "%": 0.01},
}

#: The SI unit shown in messages for each dimension.
SI_UNIT = {dimension: next(iter(table)) for dimension, table in UNITS.items()}
SI_UNIT["dimensionless"] = ""

_QUANTITY = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(\S*)\s*$")

#: Longest string read as a quantity, characters ("-1.23456789e-05 kg/m^3" is 22).
_LONGEST_QUANTITY = 100


class UnitError(GripoptError, ValueError):
    """A quantity could not be read: wrong form or a unit of the wrong dimension."""


#: Longest spelling of a value quoted in an error message, characters.
QUOTE_LIMIT = 200


def quoted(value: object, limit: int = QUOTE_LIMIT) -> str:
    """``repr(value)`` for an error message, cut to about ``limit`` characters.

    Built with :mod:`reprlib`, so a huge string or a deeply nested value costs no more
    than its first few items to show.
    """
    shortener = reprlib.Repr()
    shortener.maxstring = shortener.maxother = shortener.maxlong = limit
    shortener.maxlevel = 3
    text = shortener.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def to_si(value: object, dimension: str) -> float:
    """Convert a number or a ``"<number> <unit>"`` string to SI.

    Parameters
    ----------
    value : float or int or str
        A plain number (already SI) or a string such as ``"110 deg"``.
    dimension : str
        One of the keys of :data:`UNITS`.

    Returns
    -------
    float
        The value in the SI unit of ``dimension``.

    Raises
    ------
    UnitError
        If the value is not a number, the string is malformed, or its unit does not
        belong to ``dimension``. The message lists the accepted units.

    Examples
    --------
    >>> to_si("1 mm", "length")
    0.001
    >>> round(to_si("90 deg", "angle"), 6)
    1.570796
    """
    table = UNITS[dimension]
    if isinstance(value, bool):
        raise UnitError(f"expected a {dimension}, got the boolean {value!r}")
    if isinstance(value, (int, float)):
        try:
            number = float(value)
        except OverflowError:  # an integer of hundreds of digits
            raise UnitError(f"{quoted(value)} is not a finite {dimension}") from None
    elif isinstance(value, str):
        # no quantity is this long; the bound also keeps the regular expression linear
        match = _QUANTITY.match(value) if len(value) <= _LONGEST_QUANTITY else None
        if match is None:
            raise UnitError(
                f"cannot read {quoted(value)} as a {dimension}: write a number and a unit, "
                f"e.g. '1.5 {accepted_units(dimension)[0] or ''}'".rstrip()
            )
        unit = match.group(2)
        if unit not in table:
            raise UnitError(
                f"unit {quoted(unit)} in {quoted(value)} is not a {dimension} unit; "
                f"accepted: {', '.join(repr(u) for u in accepted_units(dimension))}"
            )
        number = float(match.group(1)) * table[unit]
    else:
        raise UnitError(
            f"expected a {dimension} (number or string with a unit), got {quoted(value)}"
        )
    if not math.isfinite(number):
        raise UnitError(f"{quoted(value)} is not a finite {dimension}")
    return number


def accepted_units(dimension: str) -> list[str]:
    """Units accepted for ``dimension``, SI unit first."""
    return list(UNITS[dimension])


DISPLAY_UNIT = {
    "length": "mm",
    "angle": "deg",
    "pressure": "MPa",
    "mass": "g",
    "volume": "cm^3",
    "speed": "mm/s",
    "density": "g/cm^3",
}
"""The unit an engineer reads most easily, per dimension (SI where not listed)."""


def display_unit(dimension: str) -> tuple[str, float]:
    """The display unit of ``dimension`` and its size in SI (``("mm", 0.001)``)."""
    unit = DISPLAY_UNIT.get(dimension, SI_UNIT[dimension])
    return unit, UNITS[dimension][unit]


def format_si(value: float, dimension: str) -> str:
    """Format an SI value in the unit an engineer reads most easily (mm, deg, ...)."""
    unit, size = display_unit(dimension)
    shown = value / size
    text = f"{shown:.6g}"
    return f"{text} {unit}".strip()


def format_si_exact(value: float, dimension: str) -> str:
    """Format an SI value so that :func:`to_si` reads back the same float, bit for bit.

    In the display unit, as short as that allows: ``"10 mm"`` where the 6 digits of
    :func:`format_si` are exact, else the shortest decimal of a float within a few ulps
    of ``value / unit`` that converts back exactly (``"12.727272727272728 mm"``), else
    the SI unit, whose conversion is exact.
    """
    value = float(value)
    unit, size = display_unit(dimension)
    shown = value / size
    candidates = [f"{shown:.6g}", repr(shown)]
    below = above = shown
    for _ in range(4):  # dividing and multiplying by the unit's size each round once
        below, above = math.nextafter(below, -math.inf), math.nextafter(above, math.inf)
        candidates += [repr(below), repr(above)]
    for text in candidates:
        if float(text) * size == value:
            return f"{text} {unit}".strip()
    return f"{value!r} {SI_UNIT[dimension]}".strip()
