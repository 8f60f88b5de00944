"""``python -m drivengas``: the same as the ``drivengas`` command."""

from drivengas.cli import main

main()
