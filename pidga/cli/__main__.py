"""``python -m pidga.cli``."""

import sys

from pidga.cli import main

sys.exit(main())
