"""``python -m uuvplan``: the command line (:func:`uuvplan.cli.main`).

It exits the normal way (not :func:`uuvplan.cli.console_main`'s quick exit): it may run
under another program, ``python -m cProfile -m uuvplan`` or ``runpy``, that still has
work after it.
"""

from uuvplan.cli import main

raise SystemExit(main())
