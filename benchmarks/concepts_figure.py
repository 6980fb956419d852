"""Draw docs/concepts_families.png: the design variables of the finger families.

The cutout section is the real one of gripopt.geometry.finger; the SMS panel is a sketch.

    python benchmarks/concepts_figure.py
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import matplotlib.figure
from matplotlib.patches import Circle, Polygon, Rectangle

from gripopt.geometry.finger import cutout_section

ROOT = Path(__file__).resolve().parents[1]
FIGURE = ROOT / "docs" / "concepts_families.png"

MM = 1e3
D, W, ALPHA1, ALPHA2 = 5e-3, 3e-3, math.radians(60), math.radians(90)
LENGTH, THICKNESS, TCP_OFFSET, CUT = 0.05, 0.012, 0.035, 0.0


def cutout_panel(ax):
    section = (
        cutout_section(
            D,
            W,
            ALPHA1,
            ALPHA2,
            length=LENGTH,
            thickness=THICKNESS,
            tcp_offset=TCP_OFFSET,
            cut_position=CUT,
        )
        * MM
    )
    ax.add_patch(Polygon(section, closed=True, facecolor="#9ecae1", edgecolor="k"))
    d, w, centre = D * MM, W * MM, CUT * MM
    low, high = centre - w / 2, centre + w / 2
    face_low = low - d * math.tan(ALPHA1 / 2)
    face_high = high + d * math.tan(ALPHA2 / 2)
    arrow = dict(arrowstyle="<->", lw=0.8)
    ax.annotate("", (-d, face_high + 1.2), (0, face_high + 1.2), arrowprops=arrow)
    ax.text(-d / 2, face_high + 1.7, "d", ha="center", fontsize=9)
    ax.annotate("", (-d - 0.6, low), (-d - 0.6, high), arrowprops=arrow)
    ax.text(-d - 1.0, centre, "w", ha="right", va="center", fontsize=9)
    ax.annotate("", (0.6, face_low), (0.6, face_high), arrowprops=arrow)
    ax.text(1.0, centre, "opening =\nw + d·tan(α1/2)\n  + d·tan(α2/2)", fontsize=7, va="center")
    for z, face_z, label in ((low, face_low, "α1/2"), (high, face_high, "α2/2")):
        ax.plot([-d, 0], [z, z], "k:", lw=0.7)  # the face normal through the wall's foot
        ax.text(
            -0.4 * d,
            0.5 * (z + face_z) + (0.9 if z > centre else -0.9),
            label,
            fontsize=8,
            ha="center",
            va="center",
        )
    ax.axhline(centre, color="g", lw=0.6, ls="--")
    ax.text(-THICKNESS * MM + 0.3, centre + 0.4, "cut_position", color="g", fontsize=7)
    ax.annotate(
        "",
        (-THICKNESS * MM + 4, -9.0),
        (-THICKNESS * MM + 0.5, -9.0),
        arrowprops=dict(arrowstyle="->"),
    )
    ax.text(-THICKNESS * MM + 0.5, -8.3, "x: closing", fontsize=7)
    ax.annotate(
        "",
        (-THICKNESS * MM + 0.5, -5.5),
        (-THICKNESS * MM + 0.5, -9.0),
        arrowprops=dict(arrowstyle="->"),
    )
    ax.text(-THICKNESS * MM + 0.9, -6.0, "z: approach", fontsize=7)
    ax.set_title(
        "cutout: section x–z of the left finger\n(wall 1 base side, wall 2 tip side)", fontsize=9
    )
    ax.set_xlim(-THICKNESS * MM - 1, 9)
    ax.set_ylim(-10, 11)


def width_panel(ax):
    B, H = 25.0, 12.0
    for sign in (-1, 1):
        x0 = -6.0 - H if sign < 0 else 6.0
        ax.add_patch(Rectangle((x0, -B / 2), H, B, facecolor="#9ecae1", edgecolor="k"))
    ax.add_patch(Circle((0, 0), 6.0, facecolor="#fdae6b", edgecolor="k"))
    ax.annotate(
        "", (-6 - H - 1.5, -B / 2), (-6 - H - 1.5, B / 2), arrowprops=dict(arrowstyle="<->")
    )
    ax.text(-6 - H - 2.2, 0, "B", ha="right", va="center")
    ax.annotate("", (-6, B / 2 + 2), (6, B / 2 + 2), arrowprops=dict(arrowstyle="<->"))
    ax.text(0, B / 2 + 3, "the fingers close along x", ha="center", fontsize=7)
    ax.text(0, -B / 2 - 3, "y: finger width", ha="center", fontsize=7)
    ax.set_title("flat / cutout: top view x–y", fontsize=9)
    ax.set_xlim(-25, 25)
    ax.set_ylim(-20, 20)


def sms_panel(ax):
    H, t, b, z0, z1 = 8.0, 4.0, 3.0, -14.0, 14.0
    face = 0.0
    ax.add_patch(
        Rectangle(
            (face - H - t - b, z0),
            H + t + b,
            z1 - z0,
            facecolor="#9ecae1",
            edgecolor="k",
            label="rigid base",
        )
    )
    ax.add_patch(
        Rectangle(
            (face - t - b, -7),
            t + b,
            14,
            facecolor="#a1d99b",
            edgecolor="k",
            label="compliant insert",
        )
    )
    ax.add_patch(
        Circle((face + 8 - t, 0), 8, facecolor="#fdae6b", edgecolor="k", alpha=0.9, label="part")
    )
    for x0, x1, y, label in (
        (face - t, face, -9.5, "t"),
        (face - t - b, face - t, 9, "b"),
        (face - H - t - b, face - t - b, 16, "H (eq. 4)"),
    ):
        ax.annotate("", (x0, y), (x1, y), arrowprops=dict(arrowstyle="<->"))
        ax.text(0.5 * (x0 + x1), y + 0.8, label, ha="center", fontsize=8)
    ax.axvline(face, color="k", lw=0.5, ls="--")
    ax.text(face + 0.3, z0 + 0.5, "face plane", fontsize=7)
    ax.set_title(
        "sms: section x–z (sketch)\ncavity holds the envelope, insert the part", fontsize=9
    )
    ax.legend(fontsize=7, loc="lower left")
    ax.set_xlim(face - H - t - b - 2, 12)
    ax.set_ylim(z0 - 2, z1 + 6)


def draw(out: Path = FIGURE, dpi: int = 110) -> Path:
    """Draw the three panels into ``out`` (a PNG); returns it."""
    # A figure of its own, not pyplot's: no backend to choose, no global state left.
    fig = matplotlib.figure.Figure(figsize=(12, 4.6))
    axes = fig.subplots(1, 3)
    for panel, ax in zip((cutout_panel, width_panel, sms_panel), axes):
        panel(ax)
        ax.set_aspect("equal")
        ax.set_xlabel("mm")
    fig.tight_layout()
    fig.savefig(out, dpi=dpi)
    return Path(out)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=FIGURE, help=f"default {FIGURE}")
    args = parser.parse_args(argv)
    sys.stdout.write(f"{draw(args.out)}\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
