"""The world of one MuJoCo trial as an MJCF document: ``model_xml(spec, timestep)``.

The model is compiled from an XML string built from the spec's numbers (``repr`` floats,
so nothing is rounded); :mod:`gripopt.sim.mujoco_trial` runs the protocol in it. The
settings below are read each time a trial builds its model, so a measurement script may
change one for a block of its own trials (docs/decisions.md).

The world is pybullet's, body for body: a lift carriage (slide along -z_TCP) carrying a
motion carriage (slide along +y_TCP; its frame is the TCP frame) carrying two finger
bodies on slide joints along their own +x (the right finger rotated 180 deg about z),
coupled by a joint equality ``q_left = q_right`` -- the gear. Each joint has a velocity
servo, each finger a constant force (the grip force) with viscous joint damping that caps
its speed at the closing speed (see ``model_xml``). The object is a free body with the
spec's mass and
principal inertia; primitives stay primitives, convex pieces become mesh geoms (MuJoCo
collides the convex hull of each piece, exactly: no collision margin). The support is a
plane.

Contact parameters (docs/decisions.md, "MuJoCo engine"):

- Friction: MuJoCo mixes two geoms' parameters by taking the maximum, unless one geom
  has the higher ``priority``; then that geom's friction, ``condim``, ``solref`` and
  ``solimp`` are used. Fingers and support get priority 1, the object 0: a finger-part
  pair has exactly ``friction`` (tangential) and ``spinning_friction`` (torsional, m, per
  newton of normal force), a part-support pair exactly ``support_friction``.
- ``condim`` 4 (tangential + torsional friction, elliptic cone) on the fingers, 3 on the
  support (the contact model has no torsional friction against the table).
- Rigid contacts are as stiff as the timestep allows: ``solref = (2 dt, 1)`` (MuJoCo's
  time constant must be at least two steps) and a nearly hard impedance ``solimp`` that
  rises over 1 mm of penetration (:data:`RIGID_IMPEDANCE`).
- A compliant insert's stiffness k (N/m) and damping (N s/m) use solref's direct form
  (negative values). The direct form is an acceleration per metre of penetration, so it
  is k divided by the part's mass, corrected for the impedance ``d`` the solver applies:
  the static contact force at penetration r is m d / (1 - d) |solref0| r.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from gripopt.sim.protocol import FINGER_DENSITY, piece_volume
from gripopt.sim.spec import TrialSpec

CARRIAGE_MASS = 1.0
"""kg of each carriage body."""

CARRIAGE_GAIN = 1.0e4
"""N s/m, velocity gain of the carriage servos: a 10 m/s^2 ramp lags by ~2 mm/s (measured:
1e5 makes a box at 1.5x its friction limit slide 1 mm during the lift, 1e4 0.01 mm). The
gripper's bodies are gravity-compensated (``gravcomp``): pybullet's joint motors hold
their speed exactly, a servo under gravity would sag at m g / gain."""

CARRIAGE_FORCE = 1.0e5
"""N, force limit of the carriage servos (never reached)."""

# The finger drive is a constant force ``grip_force`` on each finger joint with viscous
# joint damping ``grip_force / closing_speed``: the free fingers close at the closing
# speed, stalled fingers push with exactly the grip force (pybullet's force-limited
# velocity motor in both limits). MuJoCo integrates joint damping implicitly, so it is
# stable at any gain. A force-limited velocity servo is not: the implicit integrator
# linearises the servo with its full gain also while the force range clamps it, and a
# clamped finger chattered at +-0.08 m/s against a disc wedged in a V groove (measured),
# at every gain that gives the grip force at stall.

RIGID_TIME_CONSTANT_STEPS = 2.0
"""Rigid contacts' solref time constant in timesteps (MuJoCo's lower limit)."""

RIGID_DAMPING_RATIO = 3.0
"""Rigid contacts' (and the gear's and the end stop's) solref damping ratio. Measured
with the force-driven fingers: at 1 (critical) a cube clamped between flat fingers sets up a 60 ms
in-and-out cycle of the fingers, the close never stalls and the cube creeps 0.5 mm
during the lift; at 3 each of the 25 no-couple static-hold cases stays within
0.013 mm; at 10 the disc in the V groove creeps 0.3 mm."""

RIGID_IMPEDANCE = (0.99, 0.999, 1.0e-3, 0.5, 2.0)
"""solimp of rigid contacts (fingers without an insert, the support): d rises from 0.99
to 0.999 over 1 mm of penetration. Measured (docs/crosscheck.md): over 0.1 mm the
impedance jumps within the penetration a 100 N grip sets up, and the fingers closing on
the trapezoid fell into a 90 ms in-and-out cycle (every flat-finger close ran to its
time limit, half the trials were then dropped); over 1 mm 63 of 68 flat-finger closes
stall. (How much of a turn the close keeps in a groove, at this depth, is checked on its
own: tests/sim/test_close.py.) A constant 0.99 also stalls, but the close tilts a disc
between flat faces further; a constant 0.995 chatters again."""

STICK_DAMPING_RATIO = 1.0
"""solref damping ratio of the stick weld (docs/decisions.md). Critical: a part stuck
while still moving at up to :data:`REST_SPEED` stops within micrometres; at the rigid
contacts' 3 the weld's slow mode (a 35 ms time constant) carried such parts on by up to
0.009 mm after measurement 1 (``python benchmarks/stick_state.py``)."""

STICK_IMPEDANCE = (0.9999, 0.9999, 1.0e-3, 0.5, 2.0)
"""solimp of the stick weld: as hard as MuJoCo allows."""

JOINT_IMPEDANCE = (0.99, 0.999, 1.0e-4, 0.5, 2.0)
"""solimp of the fingers' end stop and of the gear: d rises to 0.999 within 0.1 mm. At the
contacts' 1 mm the fingers closing on nothing pass the end stop by more than 0.05 mm."""

