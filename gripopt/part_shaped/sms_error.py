"""The error of an SMS step and the checked manifold3d steps that raise it.

Every SMS computation (the envelope, the contact patches, the sizing, the (B, t) grid)
checks manifold3d's ``status()`` after each boolean: a failed step raises
:class:`SMSError` naming it, never a silent bad mesh.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import manifold3d
import trimesh

from gripopt.common.errors import GripoptError
from gripopt.geometry.mesh import to_manifold

if TYPE_CHECKING:
    from gripopt.part_shaped.stage1 import FeasibilityGrid

__all__ = ["SMSError", "checked", "checked_solid"]


class SMSError(GripoptError, ValueError):
    """An SMS step failed: a boolean, an input in the wrong frame, an empty feasible set.

    ``grid`` holds the evaluated :class:`FeasibilityGrid` when the feasible set was empty
    (so the feasibility map can still be written), else ``None``.
    """

    def __init__(self, message: str, grid: FeasibilityGrid | None = None):
        super().__init__(message)
        self.grid = grid


def checked(solid: manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    """``solid``, or the :class:`SMSError` naming ``step`` if manifold3d failed on it."""
    status = solid.status()
    if status != manifold3d.Error.NoError:
        raise SMSError(f"SMS step '{step}' failed in manifold3d: {status.name}")
    return solid


def checked_solid(mesh: trimesh.Trimesh | manifold3d.Manifold, step: str) -> manifold3d.Manifold:
    """``mesh`` as a checked manifold3d solid; an open mesh is the :class:`SMSError`."""
    if isinstance(mesh, manifold3d.Manifold):
        return checked(mesh, step)
    try:
        return to_manifold(mesh, step)
    except RuntimeError as error:
        raise SMSError(
            f"SMS step '{step}': the mesh is not a closed 2-manifold ({error})"
        ) from None
