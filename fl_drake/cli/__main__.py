"""Run ``python -m fl_drake.cli``."""

import sys

from fl_drake.cli import main

sys.exit(main())