INSERT_IMPEDANCE = 0.99
"""Constant impedance d (solimp) of compliant-insert contacts (the direct stiffness is
corrected for it)."""

SOLVER_TOLERANCE = 1.0e-10
"""Newton solver's relative tolerance (early exit; MuJoCo's default is 1e-8). Measured on 9
trials of the magnet's V groove: 0 (always all iterations) and 1e-10 give the same outcomes
at 75 and 36 ms per trial; 1e-8 flips one of them."""

IMPRATIO = 10.0
"""MuJoCo's ratio of frictional to normal constraint impedance (elliptic cones): the
friction rows' regularisation is the normal row's divided by it, so a friction force
creeps about ten times slower than at 1. The close needs it, where the stick state does
not act yet: measured with ``python benchmarks/close_check.py``, at 1 the close levelled the disc
turned 5 deg in a 90 deg groove to 0.49 deg, where Coulomb friction keeps at least
1.99 deg for MuJoCo's own contact depth (tests/sim/test_close.py); at 10 it keeps 3.13 deg
(100 gives 3.17 deg: what is left is the depth). Before the stick state, 10 let the disc
turned in the magnet's V groove creep 1.6 deg during the hold; the stick state holds it
now."""

NOSLIP_ITERATIONS = 0
"""MuJoCo's no-slip post-solver iterations (0 = off; see docs/decisions.md)."""

MAX_CONTACTS_PER_PAIR = 8

FINGER_CONDIM = 4
"""Finger contacts: normal, two tangential and the torsional friction (elliptic cone)."""

WXYZ_FROM_XYZW = (3, 0, 1, 2)
"""Indices that turn a quaternion (x, y, z, w) into MuJoCo's (w, x, y, z)."""


def _numbers(values) -> str:
    return " ".join(repr(float(v)) for v in np.ravel(values))


def _quat_wxyz(xyzw) -> str:
    q = np.asarray(xyzw, dtype=float)
    return _numbers(q[list(WXYZ_FROM_XYZW)])


