"""Generate the SMS example parts in tasks/meshes/ (run: python tasks/make_sms_parts.py).

The SMS paper (§4.2) evaluates a trapezoid-shaped workpiece and three end-of-life (EOL)
variants with deliberately amplified local deviations, and illustrates the method on an
EOL bevel gear (Fig. 2, Fig. 4). The paper gives no dimensions; the ones below are
chosen so that a parallel gripper with a 70 mm total stroke (the paper's Schunk EGU-70)
opens well around the grasped section (40 mm plus the pose envelope).

All meshes are in **mm** (declare ``units: mm``), already in the grasp frame of docs/concepts.md
(identity grasp pose): x = closing direction, y = finger width direction, z = approach
direction, the support (table) on the +z side. They are built with manifold3d booleans,
every status checked, so each file is watertight and consistently wound; the script is
deterministic, so the committed files can always be rebuilt from it.

Trapezoid (nominal)
    A prism 60 mm long along y with a trapezoidal section in the x–z plane: the 40 mm
    side faces the gripper (z = -10 mm), the 25 mm side rests on the table
    (z = +10 mm), 20 mm high. The fingers close on the two sloped flanks (20.6° from
    the approach direction), so a finger must dip t deep to touch a band of height
    about 2.7 t — the trade-off between B and t that the SMS paper's grid explores —
    and the flanks narrowing towards the table hold the part against gravity.
Variants (local deviations on the grasped flanks, each within 1–2 % of the volume)
    ``broken_corner``: the edge between the left flank and the wide face is chipped off
    (a 45° notch 5.7 mm deep along its diagonal) from the end y = -30 mm to y = -5 mm.
    ``buildup``: a material build-up on the right flank, a spherical bump of radius
    5 mm protruding 3 mm, centred at y = 8 mm, z = -2 mm.
    ``bent_flank``: the left flank bowed outward, its wide edge displaced by
    2.5 mm·(1 - (y/30 mm)²) (2.5 mm at mid-length, 0 at the ends), hinged at the
    narrow edge.
Bevel gear (nominal)
    A toothed cone frustum, 18 straight teeth (tip radius 20 mm, root radius 16.5 mm at
    the back face, tapering to 65 %), 12 mm high, with a Ø10 mm bore; axis along z,
    back face on the table (z = +6 mm), the small end towards the gripper.
Variant ``damaged_tooth``
    The tooth facing the right finger (+x) is upset by an impact: 8 % larger radially
    and tangentially along its whole length (1.6 mm proud of the tip cone at the back).
"""

from pathlib import Path

import numpy as np
import trimesh
from manifold3d import CrossSection, Error, Manifold, Mesh64

HERE = Path(__file__).parent / "meshes"

LENGTH = 60.0  # mm, trapezoid length along y
WIDE = 40.0  # mm, parallel side facing the gripper (z = -HEIGHT/2)
NARROW = 25.0  # mm, parallel side on the table (z = +HEIGHT/2)
HEIGHT = 20.0  # mm

N_TEETH = 18
TIP_RADIUS = 20.0  # mm, at the back face
ROOT_RADIUS = 16.5  # mm, at the back face
GEAR_HEIGHT = 12.0  # mm
TAPER = 0.65  # radius of the small end / radius of the back face
BORE_RADIUS = 5.0  # mm


def _checked(solid: Manifold, step: str) -> Manifold:
    if solid.status() != Error.NoError:
        raise RuntimeError(f"manifold3d failed at '{step}': {solid.status().name}")
    return solid


def _to_trimesh(solid: Manifold) -> trimesh.Trimesh:
    mesh = solid.to_mesh64()
    return trimesh.Trimesh(
        vertices=np.array(mesh.vert_properties[:, :3], dtype=np.float64),
        faces=np.array(mesh.tri_verts, dtype=np.int64),
        process=False,
    )


def _from_arrays(vertices: np.ndarray, faces: np.ndarray, step: str) -> Manifold:
    return _checked(
        Manifold(
            Mesh64(
                vert_properties=np.ascontiguousarray(vertices, dtype=np.float64),
                tri_verts=np.ascontiguousarray(faces, dtype=np.uint64),
            )
        ),
        step,
    )


def _lofted_trapezoid(left_bow: float, n_slices: int) -> Manifold:
    """The trapezoid as a prism of ``n_slices`` sections along y, the left wide edge
    moved outward (−x) by ``left_bow·(1 − (y/30)²)`` mm.

    Built as explicit arrays (not a boolean) because a bend is a vertex displacement,
    which booleans cannot express.
    """
    y = np.linspace(-LENGTH / 2, LENGTH / 2, n_slices)
    bow = left_bow * (1.0 - (2.0 * y / LENGTH) ** 2)
    # Section corners, counter-clockwise seen from +y:
    # wide-left, narrow-left, narrow-right, wide-right.
    x = np.stack(
        [
            -WIDE / 2 - bow,
            np.full_like(y, -NARROW / 2),
            np.full_like(y, NARROW / 2),
            np.full_like(y, WIDE / 2),
        ],
        axis=1,
    )
    z = np.broadcast_to([-HEIGHT / 2, HEIGHT / 2, HEIGHT / 2, -HEIGHT / 2], x.shape)
    vertices = np.stack([x, np.broadcast_to(y[:, None], x.shape), z], axis=2).reshape(-1, 3)
    # Side quads between section i and i+1, corner j and j+1 (mod 4).
    i, j = np.meshgrid(np.arange(n_slices - 1), np.arange(4), indexing="ij")
    a = 4 * i + j
    b = 4 * i + (j + 1) % 4
    sides = np.concatenate([np.stack([a, b, b + 4], -1), np.stack([a, b + 4, a + 4], -1)]).reshape(
        -1, 3
    )
    last = 4 * (n_slices - 1)
    caps = np.array([[0, 2, 1], [0, 3, 2], [last, last + 1, last + 2], [last, last + 2, last + 3]])
    faces = np.concatenate([sides, caps])
    solid = _from_arrays(vertices, faces, "lofted trapezoid")
    if solid.volume() < 0 or solid.is_empty():
        # manifold3d rejects inward meshes as empty; flip the winding then.
        solid = _from_arrays(vertices, faces[:, ::-1], "lofted trapezoid (flipped)")
    return solid


