"""``python -m fricctl`` = the ``fricctl`` command."""

import sys

from .cli import main

sys.exit(main())