def _contact_parameters(spec: TrialSpec, timestep: float, object_mass: float) -> dict:
    """solref/solimp of the finger geoms (rigid or the insert's stiffness), the support, the
    fingers' end stop (rigid: MuJoCo's default joint limit is soft) and the gear."""
    rigid = {
        "solref": _numbers((RIGID_TIME_CONSTANT_STEPS * timestep, RIGID_DAMPING_RATIO)),
        "solimp": _numbers(RIGID_IMPEDANCE),
    }
    finger = dict(rigid)
    if spec.insert_stiffness is not None:
        # Direct form with a constant impedance d: the contact's relative motion obeys
        # r'' = (1 - d)(F / m - (k / m) r) - d b r' with solref0 = -k (1 - d) / m (m the
        # part's mass). Statically that is the insert's stiffness k exactly; dynamically
        # a slow spring, damped critically by solref1 = -2 sqrt(-solref0) (spec damping is
        # not used: MuJoCo's direct damping acts on this slowed spring, not on k).
        d = INSERT_IMPEDANCE
        stiffness = spec.insert_stiffness * (1.0 - d) / object_mass
        finger = {
            "solref": _numbers((-stiffness, -2.0 * math.sqrt(stiffness))),
            "solimp": _numbers((d, d, 1.0e-3, 0.5, 2.0)),
        }
    joint = {**rigid, "solimp": _numbers(JOINT_IMPEDANCE)}
    stick = {
        "solref": _numbers((RIGID_TIME_CONSTANT_STEPS * timestep, STICK_DAMPING_RATIO)),
        "solimp": _numbers(STICK_IMPEDANCE),
    }
    return {"finger": finger, "support": rigid, "end_stop": joint, "gear": joint, "stick": stick}


