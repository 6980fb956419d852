"""The architecture's rules (docs/decisions.md, the house style), checked on the source."""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "gripopt"

# Higher layers may import lower ones, never the reverse (docs/decisions.md).
LAYERS = [
    {"cli", "__main__"},  # python -m gripopt runs the command line
    {"jobs"},
    {"report", "camera"},
    {"evidence"},
    {"search"},
    {"evaluation"},
    {"sim", "part_shaped", "planning"},
    {"geometry"},
    {"task"},
    {"common"},
]


# The one documented exception (docs/decisions.md): the task's mesh loading
# (task/meshes.py, that module only) reads, repairs and checks meshes through the leaf
# modules that hold the mesh reading, the repair and the primitive fit, which import
# nothing above the bottom layer.
LEAF_EXCEPTIONS = {
    ("task.meshes", "gripopt.geometry.exchange"),
    ("task.meshes", "gripopt.geometry.repair"),
    ("task.meshes", "gripopt.geometry.part"),
}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
    return names


def _modules():
    for path in sorted(PACKAGE.rglob("*.py")):
        yield path.relative_to(PACKAGE).with_suffix("").parts, path


def _layer(top: str) -> int:
    return next(i for i, layer in enumerate(LAYERS) if top in layer)


def test_engines_only_in_sim_matplotlib_only_in_report_cv2_only_in_camera():
    for parts, path in _modules():
        imported = {name.split(".")[0] for name in _imports(path)}
        if parts[0] != "sim":
            assert not {"pybullet", "mujoco"} & imported, path
        if parts[0] != "report":
            assert "matplotlib" not in imported, path
        if parts[0] != "camera":
            assert "cv2" not in imported, path


def test_nothing_is_pickled():
    for _, path in _modules():
        assert not {"pickle", "cloudpickle", "dill"} & _imports(path), path


def test_print_only_in_the_cli():
    for parts, path in _modules():
        if parts[0] == "cli":
            continue
        calls = [
            n
            for n in ast.walk(ast.parse(path.read_text()))
            if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "print"
        ]
        assert calls == [], path


def test_imports_point_downward():
    for parts, path in _modules():
        if parts[0] == "__init__":
            continue
        own = _layer(parts[0])
        module = ".".join(parts)
        for name in _imports(path):
            if not name.startswith("gripopt."):
                continue
            top = name.split(".")[1]
            if top == parts[0] or (module, name) in LEAF_EXCEPTIONS:
                continue
            assert _layer(top) >= own, f"{path.name} imports {name}: an upward import"


#: What the command line may import from gripopt: the CLI and the jobs; from anywhere
#: else only exception classes (to map them to exit code 2).
CLI_IMPORTS = ("gripopt.cli", "gripopt.jobs")

#: Calls that write files: the CLI leaves every one of them to the jobs.
FILE_WRITES = {"open", "write_text", "write_bytes", "mkdir", "savefig", "mkstemp"}


def test_the_cli_only_parses_calls_jobs_and_prints():
    for parts, path in _modules():
        if parts[0] != "cli":
            continue
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("gripopt"):
                        assert alias.name.startswith(CLI_IMPORTS), (path.name, alias.name)
            elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("gripopt"):
                if node.module.startswith(CLI_IMPORTS):
                    continue
                names = [alias.name for alias in node.names]
                assert all(name.endswith("Error") for name in names), (path.name, node.module)
            elif isinstance(node, ast.Call):
                name = getattr(node.func, "id", None) or getattr(node.func, "attr", None)
                assert name not in FILE_WRITES, f"{path.name} calls {name}: a file write"
                assert not (name or "").endswith("_atomic"), f"{path.name} calls {name}"


def test_the_leaf_exceptions_are_leaves():
    for importer, module in LEAF_EXCEPTIONS:
        path = PACKAGE.joinpath(*module.split(".")[1:]).with_suffix(".py")
        inner = {n for n in _imports(path) if n.startswith("gripopt.")}
        assert {n.split(".")[1] for n in inner} <= LAYERS[-1], (path, inner)
        # and each exception is still needed: its module imports it
        assert module in _imports(PACKAGE.joinpath(*importer.split(".")).with_suffix(".py"))


def _ruff(*arguments: str):
    import subprocess
    import sys

    root = PACKAGE.parent
    return subprocess.run(
        [sys.executable, "-m", "ruff", *arguments, "--quiet", str(root)],
        capture_output=True,
        text=True,
        cwd=root,
        check=False,
    )


def test_ruff_is_clean():
    result = _ruff("check")
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_format_leaves_every_file_as_it_is():
    # One layout for every file: the formatter's, checked like the lint rules.
    result = _ruff("format", "--check")
    assert result.returncode == 0, result.stdout + result.stderr


def test_a_worker_does_not_import_what_only_the_coordinator_uses():
    # A worker unpickles its task from the evaluation layer; these imports are the
    # slowest of a worker's start and it never draws a trial set or a figure.
    import subprocess
    import sys

    code = (
        "import sys, gripopt.evaluation.evaluator, gripopt.evaluation.fingers; "
        "print(sorted({'scipy.stats', 'matplotlib'} & set(sys.modules)))"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert result.stdout.strip() == "[]", result.stdout


def test_every_error_class_is_a_gripopt_error_and_exported():
    """A library user can ``except gripopt.GripoptError`` (or any one error by its
    exported name); the CLI turns every GripoptError into one message and exit 2."""
    import importlib

    import gripopt

    found = {}
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        module = ".".join(("gripopt", *path.relative_to(PACKAGE).with_suffix("").parts))
        module = module.removesuffix(".__init__")
        for node in tree.body:
            if isinstance(node, ast.ClassDef) and node.name.endswith("Error"):
                found[node.name] = module
    assert len(found) >= 14
    for name, module in found.items():
        error = getattr(importlib.import_module(module), name)
        assert issubclass(error, gripopt.GripoptError), name
        assert getattr(gripopt, name) is error, f"gripopt.{name} is not exported"
