"""The SMS envelope (SMS paper §3.1, docs/concepts.md, stage 1): the worst-case mesh, the
union of the nominal part and its end-of-life variants, swept over the pose transforms
within the uncertainty bounds.

Everything is in SI units and in the TCP frame of docs/concepts.md. One decision where the
paper is silent: the factorial pose set gets the identity pose added (the nominal
placement is one of the poses the envelope must hold; the union of the corner poses
does not contain it).
"""

from __future__ import annotations

from collections.abc import Sequence

import manifold3d
import numpy as np
import trimesh

from gripopt.common.perturb import perturbations
from gripopt.common.poses import matrix_from_delta
from gripopt.geometry.mesh import from_manifold
from gripopt.part_shaped.sms_error import SMSError, checked, checked_solid

__all__ = [
    "check_variants_overlap",
    "pose_transforms",
    "sms_envelope",
    "worst_case_mesh",
]


MIN_OVERLAP_FRACTION = 0.5
"""A variant must share at least this fraction of the smaller volume with the nominal."""


def worst_case_mesh(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Union of the nominal part and its variants (SMS paper §3.1, docs/concepts.md).

    Parameters
    ----------
    meshes : sequence of trimesh.Trimesh, m
        The nominal part first, then its variants, all closed and already in the
        TCP/grasp frame (see :func:`check_variants_overlap`).

    Returns
    -------
    worst_case : trimesh.Trimesh, m
        The overlay of all realisations: every point that is material in any of them.

    Raises
    ------
    SMSError
        If ``meshes`` is empty, a mesh is not a closed 2-manifold, or the union fails.
    """
    if len(meshes) == 0:
        raise SMSError("worst_case_mesh needs at least the nominal part, got no meshes")
    solids = [
        checked_solid(mesh, f"worst-case mesh: conversion of mesh {i}")
        for i, mesh in enumerate(meshes)
    ]
    union = manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add)
    return from_manifold(checked(union, "worst-case mesh: union of nominal and variants"))


def check_variants_overlap(
    nominal: trimesh.Trimesh,
    variants: Sequence[trimesh.Trimesh],
    min_fraction: float = MIN_OVERLAP_FRACTION,
) -> None:
    """Raise if a variant does not overlap the nominal part: it is then in another frame.

    A worn or damaged variant differs from the nominal part locally, so the two share
    most of their volume; a variant that shares less than ``min_fraction`` of the smaller
    volume was almost certainly exported in a different frame or unit.

    Parameters
    ----------
    nominal : trimesh.Trimesh, m
    variants : sequence of trimesh.Trimesh, m
        Numbered from 1 in messages, as in the trial sets (0 = the nominal part).
    min_fraction : float
        Least intersection volume / min(volume of nominal, volume of variant).

    Raises
    ------
    SMSError
        Naming the first variant that fails, with its overlap fraction.
    """
    nominal_solid = checked_solid(nominal, "variant overlap: conversion of the nominal part")
    nominal_volume = nominal_solid.volume()
    for i, variant in enumerate(variants, start=1):
        solid = checked_solid(variant, f"variant overlap: conversion of variant {i}")
        common = checked(nominal_solid ^ solid, f"variant overlap: intersection with variant {i}")
        smaller = min(nominal_volume, solid.volume())
        fraction = common.volume() / smaller if smaller > 0 else 0.0
        if fraction < min_fraction:
            raise SMSError(
                f"variant {i} shares only {100 * fraction:.0f} % of its volume with the nominal "
                f"part (at least {100 * min_fraction:.0f} % expected): it is probably in a "
                "different frame or unit — export every variant in the nominal part's frame"
            )


def pose_transforms(
    bounds: np.ndarray, mode: str = "factorial", sweep_points: int = 11
) -> np.ndarray:
    """Pose transforms of the SMS envelope within the bounds (SMS paper §3.1, §4.3).

    The translations along x (closing direction: the compliant insert absorbs them) and
    z (approach: no change of the contact section) are left out, as in the paper; their
    bounds are ignored. The identity is always included — the factorial corners alone do
    not contain the nominal placement.

    Parameters
    ----------
    bounds : (6,) float
        Half-ranges of δ = (x, y, z, Rx, Ry, Rz), m and rad.
    mode : {"factorial", "sweep"}
        ``factorial``: every ±bound combination of the remaining axes (the paper's 2^4 =
        16 poses for y, Rx, Ry, Rz); ``sweep``: one axis at a time over ``sweep_points``
        values in [-bound, bound].
    sweep_points : int
        Values per axis for ``sweep``.

    Returns
    -------
    transforms : (k, 4, 4) float
        Homogeneous transforms (XYZ fixed-axis rotations,
        :func:`~gripopt.common.poses.matrix_from_delta`), the identity first, no duplicates.
    """
    bounds = np.array(bounds, dtype=float)
    if bounds.shape != (6,) or not np.all(np.isfinite(bounds)) or np.any(bounds < 0):
        raise SMSError(f"pose_transforms needs 6 finite bounds >= 0, got {bounds!r}")
    if mode not in ("factorial", "sweep"):
        raise SMSError(
            "The 'mode' parameter of pose_transforms must be 'factorial' or 'sweep'. "
            f"Got {mode!r} instead."
        )
    bounds[[0, 2]] = 0.0
    # The rng is unused by the deterministic generators.
    deltas = perturbations(mode, bounds, "uniform", 0, None, sweep_points)
    deltas = np.unique(np.vstack([np.zeros((1, 6)), deltas]), axis=0)
    # np.unique sorts; put the identity first again for readers of the pose list.
    deltas = deltas[np.argsort(np.any(deltas != 0, axis=1), kind="stable")]
    return np.stack([matrix_from_delta(delta) for delta in deltas])


def sms_envelope(worst_case: trimesh.Trimesh, transforms: np.ndarray) -> trimesh.Trimesh:
    """The SMS envelope: union of the worst-case mesh in every pose (SMS paper §3.1, Fig. 2b).

    Parameters
    ----------
    worst_case : trimesh.Trimesh, m
        From :func:`worst_case_mesh`, TCP frame.
    transforms : (k, 4, 4) float
        From :func:`pose_transforms`; applied to the part in the TCP frame.

    Returns
    -------
    envelope : trimesh.Trimesh, m
        Contains every posed copy (a conservative bound of the admissible surfaces at
        the sampled poses; between samples it is an approximation, as in the paper).

    Raises
    ------
    SMSError
        If the mesh is not a closed 2-manifold or the union fails.
    """
    transforms = np.asarray(transforms, dtype=float)
    if transforms.ndim != 3 or transforms.shape[1:] != (4, 4) or len(transforms) == 0:
        raise SMSError(f"sms_envelope needs (k, 4, 4) transforms, got shape {transforms.shape}")
    solid = checked_solid(worst_case, "SMS envelope: conversion of the worst-case mesh")
    posed = [
        checked(solid.transform(np.ascontiguousarray(matrix[:3, :4])), f"SMS envelope: pose {i}")
        for i, matrix in enumerate(transforms)
    ]
    union = manifold3d.Manifold.batch_boolean(posed, manifold3d.OpType.Add)
    return from_manifold(checked(union, "SMS envelope: union of the posed copies"))
