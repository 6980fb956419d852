"""A user's part file read as a solid in metres: a mesh file (STL, OBJ, PLY) or a URDF's
part, scaled, checked for a plausible size and repaired (what ``gripopt plan`` plans on).

The reading is :mod:`gripopt.geometry.exchange`'s, the repair :mod:`gripopt.geometry.repair`'s
(the same the task's part loading uses); this module only puts them in order for a file
given without a task.
"""

from __future__ import annotations

import os
from pathlib import Path

import trimesh

from gripopt.geometry.exchange import PLAUSIBLE_EXTENT, load_mesh, urdf_geometry
from gripopt.geometry.repair import repair_solid

__all__ = ["load_part"]


def load_part(
    path: str | os.PathLike, *, units: str | None = None, scale: float | None = None
) -> trimesh.Trimesh:
    """Load a part for grasp planning: a mesh file or a URDF, as a solid in metres.

    Parameters
    ----------
    path : str or path-like
        STL, OBJ or PLY file; or a URDF, of which the first ``<collision>`` geometry is
        used (a mesh — resolved relative to the URDF, ``package://`` stripped, its
        ``scale`` applied — or a box, cylinder or sphere), with its ``<origin>``, so the
        part is in the link frame. A link without collision geometry gives its first
        visual mesh.
    units : {"mm", "m"} or None
        Units of a mesh file. Default: metres (``scale`` 1).
    scale : float or None
        Explicit factor to metres instead of ``units``; for a URDF, an extra factor.

    Returns
    -------
    mesh : trimesh.Trimesh
        Watertight, consistently wound, positive volume. An open mesh is repaired (holes
        capped, normals fixed) or, failing that, replaced by its convex hull when the
        hull's volume is within
        ``geometry.repair.HULL_TOLERANCE`` of the mesh's.

    Raises
    ------
    ValueError
        Conflicting or unknown units, an implausible size (docs/concepts.md: likely a unit
        mix-up), or a mesh that cannot be repaired; the message names the file.
    """
    path = Path(path)
    if units is not None and scale is not None:
        raise ValueError(f"load_part('{path}'): give 'units' or 'scale', not both")
    if units is not None:
        factors = {"mm": 1e-3, "m": 1.0}
        if units not in factors:
            raise ValueError(
                f"The 'units' parameter of load_part must be 'mm' or 'm'. Got {units!r} instead."
            )
        scale = factors[units]
    scale = 1.0 if scale is None else float(scale)
    if path.suffix.lower() == ".urdf":
        if not path.is_file():
            raise FileNotFoundError(f"URDF file '{path}' does not exist")
        mesh, source = urdf_geometry(path)
        mesh.apply_scale(scale)
        extent = float(mesh.extents.max())
        low, high = PLAUSIBLE_EXTENT
        if not low <= extent <= high:
            raise ValueError(
                f"part '{source}' from URDF '{path}' is {extent:.3g} m across, outside "
                f"[{low:g}, {high:g}] m: check the URDF's mesh scale"
            )
    else:
        mesh = load_mesh(path, scale)
        source = str(path)
    return repair_solid(mesh, source).mesh
