"""Mesh files in and out: STL, OBJ and PLY read as one mesh in metres, the part a URDF
describes, the unit mix-up a part's size gives away, and STL files written atomically.

As trimesh keeps its readers and writers in ``trimesh.exchange``: what a file holds and
how it is turned into a mesh (or a mesh into a file) is one concern, apart from what is
done with the mesh. A mesh read here may still be open; :mod:`gripopt.geometry.repair`
makes it a solid. Every file is checked first by ``common.files`` (its kind and size).
This module imports nothing of gripopt but :mod:`gripopt.common`: the task's mesh
loading (``task/meshes.py``) reads meshes through it (docs/decisions.md).
"""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from gripopt.common.files import (
    MAX_MESH_BYTES,
    input_file_problem,
    read_text_file,
    write_bytes_atomic,
)

__all__ = [
    "load_mesh",
    "urdf_geometry",
    "write_stl_atomic",
]


#: Plausible extent of a part or finger after scaling, m (docs/concepts.md): outside it the
#: units were most likely mixed up (an STL in mm read as m, or the reverse).
PLAUSIBLE_EXTENT = (1e-3, 1.0)


def load_mesh(
    path: str | os.PathLike,
    scale: float = 1.0,
    *,
    extent_range: tuple[float, float] | None = PLAUSIBLE_EXTENT,
) -> trimesh.Trimesh:
    """Load an STL, OBJ or PLY file as one triangle mesh in metres.

    Parameters
    ----------
    path : str or path-like
        Mesh file; the format is taken from the suffix.
    scale : float
        Factor from file units to metres (``0.001`` for a file in mm).
    extent_range : (float, float) or None, m
        Accepted range of the largest bounding-box side after scaling; ``None`` skips
        the check.

    Returns
    -------
    mesh : trimesh.Trimesh
        All geometry of the file concatenated into a single mesh (scenes are flattened
        with their transforms), scaled to metres.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ValueError
        If the path is not a regular file (a directory, a FIFO) or larger than
        ``MAX_MESH_BYTES``, the file cannot be read or holds no triangles, ``scale``
        is not positive, or the extent is outside ``extent_range`` (the message names
        the likely unit mix-up).
    """
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file '{path}' does not exist")
    problem = input_file_problem(path, MAX_MESH_BYTES)
    if problem:
        raise ValueError(f"mesh file '{path}' {problem}")
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"The 'scale' parameter of load_mesh must be > 0. Got {scale!r} instead.")
    try:
        mesh = trimesh.load(path, force="mesh")
    except Exception as error:  # trimesh's readers raise many types for a damaged file
        raise ValueError(f"cannot read mesh file '{path}': {error}") from None
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ValueError(f"mesh file '{path}' contains no triangles")
    mesh = mesh.copy()
    mesh.apply_scale(scale)
    if extent_range is not None:
        extent = float(np.max(mesh.extents))
        low, high = extent_range
        if not low <= extent <= high:
            raise ValueError(
                f"mesh '{path}' is {extent:.3g} m across after scaling by {scale:g}, outside "
                f"{low:g} … {high:g} m: {unit_mixup_hint(extent, scale)}"
            )
    return mesh


def _urdf_numbers(element, attribute: str, count: int, path: Path, default=None) -> list:
    """``count`` numbers from an attribute of a URDF element, or a ValueError naming it."""
    text = element.get(attribute, default)
    try:
        values = [float(v) for v in text.split()]
    except (AttributeError, ValueError):
        values = []
    if len(values) != count or not all(math.isfinite(v) for v in values):
        shown = "missing" if text is None else repr(text[:60])
        raise ValueError(
            f"URDF '{path}': <{element.tag} {attribute}=...> must be {count} number(s) (m, "
            f"rad); it is {shown}"
        )
    return values


def _read_urdf(path: Path) -> ElementTree.Element:
    """Parse a URDF, refusing what an XML parser should not be trusted with."""
    text = read_text_file(path, "URDF")
    # A URDF has no use for a DTD; refusing it rules out entity expansion ("billion
    # laughs") and external entities whatever the XML library does with them.
    if "<!DOCTYPE" in text or "<!ENTITY" in text:
        raise ValueError(
            f"URDF '{path}' declares a DTD or entities (<!DOCTYPE, <!ENTITY), which gripopt "
            "does not read; remove them"
        )
    try:
        return ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise ValueError(f"URDF '{path}' is not well-formed XML: {error}") from None


