"""The pybullet bodies of one grasp trial: the gripper multibody, the object, the support,
their collision shapes and which of their links may collide.

:mod:`gripopt.sim.world` holds the rest of pybullet's world (the client, the engine and
contact settings, the readings).

The gripper starts at the world origin, its base in the TCP frame's orientation
(:data:`TCP_ORIENTATION`; frames: :mod:`gripopt.sim.world`).

The gripper is one fixed-base multibody whose links are, by index:

====  ==================  =========================================================
link  joint               role
====  ==================  =========================================================
0     prismatic, -z_tcp   lift carriage (positive = up, world +z)
1     prismatic, +y_tcp   motion carriage; its link frame *is* the TCP frame
2     prismatic, +x_tcp   left finger, first convex piece; q = 0 open, q = opening closed
3...  fixed               further convex pieces of the left finger (n - 1 of them)
n+2   prismatic, -x_tcp   right finger (left finger rotated 180 deg about z_tcp)
n+3.. fixed               further convex pieces of the right finger
====  ==================  =========================================================

Every convex piece is read from an OBJ file, the one path of ``createCollisionShape``
that gives it polyhedral features (:data:`POLYHEDRAL_CONTACTS`). Every further convex
piece is its own link on a fixed joint: it moves rigidly with its finger and costs no
degree of freedom, and its contacts name their link. Objects made of convex pieces are
built the same way. pybullet numbers links
depth-first whatever the order they are passed in, so they are passed depth-first.
A body keeps at most :data:`MAX_LINKS` links, so a finger of more pieces than its share
(:data:`MAX_FINGER_LINKS`; a part-shaped finger of a finely curved part) groups them:
each link is then a compound of consecutive pieces, read from an OBJ file with one
object per piece (pybullet makes each object of a mesh file a convex child).
"""

from __future__ import annotations

import itertools
import os
import tempfile
from collections.abc import Sequence
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from scipy.spatial import ConvexHull

from gripopt.sim._quiet_import import pybullet
from gripopt.sim.protocol import FINGER_DENSITY, piece_volume

if TYPE_CHECKING:  # world imports this module: the pose type is only an annotation here
    from gripopt.sim.world import Pose

TCP_ORIENTATION = (1.0, 0.0, 0.0, 0.0)
"""Quaternion (x, y, z, w) of the TCP frame in the world: 180 deg about world x."""

CARRIAGE_MASS = 1.0
"""kg of each carriage link (lift, motion); driven kinematically, so it hardly matters."""

GEAR_FORCE = 1.0e5
"""N, force limit of the gear constraint coupling the fingers (must never saturate)."""

MAX_LINKS = 127
"""Links per multibody beyond the base that pybullet keeps (measured: more are dropped
without a warning, and with them the collision pieces they carry)."""

MAX_FINGER_LINKS = (MAX_LINKS - 2) // 2
"""Links of one finger: the gripper's :data:`MAX_LINKS` less its two carriages, halved."""

LIFT_JOINT = 0
MOTION_JOINT = 1
TCP_LINK = MOTION_JOINT


class Gripper(NamedTuple):
    """Body id and link bookkeeping of the gripper multibody."""

    body: int
    finger_joints: tuple[int, int]
    """Prismatic joints (= link indices) of the left and right finger."""
    finger_links: tuple[tuple[int, ...], tuple[int, ...]]
    """Link indices carrying convex pieces of the left (0) and right (1) finger."""
    gear: int
    """Constraint id of the gear coupling of the finger joints."""


def hull_faces(vertices: np.ndarray) -> np.ndarray:
    """Outward-wound triangles (m, 3) int of the convex hull of ``vertices`` (n, 3) m."""
    hull = ConvexHull(vertices)
    faces = hull.simplices.copy()
    centre = vertices.mean(axis=0)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    normals = np.cross(b - a, c - a)
    # qhull's simplices are not consistently wound; renderers cull by winding.
    is_inward = np.einsum("ij,ij->i", normals, a - centre) < 0
    faces[is_inward] = faces[is_inward][:, ::-1]
    return faces


