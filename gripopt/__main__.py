"""``python -m gripopt ...``: the ``gripopt`` command, for a Python without the console
script on its path (a subprocess of this interpreter, a fresh virtual environment)."""

import sys

from gripopt.cli import main

sys.exit(main(sys.argv[1:]))
