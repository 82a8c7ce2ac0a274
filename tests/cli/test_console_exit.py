"""The console script's quick exit (``uuvplan.cli.console_main``) loses nothing.

It skips only the interpreter's teardown: the files a command writes, its printed
output (to a pipe, which is block-buffered), its exit status and the exit handlers must
be those of a normal exit.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap

from uuvplan.cli import main


def _console(*words: str, cwd=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uuvplan", *words], capture_output=True, text=True,
                          timeout=120, cwd=cwd)


def test_files_output_and_status_are_those_of_the_in_process_command(tmp_path, capsys):
    p = _console("scenario", "init", "--out", str(tmp_path / "a.toml"))
    assert p.returncode == 0, p.stderr
    assert main(["scenario", "init", "--out", str(tmp_path / "b.toml")]) == 0
    assert (tmp_path / "a.toml").read_bytes() == (tmp_path / "b.toml").read_bytes()
    capsys.readouterr()
    p = _console("scenario", "check", str(tmp_path / "a.toml"))
    assert main(["scenario", "check", str(tmp_path / "a.toml")]) == 0
    assert p.returncode == 0 and p.stdout == capsys.readouterr().out and p.stdout.strip()
    # a user error: status 2 and the one-line message, as before
    p = _console("scenario", "check", str(tmp_path / "missing.toml"))
    assert p.returncode == 2 and p.stderr.count("\n") == 1 and p.stderr.startswith("error:")


def _run_exit(body: str, tmp_path) -> subprocess.CompletedProcess:
    code = textwrap.dedent(body).format(out=str(tmp_path / "mark"))
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)


def test_exit_handlers_run_and_the_status_is_kept(tmp_path):
    p = _run_exit("""
        import atexit, sys
        from uuvplan.cli import _exit_now
        atexit.register(lambda: open({out!r}, "w").write("ran"))
        print("buffered line")  # a pipe: block-buffered until the flush
        _exit_now(3)
    """, tmp_path)
    assert p.returncode == 3 and p.stdout == "buffered line\n"
    assert (tmp_path / "mark").read_text() == "ran"


def test_a_running_thread_gets_the_normal_exit_which_waits_for_it(tmp_path):
    p = _run_exit("""
        import threading, time
        from uuvplan.cli import _exit_now
        def late():
            time.sleep(0.5)
            open({out!r}, "w").write("done")
        threading.Thread(target=late).start()
        _exit_now(0)
    """, tmp_path)
    assert p.returncode == 0 and (tmp_path / "mark").read_text() == "done"


def test_a_closed_stdout_is_no_error(tmp_path):
    p = subprocess.run(f"{sys.executable} -c 'from uuvplan.cli import _exit_now; _exit_now(0)' >&-",
                       shell=True, capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stderr == ""


def test_under_a_profiler_the_normal_exit_lets_it_finish(tmp_path):
    p = _run_exit("""
        import atexit, sys
        from uuvplan.cli import _exit_now
        sys.setprofile(lambda *a: None)
        try:
            _exit_now(0)
        except SystemExit:
            open({out!r}, "w").write("normal exit")
            raise
    """, tmp_path)
    assert p.returncode == 0 and (tmp_path / "mark").read_text() == "normal exit"
