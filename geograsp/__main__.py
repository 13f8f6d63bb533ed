"""``python -m geograsp ...``: the same command line as ``geograsp ...``."""

import sys

from geograsp.pipeline.cli import main

sys.exit(main())
