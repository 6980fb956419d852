"""``python -m gripopt.cli``: the same as the ``gripopt`` command."""

import sys

from gripopt.cli import main

sys.exit(main())
