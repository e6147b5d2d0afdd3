"""``python -m ropeplan`` is the ``ropeplan`` command."""

import sys

from ropeplan.cli import main

sys.exit(main())
