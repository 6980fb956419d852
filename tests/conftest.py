"""Shared fixtures: writable copies of the bundled magnet task."""

import copy
import os
import shutil
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
MAGNET = ROOT / "tasks" / "magnet.yaml"

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture(scope="session", autouse=True)
def _outside_the_checkout(tmp_path_factory):
    """Every test runs in a directory of its session's own, not in the checkout: a task's
    relative output root (``results``) is then never the user's, whose runs (the
    README's first command) would change what the commands print. Tests name the
    repository's files by absolute paths (``ROOT``)."""
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path_factory.mktemp("cwd"))
        yield


@pytest.fixture
def magnet_document():
    """The magnet task as a dict (a fresh copy per test)."""
    return copy.deepcopy(yaml.safe_load(MAGNET.read_text()))


@pytest.fixture
def write_task(tmp_path):
    """Write a task document next to a copy of the magnet mesh; returns its path."""
    (tmp_path / "meshes").mkdir(exist_ok=True)
    shutil.copy(ROOT / "tasks" / "meshes" / "magnet.stl", tmp_path / "meshes" / "magnet.stl")

    def write(document: dict, name: str = "task.yaml") -> Path:
        path = tmp_path / name
        path.write_text(yaml.safe_dump(document, sort_keys=False))
        return path

    return write


def load_benchmark(name: str, monkeypatch):
    """The measurement script ``benchmarks/<name>.py`` as a module (benchmarks/ is no
    package: it is imported by its path)."""
    import importlib.util
    import sys

    # as when a script is run: its folder first on the path (benchmarks/_repository.py)
    monkeypatch.syspath_prepend(str(ROOT / "benchmarks"))
    spec = importlib.util.spec_from_file_location(name, ROOT / "benchmarks" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    # dataclasses and pickling look the module up in sys.modules while it is executed
    monkeypatch.setitem(sys.modules, spec.name, module)
    spec.loader.exec_module(module)
    return module
