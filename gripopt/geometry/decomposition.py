"""The child process of a CoACD decomposition (`gripopt.geometry.part.convex_pieces`).

CoACD can abort the process it runs in (a C++ ``std::logic_error``, "unexpected code path
was hit", on some meshes), so it runs here, in a process of its own, and its parent
turns a death into a :class:`~gripopt.geometry.mesh.GeometryError`. This module imports
only numpy and CoACD: the child starts in a fraction of a second.

    python -m gripopt.geometry.decomposition FUNCTION SOURCE TARGET

reads the mesh from ``SOURCE`` (npz: vertices, faces, max_pieces, threshold), calls
``FUNCTION`` (``module:name``, by default :func:`run_coacd`) and writes the pieces to
``TARGET`` (npz: count, piece0, piece1, ...).
"""

from __future__ import annotations

import importlib
import sys

import numpy as np


def run_coacd(
    vertices: np.ndarray, faces: np.ndarray, max_pieces: int, threshold: float
) -> list[np.ndarray]:
    """CoACD's convex pieces (vertices) of a mesh; ``max_pieces`` -1: no limit."""
    import coacd

    coacd.set_log_level("error")
    parts = coacd.run_coacd(
        coacd.Mesh(np.asarray(vertices, float), np.asarray(faces, np.int64)),
        threshold=threshold,
        max_convex_hull=max_pieces,
        seed=0,
    )
    return [np.asarray(v, float) for v, _ in parts]


def main(argv: list[str]) -> int:
    function, source, target = argv
    module, _, name = function.partition(":")
    decompose = getattr(importlib.import_module(module), name)
    with np.load(source) as data:
        pieces = decompose(
            data["vertices"], data["faces"], int(data["max_pieces"]), float(data["threshold"])
        )
    np.savez(target, count=len(pieces), **{f"piece{i}": p for i, p in enumerate(pieces)})
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