POLYHEDRAL_CONTACTS = pybullet.URDF_INITIALIZE_SAT_FEATURES
"""``createCollisionShape`` flag that gives a convex mesh its polyhedral features (faces
and edges); Bullet's ``GEOM_INITIALIZE_SAT_FEATURES`` is defined as this same bit, which
pybullet 3.2.7 exports under the URDF name only.

Without them a convex--convex pair gets one contact point per step (GJK), and the pair's
manifold collects up to four over the steps. Those points go stale when a part slides: a
box sliding down flat fingers was held by 1-3 points per finger, off-centre, that turned
it and walked it 2.4 mm sideways, with a mean 15 % of its friction pointing sideways
(``benchmarks/friction_scan.py`` failed: dropped at 1.07 F*, held at 1.05 F*). With
them Bullet clips the touching faces of the two hulls against each other every step
(``btPolyhedralContactClipping::clipHullAgainstHull``) and solves the whole patch: a box
face on a finger face is its four corners. Only the file path of ``createCollisionShape``
takes the flag, so every hull is written to an OBJ file (:func:`_write_obj`)."""

HULL_MARGIN = 0.0
"""m, the collision margin of every convex mesh. Clipping works on the hulls themselves
and ignores margins, so a margin would inflate a hull only against primitives and the
support (GJK's pairs): with none, every pair collides the exact shapes, as MuJoCo does.
pybullet's own default of 1 mm is set on the shape, not the link (measured:
``changeDynamics(collisionMargin=...)`` on a link is ignored), hence :func:`_hull_shape`."""


def _write_obj(path: str, hulls: Sequence[np.ndarray]) -> None:
    """Write convex ``hulls`` (each (n, 3) m) to ``path`` as an OBJ file, one object each
    (pybullet makes each object of a mesh file a convex child)."""
    lines, offset = [], 1
    for index, vertices in enumerate(hulls):
        vertices = np.asarray(vertices, dtype=float)
        lines.append(f"o piece{index}")
        lines.extend(f"v {x:.17g} {y:.17g} {z:.17g}" for x, y, z in vertices)
        lines.extend(
            f"f {a + offset} {b + offset} {c + offset}" for a, b, c in hull_faces(vertices)
        )
        offset += len(vertices)
    with open(path, "w") as file:
        file.write("\n".join(lines) + "\n")


def _hull_shape(client: int, hulls: Sequence[np.ndarray], scratch: str) -> int:
    """A collision shape of convex ``hulls`` (one: a convex mesh; more: a compound with a
    convex child each), with polyhedral features (:data:`POLYHEDRAL_CONTACTS`) and margin
    :data:`HULL_MARGIN`.

    The margin reaches the shape through a throw-away base body (measured: a 0.5 mm gap
    to a compound's child read 0.4 mm at a 0.1 mm margin). pybullet reads the file again
    when a body using the shape is created, so it stays in the directory ``scratch``
    until the caller's bodies exist.
    """
    kw = {"physicsClientId": client}
    path = os.path.join(scratch, f"shape{len(os.listdir(scratch))}.obj")
    _write_obj(path, hulls)
    shape = pybullet.createCollisionShape(
        pybullet.GEOM_MESH, fileName=path, flags=POLYHEDRAL_CONTACTS, **kw
    )
    holder = pybullet.createMultiBody(0.0, shape, **kw)
    pybullet.changeDynamics(holder, -1, collisionMargin=HULL_MARGIN, **kw)
    pybullet.removeBody(holder, **kw)
    return shape


def _compound_visual(
    client: int, hulls: Sequence[np.ndarray], rgba: Sequence[float], scratch: str
) -> int:
    """The visual shape of convex ``hulls``, read like :func:`_hull_shape` from a file."""
    path = os.path.join(scratch, f"visual{len(os.listdir(scratch))}.obj")
    _write_obj(path, hulls)
    return pybullet.createVisualShape(
        pybullet.GEOM_MESH, fileName=path, rgbaColor=list(rgba), physicsClientId=client
    )


