"""``python -m pidga.cli``."""

import sys

from . import main

sys.exit(main())