def trapezoid() -> Manifold:
    """The nominal trapezoid (mm), see the module docstring."""
    return _lofted_trapezoid(0.0, 2)


def trapezoid_broken_corner() -> Manifold:
    """The trapezoid with the wide-face/left-flank edge chipped off for y ∈ [-30, -5] mm."""
    chip_length = 26.0  # from y = -31 (past the end face) to y = -5
    chip = (
        Manifold.cube((8.0, chip_length, 8.0), center=True)
        .rotate((0.0, 45.0, 0.0))
        .translate((-WIDE / 2, -LENGTH / 2 - 1.0 + chip_length / 2, -HEIGHT / 2))
    )
    return _checked(trapezoid() - chip, "broken corner: subtract chip")


def trapezoid_buildup() -> Manifold:
    """The trapezoid with a spherical bump (r = 5 mm, 3 mm proud) on the right flank."""
    run, rise = (WIDE - NARROW) / 2, HEIGHT
    normal = np.array([rise, 0.0, run]) / np.hypot(rise, run)  # outward, right flank
    z_bump = -2.0
    on_flank = np.array([WIDE / 2 - run * (z_bump + HEIGHT / 2) / HEIGHT, 8.0, z_bump])
    radius, proud = 5.0, 3.0
    centre = on_flank - (radius - proud) * normal
    bump = Manifold.sphere(radius, 32).translate(tuple(centre))
    return _checked(trapezoid() + bump, "build-up: add bump")


def trapezoid_bent_flank() -> Manifold:
    """The trapezoid with the left flank bowed 2.5 mm outward at mid-length."""
    return _lofted_trapezoid(2.5, 31)


def _tooth_ring() -> np.ndarray:
    """(4·N_TEETH, 2) mm, the gear outline at the back face, counter-clockwise."""
    pitch = 2 * np.pi / N_TEETH
    centres = pitch * np.arange(N_TEETH)
    offsets = np.array([-0.25, -0.12, 0.12, 0.25]) * pitch
    radii = np.array([ROOT_RADIUS, TIP_RADIUS, TIP_RADIUS, ROOT_RADIUS])
    angles = (centres[:, None] + offsets).ravel()
    r = np.tile(radii, N_TEETH)
    return np.stack([r * np.cos(angles), r * np.sin(angles)], axis=1)


def _place_gear(solid: Manifold) -> Manifold:
    """Extrusion frame (back face at z = 0, cone up +z) → grasp frame (back face on the
    table at z = +GEAR_HEIGHT/2, small end towards the gripper)."""
    # A half turn about x keeps +x (the damaged tooth) at +x.
    return solid.rotate((180.0, 0.0, 0.0)).translate((0.0, 0.0, GEAR_HEIGHT / 2))


def bevel_gear() -> Manifold:
    """The nominal bevel-gear-like part (mm), see the module docstring."""
    cone = CrossSection([_tooth_ring()]).extrude(GEAR_HEIGHT, scale_top=(TAPER, TAPER))
    bore = Manifold.cylinder(3 * GEAR_HEIGHT, BORE_RADIUS, BORE_RADIUS, 48, center=True)
    return _place_gear(_checked(cone - bore, "bevel gear: bore"))


def bevel_gear_damaged_tooth() -> Manifold:
    """The bevel gear with the +x tooth upset 8 % (radially and tangentially)."""
    pitch = 2 * np.pi / N_TEETH
    angles = np.array([-0.25, -0.12, 0.12, 0.25]) * pitch
    # Start the tooth 1 mm inside the root circle so the union overlaps the gear body.
    radii = np.array([ROOT_RADIUS - 1.0, TIP_RADIUS, TIP_RADIUS, ROOT_RADIUS - 1.0])
    outline = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    tooth = CrossSection([outline]).extrude(GEAR_HEIGHT, scale_top=(TAPER, TAPER))
    tooth = _place_gear(tooth.scale((1.08, 1.08, 1.0)))
    return _checked(bevel_gear() + tooth, "damaged tooth: add upset tooth")


PARTS = {
    "trapezoid": trapezoid,
    "trapezoid_broken_corner": trapezoid_broken_corner,
    "trapezoid_buildup": trapezoid_buildup,
    "trapezoid_bent_flank": trapezoid_bent_flank,
    "bevel_gear": bevel_gear,
    "bevel_gear_damaged_tooth": bevel_gear_damaged_tooth,
}


def main() -> None:
    HERE.mkdir(exist_ok=True)
    for name, build in PARTS.items():
        mesh = _to_trimesh(_checked(build(), name))
        if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
            raise RuntimeError(f"{name} is not a closed, outward-wound solid")
        path = HERE / f"{name}.stl"
        mesh.export(path)
        print(f"wrote {path} ({len(mesh.faces)} triangles, {mesh.volume:.0f} mm^3)")


if __name__ == "__main__":
    main()
