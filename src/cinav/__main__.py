"""``python -m cinav``: the same as the ``cinav`` command."""

from cinav.cli import main

raise SystemExit(main())
