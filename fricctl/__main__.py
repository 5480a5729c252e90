"""``python -m fricctl`` = the ``fricctl`` command."""

import sys

from fricctl.cli import main

sys.exit(main())
