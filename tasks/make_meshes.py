"""Generate the example parts' meshes in tasks/meshes/ (run: python tasks/make_meshes.py).

The meshes are small, exact and reproducible, so the committed files can always be
rebuilt from this script.
"""

from pathlib import Path

import trimesh

HERE = Path(__file__).parent / "meshes"


def magnet() -> trimesh.Trimesh:
    """A Ø15 × 3 mm disc magnet (mm), axis along z, centred at the origin.

    The cutout paper gives no size for its magnet; a Ø15 × 3 mm NdFeB disc (≈ 4.0 g at
    7.5 g/cm³) is a common catalogue part. It lies flat (axis along the approach
    direction) and is grasped at its rim, so the 3 mm rim enters the finger's slot.
    """
    return trimesh.creation.cylinder(radius=7.5, height=3.0, sections=96)


def pin() -> trimesh.Trimesh:
    """A Ø8 × 30 mm dowel pin (mm), axis along z, centred at the origin: ISO 8734's
    hardened steel pin, ≈ 11.8 g at 7.85 g/cm³. Grasped across its axis, it is the
    second cutout task (tasks/pin.yaml): a round part that a slot centres in two
    directions, where the magnet's rim enters the slot edge-on."""
    return trimesh.creation.cylinder(radius=4.0, height=30.0, sections=96)


def main() -> None:
    HERE.mkdir(exist_ok=True)
    for name, make in (("magnet", magnet), ("pin", pin)):
        make().export(HERE / f"{name}.stl")
        print(f"wrote {HERE / f'{name}.stl'}")


if __name__ == "__main__":
    main()