def _mesh_visual(client: int, vertices: np.ndarray, rgba: Sequence[float]) -> int:
    vertices = np.asarray(vertices, dtype=float)
    return pybullet.createVisualShape(
        pybullet.GEOM_MESH,
        vertices=vertices.tolist(),
        indices=hull_faces(vertices).ravel().tolist(),
        rgbaColor=list(rgba),
        physicsClientId=client,
    )


def build_gripper(
    client: int,
    finger_hulls: Sequence[np.ndarray],
    opening: float,
    is_visual: bool = False,
    right_finger_hulls: Sequence[np.ndarray] | None = None,
) -> Gripper:
    """Create the gripper multibody at the start pose, fingers open.

    Parameters
    ----------
    client : int
        pybullet client id.
    finger_hulls : sequence of (n, 3) float, m
        Convex pieces of the LEFT finger in the left-finger frame (inner face x = 0,
        material at x <= 0).
    opening : float, m
        Distance of each inner face from x_tcp = 0 at the start; also the closing stroke
        (joint range [0, opening]: the fingers stop when their inner faces meet).
    is_visual : bool
        Also create visual shapes (for rendering only; costs time).
    right_finger_hulls : sequence of (n, 3) float, m, optional
        Convex pieces of the RIGHT finger in the same left-finger convention (its own
        frame rotated 180 deg about z onto the left one). None: the left finger's pieces
        (a symmetric finger pair, e.g. flat and cutout fingers). Part-shaped fingers of
        an asymmetric part differ on the two sides.

    Returns
    -------
    Gripper
    """
    sides = [[np.asarray(h, dtype=float) for h in finger_hulls]]
    sides.append(
        sides[0]
        if right_finger_hulls is None
        else [np.asarray(h, dtype=float) for h in right_finger_hulls]
    )
    if not sides[0] or not sides[1]:
        raise ValueError("each finger must have at least one convex piece")
    identity = (0.0, 0.0, 0.0, 1.0)
    flip_z = (0.0, 0.0, 1.0, 0.0)  # 180 deg about z: the right finger faces the left one

    def pieces(hulls, scratch):
        """Per link of a finger: its collision shape, visual shape and mass."""
        rgba = (0.2, 0.4, 0.8, 1.0)
        groups = np.array_split(np.arange(len(hulls)), min(len(hulls), MAX_FINGER_LINKS))
        shapes, visuals, masses = [], [], []
        for group in groups:
            members = [hulls[i] for i in group]
            shapes.append(_hull_shape(client, members, scratch))
            if not is_visual:
                visuals.append(-1)
            elif len(members) == 1:
                visuals.append(_mesh_visual(client, members[0], rgba))
            else:
                visuals.append(_compound_visual(client, members, rgba, scratch))
            masses.append(max(sum(piece_volume(h) for h in members) * FINGER_DENSITY, 1.0e-4))
        return shapes, visuals, masses

    # Per link: mass, collision, visual, position, orientation, parent (0 = base), type,
    # axis. pybullet renumbers links depth-first, so they are listed depth-first here:
    # lift, motion, left finger, its extra pieces, right finger, its extra pieces.
    right_joint = 2 + min(len(sides[0]), MAX_FINGER_LINKS)
    links = [
        (CARRIAGE_MASS, -1, -1, (0, 0, 0), identity, 0, pybullet.JOINT_PRISMATIC, (0, 0, -1)),
        (CARRIAGE_MASS, -1, -1, (0, 0, 0), identity, 1, pybullet.JOINT_PRISMATIC, (0, 1, 0)),
    ]
    # Every shape is read from its OBJ file again when the body is created (_hull_shape),
    # so the files live until then.
    with tempfile.TemporaryDirectory(prefix="gripopt-pieces-") as scratch:
        for hulls, joint, position, orientation in (
            (sides[0], 2, (-opening, 0, 0), identity),
            (sides[1], right_joint, (opening, 0, 0), flip_z),
        ):
            shapes, visuals, masses = pieces(hulls, scratch)
            links.append(
                (
                    masses[0],
                    shapes[0],
                    visuals[0],
                    position,
                    orientation,
                    2,
                    pybullet.JOINT_PRISMATIC,
                    (1, 0, 0),
                )
            )
            links.extend(
                (
                    masses[i],
                    shapes[i],
                    visuals[i],
                    (0, 0, 0),
                    identity,
                    joint + 1,
                    pybullet.JOINT_FIXED,
                    (0, 0, 0),
                )
                for i in range(1, len(shapes))
            )
        n_links = len(links)
        body = pybullet.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=-1,
            baseVisualShapeIndex=-1,
            basePosition=(0.0, 0.0, 0.0),
            baseOrientation=TCP_ORIENTATION,
            linkMasses=[float(link[0]) for link in links],
            linkCollisionShapeIndices=[link[1] for link in links],
            linkVisualShapeIndices=[link[2] for link in links],
            linkPositions=[link[3] for link in links],
            linkOrientations=[link[4] for link in links],
            linkInertialFramePositions=[(0, 0, 0)] * n_links,
            linkInertialFrameOrientations=[identity] * n_links,
            linkParentIndices=[link[5] for link in links],
            linkJointTypes=[link[6] for link in links],
            linkJointAxis=[link[7] for link in links],
            physicsClientId=client,
        )
    finger_joints = (2, right_joint)
    left = tuple(range(2, right_joint))
    right = tuple(range(right_joint, n_links))
    for link in range(-1, n_links):
        # No damping anywhere: the drives and contacts alone decide the motion.
        pybullet.changeDynamics(
            body,
            link,
            linearDamping=0.0,
            angularDamping=0.0,
            jointDamping=0.0,
            physicsClientId=client,
        )
    for link in (*left, *right):
        pybullet.changeDynamics(
            body,
            link,
            lateralFriction=1.0,
            spinningFriction=0.0,
            rollingFriction=0.0,
            restitution=0.0,
            physicsClientId=client,
        )
    for joint in finger_joints:
        pybullet.changeDynamics(
            body, joint, jointLowerLimit=0.0, jointUpperLimit=opening, physicsClientId=client
        )
    # pybullet gives every new joint a velocity motor; switch them all off explicitly.
    moving = [LIFT_JOINT, MOTION_JOINT, *finger_joints]
    pybullet.setJointMotorControlArray(
        body,
        moving,
        pybullet.VELOCITY_CONTROL,
        targetVelocities=[0.0] * 4,
        forces=[0.0] * 4,
        physicsClientId=client,
    )
    gear = pybullet.createConstraint(
        body,
        finger_joints[0],
        body,
        finger_joints[1],
        pybullet.JOINT_GEAR,
        (1, 0, 0),
        (0, 0, 0),
        (0, 0, 0),
        physicsClientId=client,
    )
    # Both finger joints count positive when closing, so the coupling is q_left = q_right.
    pybullet.changeConstraint(
        gear, gearRatio=-1.0, maxForce=GEAR_FORCE, erp=0.2, physicsClientId=client
    )
    return Gripper(body=body, finger_joints=finger_joints, finger_links=(left, right), gear=gear)


