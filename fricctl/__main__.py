"""``python -m fricctl`` = the ``fricctl`` command."""

from fricctl.cli import console

console()
