"""``python -m hopper.figures FILE [FILE ...] --out DIR``: see :func:`hopper.figures.main`."""

import sys

from .cli import main

sys.exit(main())
