"""``python -m socnav`` is the ``socnav`` command."""

from socnav.cli import main

raise SystemExit(main())