def build_object(
    client: int,
    kind: str,
    dimensions: Sequence[float],
    hulls: Sequence[np.ndarray],
    mass: float,
    inertia: np.ndarray,
    pose: Pose,
    is_visual: bool = False,
    support_hull: np.ndarray | None = None,
) -> int:
    """Create the object: a cylinder and a sphere stay primitives, a box becomes the
    convex hull of its corners (:data:`POLYHEDRAL_CONTACTS`), convex pieces become fixed
    links.

    Parameters
    ----------
    client : int
        pybullet client id.
    kind : str
        "box" | "cylinder" | "sphere" | "hulls".
    dimensions : sequence of float, m
        box: full extents (x, y, z); cylinder: (radius, height) along body z;
        sphere: (radius,).
    hulls : sequence of (n, 3) float, m
        For ``kind == "hulls"``: convex pieces in the body frame.
    mass : float, kg
    inertia : (3,) float, kg m^2
        Principal moments; the body frame is the centre of mass and principal axes.
    pose : Pose
        World pose of the body frame.
    is_visual : bool
        Also create visual shapes.
    support_hull : (n, 3) float or None, m
        For ``kind == "hulls"``: points whose convex hull becomes the last link, for
        :func:`route_support_contacts`.

    Returns
    -------
    body : int
    """
    kw = {"physicsClientId": client}
    # Every hull is read from its OBJ file again when the body is created (_hull_shape).
    with tempfile.TemporaryDirectory(prefix="gripopt-pieces-") as scratch:
        shape, visual, extra_shapes, extra_visuals = _object_shapes(
            client, kind, dimensions, hulls, is_visual, support_hull, scratch
        )
        n_extra = len(extra_shapes)
        identity = (0.0, 0.0, 0.0, 1.0)
        # Extra pieces carry a negligible mass so that the body's mass and inertia are the
        # spec's (set on the base below) to 1e-6 relative.
        body = pybullet.createMultiBody(
            baseMass=mass,
            baseCollisionShapeIndex=shape,
            baseVisualShapeIndex=visual,
            basePosition=pose.position,
            baseOrientation=pose.orientation,
            linkMasses=[mass * 1.0e-6] * n_extra,
            linkCollisionShapeIndices=extra_shapes,
            linkVisualShapeIndices=extra_visuals,
            linkPositions=[(0, 0, 0)] * n_extra,
            linkOrientations=[identity] * n_extra,
            linkInertialFramePositions=[(0, 0, 0)] * n_extra,
            linkInertialFrameOrientations=[identity] * n_extra,
            linkParentIndices=[0] * n_extra,
            linkJointTypes=[pybullet.JOINT_FIXED] * n_extra,
            linkJointAxis=[(0, 0, 0)] * n_extra,
            **kw,
        )
    for link in range(-1, n_extra):
        pybullet.changeDynamics(
            body,
            link,
            lateralFriction=1.0,
            spinningFriction=0.0,
            rollingFriction=0.0,
            restitution=0.0,
            linearDamping=0.0,
            angularDamping=0.0,
            **kw,
        )
    pybullet.changeDynamics(
        body, -1, mass=mass, localInertiaDiagonal=[float(i) for i in inertia], **kw
    )
    for link in range(n_extra):
        pybullet.changeDynamics(body, link, localInertiaDiagonal=[mass * 1.0e-12] * 3, **kw)
    return body


