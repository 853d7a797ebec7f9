"""`python -m m2v2 ...`: see m2v2.cli."""

import sys

from m2v2.cli import main

sys.exit(main())
