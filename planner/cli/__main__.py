"""``python -m planner.cli``: the same as ``uvms-plan``."""

import sys

from planner.cli import main

sys.exit(main())