def _object_shapes(
    client: int,
    kind: str,
    dimensions: Sequence[float],
    hulls: Sequence[np.ndarray],
    is_visual: bool,
    support_hull: np.ndarray | None,
    scratch: str,
) -> tuple[int, int, list[int], list[int]]:
    """The object's base collision and visual shapes and its extra pieces' (links), as
    :func:`build_object` describes them; hull files go to ``scratch``."""
    rgba = (0.9, 0.5, 0.1, 1.0)
    kw = {"physicsClientId": client}
    extra_shapes: list[int] = []
    extra_visuals: list[int] = []
    if kind == "box":
        half = [0.5 * float(d) for d in dimensions]
        # A hull of its corners: pybullet's box primitive has no polyhedral features.
        corners = np.array(list(itertools.product(*[(-h, h) for h in half])))
        shape = _hull_shape(client, [corners], scratch)
        visual = (
            pybullet.createVisualShape(pybullet.GEOM_BOX, halfExtents=half, rgbaColor=rgba, **kw)
            if is_visual
            else -1
        )
    elif kind == "cylinder":
        radius, height = (float(d) for d in dimensions)
        shape = pybullet.createCollisionShape(
            pybullet.GEOM_CYLINDER, radius=radius, height=height, **kw
        )
        visual = (
            pybullet.createVisualShape(
                pybullet.GEOM_CYLINDER, radius=radius, length=height, rgbaColor=rgba, **kw
            )
            if is_visual
            else -1
        )
    elif kind == "sphere":
        radius = float(dimensions[0])
        shape = pybullet.createCollisionShape(pybullet.GEOM_SPHERE, radius=radius, **kw)
        visual = (
            pybullet.createVisualShape(pybullet.GEOM_SPHERE, radius=radius, rgbaColor=rgba, **kw)
            if is_visual
            else -1
        )
    elif kind == "hulls":
        if not hulls:
            raise ValueError("an object of kind 'hulls' needs at least one convex piece")
        shapes = [_hull_shape(client, [h], scratch) for h in hulls]
        visuals = [_mesh_visual(client, h, rgba) if is_visual else -1 for h in hulls]
        shape, extra_shapes = shapes[0], shapes[1:]
        visual, extra_visuals = visuals[0], visuals[1:]
        if support_hull is not None:
            points = np.asarray(support_hull, dtype=float)
            extra_shapes.append(_hull_shape(client, [points[ConvexHull(points).vertices]], scratch))
            extra_visuals.append(-1)
    else:
        raise ValueError(
            f"unknown object shape kind {kind!r}; expected 'box', 'cylinder', 'sphere' or 'hulls'"
        )
    if len(extra_shapes) > MAX_LINKS:
        # pybullet silently drops the links of a multibody beyond its limit.
        raise ValueError(
            f"an object of {len(extra_shapes) + 1} convex pieces exceeds pybullet's "
            f"{MAX_LINKS + 1} links per body; use fewer, coarser pieces"
        )
    return shape, visual, extra_shapes, extra_visuals


