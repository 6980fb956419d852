"""The design space of the finger: the design variables, the families and their free
variables, a design and its search bounds, and the reading of a task's design variables.

Declared once (docs/concepts.md): validation, the optimizers' bounds and ``--design`` all
read the variables from here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from gripopt.common.units import format_si, quoted
from gripopt.task.errors import TaskError
from gripopt.task.fields import check_keys, parse_quantity


@dataclass(frozen=True)
class DesignVariable:
    """One design variable of the finger: name, dimension, bounds and default (SI)."""

    name: str
    dimension: str
    lower: float
    upper: float
    default: float
    help: str


DESIGN_VARIABLES = {
    v.name: v
    for v in (
        DesignVariable("B", "length", 0.005, 0.1, 0.025, "finger width along y"),
        DesignVariable(
            "t", "length", 0.0, 0.03, 0.005, "immersion depth of the part in the finger"
        ),
        DesignVariable("d", "length", 0.0, 0.01, 0.0, "cutout depth"),
        DesignVariable("w", "length", 0.0, 0.01, 0.0, "cutout width (slot bottom)"),
        DesignVariable(
            "alpha1", "angle", 0.0, math.pi, math.pi / 2, "cutout wall 1 angle (base side)"
        ),
        DesignVariable(
            "alpha2", "angle", 0.0, math.pi, math.pi / 2, "cutout wall 2 angle (tip side)"
        ),
    )
}

#: Free variables of each finger family, in the order the coordinate search visits them.
FAMILY_VARIABLES = {
    "flat": ("B",),
    "cutout": ("d", "w", "alpha1", "alpha2", "B"),
    "nominal_cut": ("B", "t"),
    "sms": ("B", "t"),
    "sms_cutout": ("B", "t", "d", "w", "alpha1", "alpha2"),
}

#: Families whose fingers come from SMS stage 1 (envelope, (B*, t*) selection).
STAGE1_FAMILIES = ("sms", "sms_cutout")

#: Families with a compactness index K: measured against stage 1's (B*, t*), so defined
#: for the part-shaped families only (nominal_cut is compared with the SMS selection).
COMPACTNESS_FAMILIES = ("nominal_cut", *STAGE1_FAMILIES)

#: Weight of K when an SMS-family task gives none: as S and W (cutout paper, Table 2),
#: a tie-breaker that prefers the compact finger among designs that align equally well,
#: never enough to trade alignment A (weight 1) for size.
DEFAULT_COMPACTNESS_WEIGHT = 0.1


@dataclass(frozen=True)
class Design:
    """A finger design: the family and the full design vector x = (B, t, d, w, α1, α2), SI."""

    family: str
    B: float = DESIGN_VARIABLES["B"].default
    t: float = DESIGN_VARIABLES["t"].default
    d: float = DESIGN_VARIABLES["d"].default
    w: float = DESIGN_VARIABLES["w"].default
    alpha1: float = DESIGN_VARIABLES["alpha1"].default
    alpha2: float = DESIGN_VARIABLES["alpha2"].default

    def values(self) -> dict[str, float]:
        """The variables that the family uses, by name."""
        return {name: getattr(self, name) for name in FAMILY_VARIABLES[self.family]}

    def with_values(self, values: dict[str, float]) -> Design:
        return dataclasses.replace(self, **values)

    def describe(self) -> str:
        """``d=1 mm, w=2.4 mm, ...`` — the syntax ``--design`` accepts."""
        return ", ".join(
            f"{name}={format_si(value, DESIGN_VARIABLES[name].dimension).replace(' ', '')}"
            for name, value in self.values().items()
        )


@dataclass(frozen=True)
class Bound:
    """A free design variable with its search bounds (SI)."""

    name: str
    lower: float
    upper: float


def parse_design(raw_finger: dict, family: str, path: Path) -> tuple[Design, tuple[Bound, ...]]:
    """Read the design variables of ``finger``: a fixed value, or ``{min, max[, start]}``."""
    family_variables = FAMILY_VARIABLES[family]
    values, free = {}, []
    for name, variable in DESIGN_VARIABLES.items():
        if name not in raw_finger:
            continue
        where = f"finger.{name}"
        if name not in family_variables:
            raise TaskError(
                f"{path}: {where} is not a variable of the {quoted(family)} finger family "
                f"(its variables: {', '.join(family_variables)})"
            )
        raw = raw_finger[name]
        meta = dict(dimension=variable.dimension, lower=variable.lower, upper=variable.upper)
        if isinstance(raw, dict):
            check_keys(raw, ["min", "max", "start"], f"{where}.", path)
            for key in ("min", "max"):
                if key not in raw:
                    raise TaskError(
                        f"{path}: {where} needs both 'min' and 'max'; '{key}' is missing"
                    )
            lower = parse_quantity(raw["min"], meta, f"{where}.min", path)
            upper = parse_quantity(raw["max"], meta, f"{where}.max", path)
            if lower > upper:
                low, high = (format_si(v, variable.dimension) for v in (lower, upper))
                raise TaskError(f"{path}: {where}: min ({low}) is greater than max ({high})")
            if "start" in raw:
                start = parse_quantity(raw["start"], meta, f"{where}.start", path)
                if not lower <= start <= upper:
                    raise TaskError(f"{path}: {where}.start must lie between min and max")
            else:
                start = 0.5 * (lower + upper)
            values[name] = start
            if upper > lower:
                free.append(Bound(name, lower, upper))
        else:
            values[name] = parse_quantity(raw, meta, where, path)
    free.sort(key=lambda b: family_variables.index(b.name))
    return Design(family=family, **values), tuple(free)
