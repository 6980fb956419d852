"""Linearised friction cones: the contact model's forces and wrenches as the finite sets
of generators that the wrench-space quality W (``gripopt.evaluation.quality``) and the
MuJoCo engine's static-friction check (``gripopt.sim.static_friction``) both build on.
A contact's cone of Coulomb friction (tangential force up to mu N) is replaced by the
inscribed pyramid of ``n_edges`` edges; a soft-finger contact adds the two pure
torsions about its normal (torque up to the torsional friction times N)."""

from __future__ import annotations

import numpy as np


def friction_cone_edges(
    normals: np.ndarray, mu: float, n_edges: int = 8, first_tangents: np.ndarray | None = None
) -> np.ndarray:
    """Edges of the linearised Coulomb friction cones, with unit normal component.

    Parameters
    ----------
    normals : (k, 3) float
        Contact normals pointing into the object (normalised here).
    mu : float
        Coulomb friction coefficient, ≥ 0.
    n_edges : int
        Edges per cone, evenly spaced around the normal.
    first_tangents : (k, 3) float, optional
        Unit tangent of each contact along which the first edge lies (the inscribed cone
        is exact in that direction); by default one from the world axis least aligned
        with the normal.

    Returns
    -------
    (k, n_edges, 3) float, N per N of normal force
        f_ij = n_i + μ(cos θ_j t1_i + sin θ_j t2_i), θ_j = 2πj/n_edges, so every edge
        carries a unit normal force (Ferrari & Canny 1992). With μ = 0 the edges
        coincide with the normal.
    """
    normals = np.asarray(normals, dtype=float)
    normals = normals / np.linalg.norm(normals, axis=1, keepdims=True)
    if first_tangents is None:
        # Tangent basis from the world axis least aligned with each normal: deterministic
        # and well conditioned for every normal.
        helper_axes = np.eye(3)[np.argmin(np.abs(normals), axis=1)]
        tangents_1 = np.cross(normals, helper_axes)
        tangents_1 /= np.linalg.norm(tangents_1, axis=1, keepdims=True)
    else:
        tangents_1 = np.asarray(first_tangents, dtype=float)
    tangents_2 = np.cross(normals, tangents_1)
    angles = 2.0 * np.pi * np.arange(n_edges) / n_edges
    return normals[:, None, :] + mu * (
        np.cos(angles)[None, :, None] * tangents_1[:, None, :]
        + np.sin(angles)[None, :, None] * tangents_2[:, None, :]
    )


def contact_wrenches(
    points: np.ndarray,
    normals: np.ndarray,
    mu: float,
    max_radius: float,
    n_edges: int = 8,
    torsional_friction: float = 0.0,
    first_tangents: np.ndarray | None = None,
) -> np.ndarray:
    """Wrenches of the linearised contact models of a set of contacts.

    Parameters
    ----------
    points : (k, 3) float, m
        Contact points in the object frame, origin at its centre of mass.
    normals : (k, 3) float
        Contact normals pointing into the object.
    mu : float
        Coulomb friction coefficient, ≥ 0.
    max_radius : float, m
        Largest distance of the object's surface from its centre of mass.
    n_edges : int
        Edges per linearised friction cone.
    torsional_friction : float, m
        Soft-finger contacts: the torque about the normal a contact resists per newton
        of normal force (:mod:`gripopt.evaluation.contact`); 0 = point (hard-finger) contacts.
    first_tangents : (k, 3) float, optional
        See :func:`friction_cone_edges`.

    Returns
    -------
    (k·n_edges [+ 2k], 6) float
        w = (f, p × f / max_radius) per cone edge; dividing the torque by the max radius
        makes force and torque commensurate and ε independent of the object's scale
        (W). With μ = 0 one wrench per contact (the edges coincide). Soft fingers add two
        wrenches per contact, the unit normal force with a torsional moment ±γ·n about
        the normal (γ = ``torsional_friction``): the linearised soft-finger model, whose
        generators are the cone's edges and the pure torsions.
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    if mu == 0:
        n_edges = 1
    forces = friction_cone_edges(normals, mu, n_edges, first_tangents)
    torques = np.cross(points[:, None, :], forces) / max_radius
    wrenches = np.concatenate([forces, torques], axis=2).reshape(-1, 6)
    if torsional_friction <= 0:
        return wrenches
    unit_normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    unit_normals = unit_normals / np.linalg.norm(unit_normals, axis=1, keepdims=True)
    moments = np.cross(points, unit_normals) / max_radius
    torsion = torsional_friction / max_radius * unit_normals
    spins = [
        np.concatenate([unit_normals, moments + sign * torsion], axis=1) for sign in (1.0, -1.0)
    ]
    return np.concatenate([wrenches, *spins])
