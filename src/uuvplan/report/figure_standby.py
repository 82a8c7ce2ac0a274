"""Figure drawers started before the flight, waiting for its trace.

``uuvplan mission`` spends about a second after the flight on its figures, half of it
importing matplotlib.  A flight runs on one core; the second one is mostly idle.  So
:func:`standby` forks a child *before* the flight, once the world is built.  The child
imports the figure code while the parent flies, then forks a second child, which inherits
the import.  Both wait on a pipe.  After the flight, :meth:`Standby.draw` sends them the
trace; the first draws the two maps (Fig. 9, Fig. 8), the second the kinematics and the
convergence (Fig. 10, Fig. 11), while the parent writes ``mission.json`` and Table I.  The
parent never imports matplotlib unless it has to draw a figure itself.

The children draw with the world they inherited at the fork.  A world is a function of
time built once from the scenario and the seed, and the flight does not change it, so the
files are the same, byte for byte, as those the parent would draw (a test checks this).

Forking is safe only where no other thread runs: :func:`standby` forks under the rules of
:func:`~uuvplan.report.figure_worker.worker_possible` (Linux, no other thread, a second CPU
idle, ``UUVPLAN_FIGURE_WORKER`` not "0"), else it returns None and the report draws as it
always has.  The children are an optimisation only: a figure they did not send back (an
error, a killed child) is drawn again in the parent, which raises the error it raises
without them.  They end when their pipe closes, so a parent that fails or is stopped
leaves no child behind.
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from uuvplan.report import figure_worker

log = logging.getLogger(__name__)

#: Which figures each child draws (file names of :data:`~uuvplan.report.mission_report.FIGURES`):
#: the maps, about 1.2 s, and the two plots, about 1.0 s.
SHARES = (("fig9_mission_map.png", "fig8_leg_current.png"), ("fig10_kinematics.png", "fig11_convergence.png"))


class Standby:
    """Two forked children waiting for a trace to draw (module docs).

    Create it with :func:`standby`.  Call :meth:`draw` once, or :meth:`cancel`.
    """

    def __init__(self, world: Any) -> None:
        import multiprocessing

        ctx = multiprocessing.get_context("fork")
        jobs = [ctx.Pipe(duplex=False) for _ in SHARES]  # (receive, send) per child
        answers = [ctx.Pipe(duplex=False) for _ in SHARES]
        self._send = [send for _, send in jobs]
        self._receive = [receive for receive, _ in answers]
        self._second = ctx.RawValue("q", 0)  # the second child's process id, set by the first
        self._process: Any = ctx.Process(
            target=_first_child,
            args=([r for r, _ in jobs], [s for _, s in answers], self._send + self._receive, world,
                  self._second),
            daemon=True, name="uuvplan-figures",
        )
        self._process.start()
        for receive, _ in jobs:  # the children hold these ends: EOF here once both have exited
            receive.close()
        for _, send in answers:
            send.close()
        self._done = False

    def draw(self, result: Any, out: Path, limits: Any, dpi: int) -> None:
        """Hand the trace to the children: they start drawing :data:`SHARES` into ``out``."""
        payload = pickle.dumps((result, Path(out), limits, dpi), protocol=pickle.HIGHEST_PROTOCOL)
        for send in self._send:
            try:
                send.send_bytes(payload)
            except OSError:  # a child has gone: collect() draws its figures here
                pass
            send.close()

    def collect(self, make_jobs: Callable[[], dict[str, Callable[[], Path]]]) -> dict[str, Path]:
        """Wait for the children; draw here every figure they did not send back, with the
        calls ``make_jobs()`` returns (name -> call; only built when one is missing).
        Returns the files by name."""
        done: dict[str, Path] = {}
        for receive in self._receive:
            try:
                while True:
                    name, path = receive.recv()
                    done[str(name)] = Path(path)
            except EOFError:  # this child has exited (or died)
                pass
            finally:
                receive.close()
        self._process.join()
        self._done = True
        missing = [name for share in SHARES for name in share if name not in done]
        if missing:
            log.debug("figure standby drew %d of %d figures (exit %s); drawing %s here",
                      len(done), sum(map(len, SHARES)), self._process.exitcode, ", ".join(missing))
            jobs = make_jobs()
            for name in missing:
                done[name] = jobs[name]()
        return done

    def cancel(self) -> None:
        """End the children without drawing (no figures wanted, or the flight failed)."""
        if self._done:
            return
        self._done = True
        for conn in self._send + self._receive:
            conn.close()  # the waiting children read EOF and exit
        if self._process.is_alive():
            # the drawing ones are stopped: the second directly (while the first lives, it has
            # not reaped the second, so the id is still the second's), then the first
            second = int(self._second.value)
            if second:
                try:
                    os.kill(second, signal.SIGTERM)
                except OSError:  # already gone
                    pass
            self._process.terminate()
        self._process.join()


def _first_child(receive: Sequence[Any], send: Sequence[Any], parents: Sequence[Any], world: Any,
                 second: Any) -> None:
    """The first child: import the figure code, fork the second child, draw its share."""
    figure_worker.child_signals(_end)  # stopped, a child removes the file it is writing and ends
    for conn in parents:  # the parent's ends, copied by the fork: EOF must reach the children
        conn.close()
    from uuvplan.report import figures  # the import the parent is spared

    try:
        figures.prepare_world_map(world)  # the mission map's current, while the vehicle flies
    except Exception:  # the map samples it again, and raises there if it must
        log.debug("figure standby: the map's current was not sampled", exc_info=True)
    _warm_up()
    pid = os.fork()
    global _second
    if pid:
        _second = pid  # stopped, the first child stops the second too (_end)
        second.value = pid  # and the parent's cancel can stop it at once
    else:
        code = 1
        try:
            receive[0].close()
            send[0].close()
            _draw_share(receive[1], send[1], SHARES[1], world)
            code = 0
        finally:
            os._exit(code)  # the parent's exit handlers are not this process's
    receive[1].close()
    send[1].close()
    try:
        _draw_share(receive[0], send[0], SHARES[0], world)
    finally:
        _reap(pid)


def _warm_up() -> None:
    """Draw and encode a small figure once, so that both children start with matplotlib's
    first-draw work done (fonts loaded, glyphs cached, the PNG writer set up)."""
    import io

    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2.0, 2.0))
    try:
        image = ax.imshow(np.zeros((2, 2)), origin="lower")
        fig.colorbar(image, ax=ax, label="warm-up [m/s]")
        ax.plot([0.0, 1.0], [0.0, 1.0], ls="--", label="a line")
        ax.set_xscale("log")
        ax.set_title("warm-up 0123456789")
        ax.set_xlabel("x [m]")
        ax.legend(fontsize=7)
        ax.annotate("7", (0.5, 0.5), fontsize=7)
        fig.savefig(io.BytesIO(), format="png", dpi=40)
    finally:
        plt.close(fig)


def _draw_share(receive: Any, send: Any, names: Sequence[str], world: Any) -> None:
    """Wait for the trace; draw ``names``, each file sent back as it is written."""
    try:
        payload = receive.recv_bytes()
    except EOFError:  # cancelled: nothing to draw
        return
    finally:
        receive.close()
    from uuvplan.report import figures
    from uuvplan.report.mission_report import figure_jobs

    result, out, limits, dpi = pickle.loads(payload)
    if FIGURE_MAPS & set(names):
        figures.prepare_maps(result, world)
    jobs = figure_jobs(result, world, out, limits, dpi)
    for name in names:
        try:
            t = time.perf_counter()
            path = jobs[name]()
            log.debug("figure standby: %s drawn in %.2f s", name, time.perf_counter() - t)
        except Exception:  # the parent draws it again and raises the error itself
            log.debug("figure %s failed in the standby child", name, exc_info=True)
            continue
        try:
            send.send((name, str(path)))
        except OSError:  # the parent has stopped waiting (cancelled): nothing more to draw
            return
    send.close()


#: The figures that draw the world's map (they share :func:`~uuvplan.report.figures.prepare_maps`).
FIGURE_MAPS = frozenset(SHARES[0])


def _reap(pid: int) -> None:
    """Wait for the second child (it ends when its pipe closes), so that it is not left a zombie."""
    try:
        os.waitpid(pid, 0)
    except ChildProcessError:
        pass


#: In the first child: the second child's process id, once forked (None elsewhere).
_second: int | None = None


def _end(signum: int, frame: Any) -> None:
    """SIGTERM in a child: the first one stops the second too, then each ends as a figure
    worker's child does (:func:`~uuvplan.report.figure_worker.end_child`)."""
    if _second is not None:
        try:
            os.kill(_second, signal.SIGTERM)
            os.waitpid(_second, 0)  # it ends at once: reaped here, not left a zombie
        except OSError:  # already gone
            pass
    figure_worker.end_child(signum, frame)


def standby(world: Any) -> Standby | None:
    """Start the figure children for a flight in ``world``, or None where forking is not
    safe or useful here (:func:`~uuvplan.report.figure_worker.worker_possible`)."""
    if not figure_worker.worker_possible():
        return None
    try:
        made = Standby(world)
    except OSError as exc:  # no more processes allowed, no memory for the fork
        log.debug("no figure standby: %s", exc)
        return None
    log.debug("figure standby: first child %d forked before the flight", made._process.pid)
    return made


__all__ = ["SHARES", "Standby", "standby"]
