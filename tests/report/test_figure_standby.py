"""The figure children forked before the flight (:mod:`uuvplan.report.figure_standby`).

Each check runs in a fresh process: a fork needs a process without other threads, which an
earlier test of a full run may have left behind.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the children fork on Linux only")

ROOT = Path(__file__).resolve().parents[2]

#: A short mission in the default world (coast, vortices, obstacles), the standby forked
#: before its flight as ``uuvplan mission`` does.
PRELUDE = """
import os, signal, sys
from pathlib import Path
sys.path.insert(0, {root!r})
from tests.mission.conftest import FAST
from uuvplan.mission import Mission
from uuvplan.report import figure_standby, figure_worker
from uuvplan.report.mission_report import FIGURES, write_mission_report
from uuvplan.scenario import default_scenario

tmp = Path({tmp!r})
os.environ[figure_worker.WORKER_ENV] = "1"
mission = Mission(default_scenario(), 3, options=FAST)
standby = figure_standby.standby(mission.world)
assert standby is not None
result = mission.run()


def children(pid):  # the process ids whose parent is pid (from /proc)
    return [int(p) for p in os.listdir("/proc") if p.isdigit() and os.path.exists(f"/proc/{{p}}/stat")
            and open(f"/proc/{{p}}/stat").read().split()[3] == str(pid)]


def second_child():  # the second child's id, once the first has forked it (its import done)
    import time
    for _ in range(500):
        kids = children(standby._process.pid)
        if kids:
            return kids[0]
        time.sleep(0.02)
    raise AssertionError("the first child never forked the second")
"""


def _run(tmp_path: Path, body: str) -> str:
    script = textwrap.dedent(PRELUDE.format(root=str(ROOT), tmp=str(tmp_path))) + textwrap.dedent(body)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_the_children_draw_the_same_files_as_this_process(tmp_path):
    # The strict reference: the same figures drawn in this process, no worker at all.  The
    # parent never imports matplotlib while the children draw.
    out = _run(tmp_path, """
        written = write_mission_report(result, mission.world, tmp / "standby", limits=mission.vehicle.limits,
                                       standby=standby)
        print("matplotlib in the parent:", "matplotlib" in sys.modules)
        assert [p.name for p in written][-4:] == list(FIGURES), written
        os.environ[figure_worker.WORKER_ENV] = "0"
        write_mission_report(result, mission.world, tmp / "here", limits=mission.vehicle.limits)
        for name in FIGURES:
            assert (tmp / "standby" / name).read_bytes() == (tmp / "here" / name).read_bytes(), name
        print("children:", len(children(os.getpid())))
    """)
    assert "matplotlib in the parent: False" in out
    assert "children: 0" in out  # both children have ended and been reaped


def test_a_killed_child_leaves_its_figures_to_this_process(tmp_path):
    out = _run(tmp_path, """
        os.kill(standby._process.pid, signal.SIGKILL)
        standby._process.join()
        written = write_mission_report(result, mission.world, tmp / "standby", limits=mission.vehicle.limits,
                                       standby=standby)
        assert [p.name for p in written][-4:] == list(FIGURES)
        assert all((tmp / "standby" / name).stat().st_size > 0 for name in FIGURES)
        print("matplotlib in the parent:", "matplotlib" in sys.modules)
    """)
    assert "matplotlib in the parent: True" in out  # it drew what the children could not


def test_cancel_ends_both_children(tmp_path):
    out = _run(tmp_path, """
        import time
        second = second_child()
        standby.cancel()
        assert standby._process.exitcode is not None
        for _ in range(500):
            if not os.path.exists(f"/proc/{second}") or open(f"/proc/{second}/stat").read().split()[2] == "Z":
                break
            time.sleep(0.02)
        print("second child gone:", not os.path.exists(f"/proc/{second}"))
        written = write_mission_report(result, mission.world, tmp / "none", figures=False, standby=standby)
        print([p.name for p in written])
    """)
    assert "second child gone: True" in out
    assert "'mission.json'" in out and ".png" not in out


def test_a_cancel_while_they_draw_stops_both_and_leaves_no_temporary_file(tmp_path):
    # Ctrl-C or a failure in the parent after the trace went out: the first child, stopped,
    # stops the second one too, and each removes the file it was writing.
    out = _run(tmp_path, """
        import time
        target = tmp / "cancelled"
        target.mkdir()
        second = second_child()
        standby.draw(result, target, mission.vehicle.limits, 110)
        time.sleep(0.1)  # both are drawing now (each share takes about a second)
        standby.cancel()
        print("drawn:", sorted(p for p in os.listdir(target) if p.endswith(".png")))
        print("first ended:", standby._process.exitcode is not None)
        print("second gone:", not os.path.exists(f"/proc/{second}"))
        print("temporary files:", sorted(p for p in os.listdir(target) if p.endswith(".tmp")))
    """)
    assert "first ended: True" in out
    assert "second gone: True" in out  # stopped and reaped, not left drawing on its own
    assert "temporary files: []" in out
    assert "fig10_kinematics.png" not in out  # the second child was stopped in its first figure
