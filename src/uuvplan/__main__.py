"""``python -m uuvplan``: the command line (:func:`uuvplan.cli.console_main`)."""

from uuvplan.cli import console_main

console_main()
