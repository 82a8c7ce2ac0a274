"""``python -m uuvplan``: the command line (:func:`uuvplan.cli.main`)."""

from uuvplan.cli import main

raise SystemExit(main())
