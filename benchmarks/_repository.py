"""Where the measurement scripts find the repository (its root and its task files), and
their shared ``--set`` option of task overrides.

The scripts import it by name (``from _repository import task_file``): run as
``python benchmarks/X.py`` their folder is the first entry of ``sys.path``, and the
suite's loader (``tests/conftest.py::load_benchmark``) puts it there too.
"""

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def task_file(text: str) -> Path:
    """The task file as given, or the repository's (``tasks/...``) when the working
    directory has none of that name: the docs' commands run from anywhere."""
    path = Path(text)
    return path if path.exists() or path.is_absolute() else ROOT / path


def add_task_overrides(parser, help: str = "task override (repeatable)") -> None:
    """The scripts' ``--set FIELD=VALUE`` option (repeatable), read as ``overrides``."""
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="FIELD=VALUE", help=help
    )