def urdf_geometry(path: str | os.PathLike) -> tuple[trimesh.Trimesh, str]:
    """The part a URDF describes: its first collision geometry (its first visual one if it
    has none) in the link frame, m, and where it came from (the mesh file, or the URDF and
    the primitive).

    A ``<mesh>`` is resolved relative to the URDF (``package://`` stripped) with its
    ``scale``; a ``<box>``, ``<cylinder>`` or ``<sphere>`` is meshed; the element's
    ``<origin>`` is applied.

    Raises
    ------
    ValueError
        A URDF that cannot be read, or whose geometry is missing or unreadable; the
        message names the file.
    """
    path = Path(path)
    root = _read_urdf(path)
    for tag in ("collision", "visual"):
        for element in root.iter(tag):
            geometry = element.find("geometry")
            if geometry is None or len(geometry) == 0:
                continue
            shape = geometry[0]
            origin = element.find("origin")
            pose = np.eye(4)
            if origin is not None:
                pose[:3, :3] = Rotation.from_euler(
                    "xyz", _urdf_numbers(origin, "rpy", 3, path, "0 0 0")
                ).as_matrix()
                pose[:3, 3] = _urdf_numbers(origin, "xyz", 3, path, "0 0 0")
            if shape.tag == "mesh":
                filename = shape.get("filename", "")
                filename = filename.split("://", 1)[-1] if "://" in filename else filename
                if not filename.strip():
                    raise ValueError(f"URDF '{path}': <mesh> has no filename")
                mesh_path = (path.parent / filename).resolve()
                problem = input_file_problem(mesh_path, MAX_MESH_BYTES)
                if problem:
                    raise ValueError(f"URDF '{path}': mesh file '{mesh_path}' {problem}")
                # one number scales uniformly, three per axis
                count = 1 if len(shape.get("scale", "1 1 1").split()) == 1 else 3
                scale = np.array(_urdf_numbers(shape, "scale", count, path, "1 1 1"))
                mesh = load_mesh(mesh_path, 1.0, extent_range=None)
                mesh.apply_transform(np.diag([*np.broadcast_to(scale, 3), 1.0]))
                source = str(mesh_path)
            elif shape.tag == "box":
                mesh = trimesh.creation.box(_urdf_numbers(shape, "size", 3, path))
                source = f"{path} <box>"
            elif shape.tag == "cylinder":
                (radius,) = _urdf_numbers(shape, "radius", 1, path)
                (length,) = _urdf_numbers(shape, "length", 1, path)
                mesh = trimesh.creation.cylinder(radius=radius, height=length, sections=64)
                source = f"{path} <cylinder>"
            elif shape.tag == "sphere":
                (radius,) = _urdf_numbers(shape, "radius", 1, path)
                mesh = trimesh.creation.icosphere(4, radius=radius)
                source = f"{path} <sphere>"
            else:
                continue
            mesh.apply_transform(pose)
            return mesh, source
    raise ValueError(f"URDF '{path}' has no collision or visual geometry gripopt can read")


def unit_mixup_hint(extent: float, scale: float) -> str:
    """The likely unit mix-up of a mesh ``extent`` m across after scaling by ``scale``.

    One hint for task files and ``gripopt plan``: a file in metres read as millimetres
    comes out 1000 times too small, a file in millimetres read as metres 1000 times too
    large.
    """
    if extent < 1.0e-3:
        if scale == 1e-3:
            return "is the file in m but declared as mm? (units: m)"
        return "is the part really smaller than 1 mm?"
    if scale == 1.0:
        return "is the file in mm but declared (or taken by default) as m? (units: mm)"
    return "is the part really larger than 1 m?"


#: STL files carry no unit; the numbers written per metre for each unit gripopt writes.
#: Slicers (PrusaSlicer, Cura, Bambu Studio) read STL numbers as millimetres.
STL_UNITS = {"mm": 1e3, "m": 1.0}


def write_stl_atomic(mesh: trimesh.Trimesh, path: str | os.PathLike, units: str = "m") -> Path:
    """Write a binary STL so that readers never see a half-written file.

    The mesh goes to a temporary file in the target directory, which then replaces
    ``path`` with ``os.replace`` (atomic on one file system).

    Parameters
    ----------
    mesh : trimesh.Trimesh
        Mesh in metres.
    path : str or path-like
        Target file; missing directories are created.
    units : {"mm", "m"}
        The unit of the numbers in the file (STL stores none): "mm" for printing.

    Returns
    -------
    path : pathlib.Path
    """
    if units not in STL_UNITS:
        raise ValueError(f"units must be one of {', '.join(STL_UNITS)}; got {units!r}")
    if STL_UNITS[units] != 1.0:
        mesh = mesh.copy()
        mesh.apply_scale(STL_UNITS[units])
    return write_bytes_atomic(path, trimesh.exchange.stl.export_stl(mesh))
