"""Can a gripper's contacts hold a clamped part still? The static-friction check of the
MuJoCo engine's stick state (docs/decisions.md, "Static friction: the stick state").

A part at rest relative to force-driven fingers stays at rest as long as some set of
contact forces -- each inside its friction cone, the two fingers together pressing with
their whole grip force -- gives the part the wrench it needs to move with the gripper.
:func:`can_hold` answers that as a feasibility problem: each contact's friction cone (the
tangential force up to mu N and the torque about the normal up to mu_t N, MuJoCo's
elliptic cone) is replaced by the inscribed polytope spanned by ``n_edges`` tangential
edges and the two torsional ones, so the answer is conservative by at most
1 - cos(pi / n_edges) (2 % at 16 edges) -- and exact for a force through a contact's
tangent plane along the first edge, which points along the tangential part of the
demanded force.

The normal forces are free (a clamped rigid part is statically indeterminate) under two
conditions: the contact forces' components along each finger's closing direction add up
to the grip force of both fingers (the gear lets the two fingers share it; at the end
stop the fingers may press less), and no single contact pushes with more than that
whole grip force (a part jammed between walls parallel to the closing direction would
otherwise be held by unbounded internal forces that a rigid model cannot size).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import nnls

from gripopt.common.friction import contact_wrenches

N_EDGES = 16
"""Tangential edges of each contact's linearised friction cone."""

FIT_TOLERANCE = 1.0e-9
"""Residual, in units of the grip force, below which the contact forces fit the load."""


def can_hold(
    points: np.ndarray,
    normals: np.ndarray,
    fingers: np.ndarray,
    closing: np.ndarray,
    friction: float,
    torsional_friction: float,
    squeeze: float,
    wrench: np.ndarray,
    *,
    at_end_stop: bool = False,
    n_edges: int = N_EDGES,
) -> bool:
    """Whether contact forces within friction exist that apply ``wrench`` to the part.

    Parameters
    ----------
    points : (k, 3) float, m
        Contact points relative to the part's centre of mass.
    normals : (k, 3) float
        Unit contact normals pointing into the part (the way a normal force pushes it).
    fingers : (k,) int
        The finger (0 or 1) of each contact.
    closing : (2, 3) float
        Unit direction in which each finger pushes.
    friction : float
        Coulomb coefficient.
    torsional_friction : float, m
        Largest torque about a contact's normal per newton of its normal force.
    squeeze : float, N
        The grip force of both fingers together.
    wrench : (6,) float, N and N m
        Force and torque (about the centre of mass) the contacts must apply.
    at_end_stop : bool
        The fingers rest on their end stop, which takes part of the grip force.

    Returns
    -------
    bool
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    normals = np.asarray(normals, dtype=float).reshape(-1, 3)
    if not len(points) or squeeze <= 0:
        return False
    fingers = np.asarray(fingers, dtype=int)
    force_demand = np.asarray(wrench[:3], dtype=float)
    length = max(float(np.abs(points).max()), 1e-3)  # torque rows in N, like the force rows
    n_contacts = len(points)
    # Generators (columns): each cone's edges, the first along the load's tangential part,
    # contact by contact, then (soft fingers) each contact's two torsions.
    generators = contact_wrenches(
        points,
        normals,
        friction,
        length,
        n_edges,
        torsional_friction,
        _tangents(normals, force_demand),
    )
    n_columns = len(generators)
    per_cone = 1 if friction == 0 else n_edges
    contact_of = np.repeat(np.arange(n_contacts), per_cone)
    if torsional_friction > 0:
        contact_of = np.concatenate([contact_of, np.arange(n_contacts), np.arange(n_contacts)])
    # The columns' weights are the generators' normal-force shares: a contact's normal
    # force is the sum of its weights. Rows: the wrench, the fingers' squeeze, then each
    # contact's cap. Each inequality gets a slack variable, and the system has a solution
    # with every weight and slack >= 0 when non-negative least squares fits it exactly (a
    # linear programme's set-up costs ten times more at these sizes). At the end stop
    # the squeeze row is an inequality too.
    n_slack = n_contacts + int(at_end_stop)
    system = np.zeros((7 + n_contacts, n_columns + n_slack))
    system[0:6, :n_columns] = generators.T
    closing = np.asarray(closing, dtype=float)[fingers[contact_of]]
    system[6, :n_columns] = np.einsum("ck,ck->c", generators[:, :3], closing)
    caps = 7 + np.arange(n_contacts)
    system[caps[contact_of], np.arange(n_columns)] = 1.0
    system[caps, n_columns + np.arange(n_contacts)] = 1.0
    if at_end_stop:
        system[6, -1] = 1.0
    target = np.empty(7 + n_contacts)
    target[0:3] = force_demand
    target[3:6] = np.asarray(wrench[3:], dtype=float) / length
    target[6:] = squeeze
    target /= squeeze  # unit grip force: the fit's tolerance is absolute
    _, residual = nnls(system, target, maxiter=50 * system.shape[1])
    return bool(residual <= FIT_TOLERANCE)


def _tangents(normals: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Unit tangents along ``force``'s tangential part at each normal, or any tangent
    where it has none."""
    tangential = force[None, :] - (normals @ force)[:, None] * normals
    size = np.sqrt(np.einsum("ij,ij->i", tangential, tangential))
    flat = size <= 1e-9 * max(float(np.sqrt(force @ force)), 1e-12)
    if flat.any():  # the load is normal to these contacts: any tangent will do
        helper = np.eye(3)[np.argmin(np.abs(normals[flat]), axis=1)]
        tangential[flat] = np.cross(normals[flat], helper)
        size[flat] = np.sqrt(np.einsum("ij,ij->i", tangential[flat], tangential[flat]))
    return tangential / size[:, None]
