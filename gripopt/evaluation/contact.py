"""The finger–part contact model: patch size, torsional friction (pure numerics).

A real finger touches a part over a small patch, not at a point. A patch resists a spin
about the contact normal up to a torque of μ·N·(2/3)·a for a circular patch of radius
a under uniform pressure (the friction of each ring of the patch times its lever arm,
integrated); a Hertzian pressure profile gives (3π/16)·μ·N·a, 12 % less. gripopt uses
the uniform-pressure value everywhere, so the simulator's torsional friction and the
soft-finger model of the wrench index W agree.

The patch radius is stated in the task (``object.contact_patch_radius``) or estimated
from Hertz's sphere-on-plane contact: the finger face is a plane of the finger material,
the part a sphere of its material whose radius is the part's radius of curvature at the
grasp, pressed together by the grip force of one finger.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

TORSION_FACTOR = 2.0 / 3.0
"""Torque of a fully sliding circular patch per μ·N·a (uniform pressure)."""


@dataclass(frozen=True)
class ContactModel:
    """The contact patch shared by the simulator and the wrench index.

    Attributes
    ----------
    patch_radius : float, m
        Radius a of the contact patch.
    torsional_friction : float, m
        Largest torque about the contact normal per newton of normal force,
        (2/3)·μ·a.
    is_estimated : bool
        True when ``patch_radius`` comes from the Hertz estimate, False when the task
        states it.
    """

    patch_radius: float
    torsional_friction: float
    is_estimated: bool


def effective_modulus(
    youngs_modulus_a: float, poisson_ratio_a: float, youngs_modulus_b: float, poisson_ratio_b: float
) -> float:
    """Hertz's contact modulus E* (Pa): 1/E* = (1 − ν_a²)/E_a + (1 − ν_b²)/E_b.

    An infinite Young's modulus stands for a rigid body.
    """
    compliance = sum(
        (1.0 - nu**2) / e
        for e, nu in ((youngs_modulus_a, poisson_ratio_a), (youngs_modulus_b, poisson_ratio_b))
        if math.isfinite(e)
    )
    if compliance <= 0:
        raise ValueError("at least one of the two bodies must have a finite Young's modulus")
    return 1.0 / compliance


def hertz_patch_radius(force: float, curvature_radius: float, modulus: float) -> float:
    """Contact radius a (m) of a sphere pressed on a plane (Hertz).

    a = (3·F·R / (4·E*))^(1/3).

    Parameters
    ----------
    force : float, N
        Normal force.
    curvature_radius : float, m
        Radius R of the sphere (the part's radius of curvature at the contact).
    modulus : float, Pa
        Contact modulus E* (:func:`effective_modulus`).
    """
    if force < 0 or curvature_radius <= 0 or modulus <= 0:
        raise ValueError(
            "force must be >= 0 and curvature_radius, modulus > 0. "
            f"Got {force}, {curvature_radius}, {modulus} instead."
        )
    return (3.0 * force * curvature_radius / (4.0 * modulus)) ** (1.0 / 3.0)


def torsional_friction(friction: float, patch_radius: float) -> float:
    """Torsional friction (m): the spin torque limit per newton, (2/3)·μ·a."""
    return TORSION_FACTOR * friction * patch_radius


def curvature_radius(kind: str, dimensions: tuple[float, ...], extents) -> float:
    """The part's radius of curvature (m) at a grasp, for the Hertz estimate.

    Parameters
    ----------
    kind : str
        The simulated shape: "sphere", "cylinder", "box" or "hulls".
    dimensions : tuple of float, m
        Sphere: (radius,); cylinder: (radius, height); otherwise unused.
    extents : (3,) float, m
        Bounding-box extents of the part.

    Returns
    -------
    float
        Sphere and cylinder: their radius (a cylinder's side is a line contact, whose
        patch the sphere model underestimates: a conservative torsional friction).
        Box and mesh parts: half their smallest extent, the curvature of a part
        rounded to its thinnest section -- flat faces really touch over a larger
        patch, so this too errs on the small side. State the radius in the task
        where it matters.
    """
    if kind in ("sphere", "cylinder"):
        return float(dimensions[0])
    return 0.5 * float(min(extents))


def contact_model(
    friction: float,
    grip_force: float,
    stated_patch_radius: float | None,
    part_curvature_radius: float,
    finger_modulus: float,
    finger_poisson_ratio: float,
    part_modulus: float,
    part_poisson_ratio: float,
) -> ContactModel:
    """The contact model of a task: the stated patch radius, or Hertz's at the grip force.

    Parameters
    ----------
    friction : float
        Coulomb coefficient finger–part.
    grip_force : float, N
        Force of one finger.
    stated_patch_radius : float or None, m
        ``object.contact_patch_radius``; None = estimate it.
    part_curvature_radius : float, m
        :func:`curvature_radius` of the part.
    finger_modulus, part_modulus : float, Pa
    finger_poisson_ratio, part_poisson_ratio : float
    """
    if stated_patch_radius is not None:
        radius, is_estimated = stated_patch_radius, False
    else:
        modulus = effective_modulus(
            finger_modulus, finger_poisson_ratio, part_modulus, part_poisson_ratio
        )
        radius = hertz_patch_radius(grip_force, part_curvature_radius, modulus)
        is_estimated = True
    return ContactModel(
        patch_radius=radius,
        torsional_friction=torsional_friction(friction, radius),
        is_estimated=is_estimated,
    )
