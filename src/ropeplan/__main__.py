"""``python -m ropeplan`` is the ``ropeplan`` command."""

import sys

try:
    from ropeplan.cli import main
except KeyboardInterrupt:  # Ctrl-C while the command is still starting
    sys.exit(130)

sys.exit(main())