def model_xml(spec: TrialSpec, timestep: float) -> str:
    """The MJCF document of one trial's world (public for tests and inspection)."""
    params = _contact_parameters(spec, timestep, spec.object_mass)
    finger_damping = float(spec.grip_force) / max(abs(spec.closing_speed), 1e-6)
    assets: list[str] = []

    def mesh_geoms(prefix: str, hulls, attributes: str) -> list[str]:
        geoms = []
        for i, vertices in enumerate(hulls):
            name = f"{prefix}{i}"
            assets.append(f'<mesh name="{name}" vertex="{_numbers(vertices)}" inertia="shell"/>')
            geoms.append(f'<geom name="{name}" type="mesh" mesh="{name}" {attributes}/>')
        return geoms

    finger_attributes = (
        f'contype="2" conaffinity="1" priority="1" condim="{FINGER_CONDIM}" '
        f'friction="{_numbers((spec.friction, spec.spinning_friction, 0.0))}" '
        f'solref="{params["finger"]["solref"]}" solimp="{params["finger"]["solimp"]}"'
    )
    sides = [
        spec.finger_hulls,
        spec.finger_hulls if spec.right_finger_hulls is None else spec.right_finger_hulls,
    ]
    finger_bodies = []
    for side, (name, position, quaternion) in enumerate(
        (("left", -spec.opening, "1 0 0 0"), ("right", spec.opening, "0 0 0 1"))
    ):
        hulls = [np.asarray(h, dtype=float) for h in sides[side]]
        if not hulls:
            raise ValueError("each finger must have at least one convex piece")
        mass = max(sum(piece_volume(h) for h in hulls) * FINGER_DENSITY, 1.0e-4)
        geoms = "\n".join(mesh_geoms(f"{name}_", hulls, finger_attributes))
        finger_bodies.append(f"""
      <body name="{name}" pos="{_numbers((position, 0, 0))}" quat="{quaternion}" gravcomp="1">
        <joint name="{name}" type="slide" axis="1 0 0" limited="true"
               range="0 {float(spec.opening)!r}" damping="{finger_damping!r}"
               solreflimit="{params["end_stop"]["solref"]}"
               solimplimit="{params["end_stop"]["solimp"]}"/>
        <inertial pos="0 0 0" mass="{float(mass)!r}" diaginertia="{_numbers([mass * 1e-4] * 3)}"/>
        {geoms}
      </body>""")

    shape = spec.object_shape
    object_attributes = 'contype="1" conaffinity="0" priority="0" condim="3" friction="1 0 0"'
    if shape.kind == "box":
        object_geoms = [
            f'<geom type="box" size="{_numbers(0.5 * np.asarray(shape.dimensions))}" '
            f"{object_attributes}/>"
        ]
    elif shape.kind == "cylinder":
        radius, height = (float(d) for d in shape.dimensions)
        object_geoms = [
            f'<geom type="cylinder" size="{_numbers((radius, 0.5 * height))}" {object_attributes}/>'
        ]
    elif shape.kind == "sphere":
        object_geoms = [
            f'<geom type="sphere" size="{_numbers(shape.dimensions[:1])}" {object_attributes}/>'
        ]
    elif shape.kind == "hulls":
        if not shape.hulls:
            raise ValueError("an object of kind 'hulls' needs at least one convex piece")
        object_geoms = mesh_geoms("object_", shape.hulls, object_attributes)
    else:
        raise ValueError(
            f"unknown object shape kind {shape.kind!r}; "
            "expected 'box', 'cylinder', 'sphere' or 'hulls'"
        )
    # The object's world pose: the TCP frame is the world rotated 180 deg about x.
    pose = np.asarray(spec.object_pose, dtype=float)
    position = pose[:3] * (1.0, -1.0, -1.0)
    quaternion = np.empty(4)
    mujoco.mju_mulQuat(quaternion, np.array([0.0, 1.0, 0.0, 0.0]), pose[3:][list(WXYZ_FROM_XYZW)])
    support = ""
    if spec.support_z is not None:
        support = (
            f'<geom name="support" type="plane" size="0 0 1" pos="0 0 {-float(spec.support_z)!r}" '
            f'contype="4" conaffinity="3" priority="1" condim="3" '
            f'friction="{_numbers((spec.support_friction, 0.0, 0.0))}" '
            f'solref="{params["support"]["solref"]}" solimp="{params["support"]["solimp"]}"/>'
        )
    carriage = (
        f'kv="{CARRIAGE_GAIN!r}" forcelimited="true" '
        f'forcerange="{-CARRIAGE_FORCE!r} {CARRIAGE_FORCE!r}"'
    )
    small = _numbers([1e-4] * 3)
    return f"""<mujoco model="grasp_trial">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="{float(timestep)!r}" gravity="0 0 0" integrator="implicitfast"
          cone="elliptic" solver="Newton" iterations="{int(spec.solver_iterations)}"
          tolerance="{SOLVER_TOLERANCE!r}" ls_iterations="50"
          noslip_iterations="{NOSLIP_ITERATIONS}" impratio="{IMPRATIO!r}">
    <flag warmstart="enable"/>
  </option>
  <size memory="8M"/>
  <asset>
    {chr(10).join(assets)}
  </asset>
  <worldbody>
    {support}
    <body name="lift" quat="0 1 0 0" gravcomp="1">
      <joint name="lift" type="slide" axis="0 0 -1"/>
      <inertial pos="0 0 0" mass="{CARRIAGE_MASS!r}" diaginertia="{small}"/>
      <body name="tcp" gravcomp="1">
        <joint name="motion" type="slide" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="{CARRIAGE_MASS!r}" diaginertia="{small}"/>
        {"".join(finger_bodies)}
      </body>
    </body>
    <body name="object" pos="{_numbers(position)}" quat="{_numbers(quaternion)}">
      <freejoint name="object"/>
      <inertial pos="0 0 0" mass="{float(spec.object_mass)!r}"
                diaginertia="{_numbers(spec.object_inertia)}"/>
      {chr(10).join(object_geoms)}
    </body>
  </worldbody>
  <equality>
    <joint joint1="left" joint2="right" polycoef="0 1 0 0 0"
           solref="{params["gear"]["solref"]}" solimp="{params["gear"]["solimp"]}"/>
    <weld name="stick" body1="tcp" body2="object" active="false"
          solref="{params["stick"]["solref"]}" solimp="{params["stick"]["solimp"]}"/>
  </equality>
  <actuator>
    <velocity name="lift" joint="lift" {carriage}/>
    <velocity name="motion" joint="motion" {carriage}/>
    <motor name="left" joint="left"/>
    <motor name="right" joint="right"/>
  </actuator>
</mujoco>"""
