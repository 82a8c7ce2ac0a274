"""Imported by the experiment pool's forkserver at its start: die with the parent process.

See :func:`uuvplan.experiments.workers.forkserver_dies_with_parent`.  Importing this
module anywhere else asks the kernel to kill the importing process when its parent dies,
so nothing but the forkserver preload should import it.
"""

from __future__ import annotations

import multiprocessing

from uuvplan.experiments.workers import die_with_parent

# Only in the forkserver process itself (its preload runs in the server's main), never in
# a process that merely imports the package.
if multiprocessing.current_process().name == "MainProcess" and multiprocessing.parent_process() is None:
    import sys

    if "multiprocessing.forkserver" in sys.modules and sys.argv[:1] == ["-c"]:
        die_with_parent()