OBJECT_GROUP = 64
GRIPPER_GROUP = 128
"""Collision groups of the object's and the gripper's links: clear of Bullet's own groups
(1 dynamic, 2 static -- the support --, 4 kinematic, 8, 16, 32), whose masks include them."""


def exclude_own_pairs(client: int, body: int, links: Sequence[int], group: int) -> None:
    """Keep pairs of ``links`` of one body out of the broadphase.

    pybullet already discards them later (no self-collision within a multibody), but
    only after the broadphase has paired every two overlapping pieces and, with
    ``deterministicOverlappingPairs``, sorted those pairs every step: for a part of
    ~100 pieces that was most of a step (docs/performance.md, "Figures behind the code's
    limits").
    With ``collisionFilterMode`` 1 two links pair when either's group is in the other's
    mask, so the group is left out of the mask and in no other body's group.
    """
    mask = 0xFFFF & ~group
    for link in links:
        pybullet.setCollisionFilterGroupMask(body, link, group, mask, physicsClientId=client)


def route_support_contacts(
    client: int, body: int, hull_link: int, support: int, gripper: int, gripper_links: Sequence[int]
) -> None:
    """Let the support touch only the object's convex hull, the fingers only its pieces.

    A plane cannot enter a concavity, so its contact with a union of convex pieces is its
    contact with their convex hull: one pair instead of one per piece resting on it
    (measured on the bevel gear's 157 pieces: 104 pairs, 200-400 contact points per step,
    most of the solver's work).

    Parameters
    ----------
    client : int
        pybullet client id.
    body : int
        The object, built with a ``support_hull``: ``hull_link``, its last link.
    hull_link : int
    support : int
        The support plane body.
    gripper : int
    gripper_links : sequence of int
        Links of the gripper carrying collision shapes.
    """
    kw = {"physicsClientId": client}
    for link in range(-1, hull_link):
        pybullet.setCollisionFilterPair(body, support, link, -1, 0, **kw)
    for link in gripper_links:
        pybullet.setCollisionFilterPair(body, gripper, hull_link, link, 0, **kw)


def build_support(client: int, z_world: float, is_visual: bool = False) -> int:
    """Create a static support plane (table) at world height ``z_world`` (m), normal +z."""
    kw = {"physicsClientId": client}
    shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, planeNormal=(0, 0, 1), **kw)
    visual = (
        pybullet.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=(0.2, 0.2, 1e-4), rgbaColor=(0.7, 0.7, 0.7, 1.0), **kw
        )
        if is_visual
        else -1
    )
    body = pybullet.createMultiBody(0.0, shape, visual, basePosition=(0.0, 0.0, z_world), **kw)
    pybullet.changeDynamics(
        body, -1, restitution=0.0, spinningFriction=0.0, rollingFriction=0.0, **kw
    )
    return body
