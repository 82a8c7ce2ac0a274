"""The CLI's help and usage errors: every option documented with its default, a mistyped
option or command answered by the command it was typed to ("did you mean"), the exit
statuses ``mission --help`` promises.

The references are argparse's own records (each parser's actions, their defaults) and
the exit-status constants of the code, not the formatted help text alone.
"""

from __future__ import annotations

import argparse
import importlib
import re
import subprocess
import sys

import pytest

from uuvplan.cli import COMMAND_HELP, COMMAND_MODULES, build_parser, main


def _walk(parser: argparse.ArgumentParser, path: tuple[str, ...] = ("uuvplan",)):
    """Every (command path, parser) of the CLI, sub-commands and their actions included."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _walk(sub, (*path, name))


PARSERS = list(_walk(build_parser()))
IDS = [" ".join(p) for p, _ in PARSERS]


def _help_of(capsys: pytest.CaptureFixture[str], words: list[str]) -> str:
    with pytest.raises(SystemExit) as stop:
        main([*words, "--help"])
    assert stop.value.code == 0
    return capsys.readouterr().out


def _options(help_text: str) -> dict[str, str]:
    """The help of each option in a ``--help`` page: first option string -> text."""
    out: dict[str, str] = {}
    key = None
    for line in help_text.splitlines():
        m = re.match(r"^  (-\S+|[a-zA-Z][\w.-]*)(?:[ ,][^ ].*?)?(?:\s{2,}(.*))?$", line)
        if m and not line.startswith("   "):
            key = m.group(1).rstrip(",")
            out[key] = m.group(2) or ""
        elif key is not None and line.startswith("    ") and line.strip():
            out[key] = (out[key] + " " + line.strip()).strip()
        elif not line.strip():
            key = None
    return out


def test_every_command_of_the_cli_is_walked():
    names = {p[1] for p, _ in PARSERS if len(p) == 2}
    assert names == set(COMMAND_MODULES)
    # the sub-actions too (scenario init/show/check, coast list/show/extract, ...)
    assert {"init", "show", "check"} <= {p[2] for p, _ in PARSERS if len(p) == 3 and p[1] == "scenario"}


@pytest.mark.parametrize(("path", "parser"), PARSERS, ids=IDS)
def test_every_option_has_help_and_states_its_default(capsys, path, parser):
    text = _help_of(capsys, list(path[1:]))
    shown = _options(text)
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:  # each sub-command's line in the listing
                assert choice.help, f"{' '.join(path)} {choice.dest}: no help line"
            continue
        name = action.option_strings[0] if action.option_strings else action.dest
        assert action.help, f"{' '.join(path)} {name}: no help text"
        line = shown.get(name if action.option_strings else (action.metavar or action.dest))
        assert line, f"{' '.join(path)} {name}: not in --help ({sorted(shown)})"
        # "is": 0 is a default to state, but 0 == False
        nothing = action.default is None or action.default is False or action.default == "" \
            or action.default is argparse.SUPPRESS
        stateable = not nothing and not isinstance(action, argparse._CountAction)
        if stateable:
            assert "default" in line.lower(), f"{' '.join(path)} {name}: default {action.default!r} not stated"
            if isinstance(action.default, int | float | str) and not isinstance(action.default, bool):
                # the value itself, unless the help explains it in words
                assert re.search(r"default:? [^)]*", line), line


def test_defaults_are_stated_once(capsys):
    # an option whose help already names its default gets no second "(default: ...)"
    for path, _ in PARSERS:
        for line in _options(_help_of(capsys, list(path[1:]))).values():
            assert line.lower().count("default") <= 2 and "(default: %" not in line, line
            assert line.count("(default:") <= 1, line


def test_a_stated_default_is_the_real_one(capsys):
    cases = [(("op", "solve"), "--method", "de-ls"), (("op", "solve"), "--seed", "0"),
             (("path", "solve"), "--method", "de"), (("coast", "show"), "--shape", "1000"),
             (("mission",), "--out", "mission_out"), (("scenario", "show"), "--out", "scenario.png")]
    parsers = dict(PARSERS)
    for words, option, value in cases:
        action = next(a for a in parsers[("uuvplan", *words)]._actions if option in a.option_strings)
        assert str(action.default) == value
        assert f"default: {value}" in _options(_help_of(capsys, list(words)))[option]


def test_path_method_offers_the_registered_planners(capsys):
    from uuvplan.registry import planner_names

    text = _help_of(capsys, ["path", "solve"])
    assert "{" + ",".join(planner_names("path")) + "}" in text


def test_the_command_listing_matches_each_command(capsys):
    # `uuvplan --help` lists the commands from COMMAND_HELP without importing them
    full = build_parser()
    sub = next(a for a in full._actions if isinstance(a, argparse._SubParsersAction))
    assert {c.dest: c.help for c in sub._choices_actions} == COMMAND_HELP
    text = _help_of(capsys, [])
    for name, line in COMMAND_HELP.items():
        assert name in text and line.split()[0] in text


def test_top_level_help_imports_no_command_module():
    code = ("import sys\nfrom uuvplan.cli import main\ntry:\n    main(['--help'])\n"
            "except SystemExit:\n    pass\n"
            "print(sorted(m for m in sys.modules if m.startswith('uuvplan.cli.') or m == 'numpy'))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip().splitlines()[-1] == "['uuvplan.cli.common']"


def test_mission_help_states_the_exit_statuses(capsys):
    mission = importlib.import_module("uuvplan.cli.mission")
    text = _help_of(capsys, ["mission"])
    epilog = text[text.index("exit status:"):]
    codes = [int(m) for m in re.findall(r"^  (\d+) ", epilog, re.M)]
    assert codes == [0, 1, 2, mission.TIMEOUT_EXIT, 130]
    assert mission.TIMEOUT_EXIT == 124


# -- mistyped options and commands --------------------------------------------------------------
#: (argv, the usage line's command, the error's end)
TYPOS = [
    (["mission", "--sed", "3"], "uuvplan mission", "unrecognized argument --sed; did you mean --seed?"),
    (["mission", "--sed=3"], "uuvplan mission", "unrecognized argument --sed=3; did you mean --seed?"),
    (["mision"], "uuvplan", "unknown command 'mision'; did you mean mission?"),
    (["scenario", "chek", "x.toml"], "uuvplan scenario", "unknown action 'chek'; did you mean check?"),
    (["scenario", "show", "--sed", "3"], "uuvplan scenario show", "did you mean --seed?"),
    (["coast", "show", "--shpe", "9", "--out", "c.png"], "uuvplan coast show", "did you mean --shape?"),
    (["experiment", "trails"], "uuvplan experiment", "unknown protocol 'trails'; did you mean trials?"),
    (["--verbse", "mission"], "uuvplan", "did you mean --verbose?"),
    (["scenario", "check", "--colour", "red", "s.toml"], "uuvplan scenario check",
     "unrecognized argument --colour"),
    (["scenario", "bogus"], "uuvplan scenario", "unknown action 'bogus' (choose from init, show, check)"),
]


@pytest.mark.parametrize(("argv", "usage", "end"), TYPOS, ids=[" ".join(t[0]) for t in TYPOS])
def test_a_typo_is_answered_with_the_commands_usage_and_a_suggestion(capsys, tmp_path, monkeypatch,
                                                                     argv, usage, end):
    monkeypatch.chdir(tmp_path)
    with pytest.raises(SystemExit) as stop:
        main(argv)
    out, err = capsys.readouterr()
    assert stop.value.code == 2 and not out and "Traceback" not in err
    lines = err.splitlines()
    assert lines[0].startswith(f"usage: {usage} "), lines[0]
    errors = [line for line in lines if line.startswith("error:")]
    assert len(errors) == 1 and errors[0] == lines[-1], err
    assert errors[0].startswith(f"error: {usage}: ") and end in errors[0], errors[0]
    assert list(tmp_path.iterdir()) == []  # nothing ran


def test_no_suggestion_when_nothing_is_close(capsys):
    with pytest.raises(SystemExit):
        main(["mission", "--zzzzzz"])
    err = capsys.readouterr().err
    assert "unrecognized argument --zzzzzz" in err and "did you mean" not in err


def test_a_bad_choice_value_is_one_line_with_a_suggestion(capsys):
    with pytest.raises(SystemExit) as stop:
        main(["mission", "--global", "dee"])
    err = capsys.readouterr().err
    assert stop.value.code == 2 and err.count("\n") == 1 and not err.startswith("usage")
    assert "--global" in err and "did you mean de?" in err


def test_the_console_script_exits_2_on_a_typo():
    p = subprocess.run([sys.executable, "-m", "uuvplan", "mission", "--sed", "3"],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 2 and p.stderr.startswith("usage: uuvplan mission")
    assert "did you mean --seed?" in p.stderr.splitlines()[-1]


@pytest.mark.parametrize(("raised", "status"), [(KeyboardInterrupt(), 130), (None, 2)])
def test_mission_exit_statuses_of_an_interrupt_and_a_user_error(capsys, monkeypatch, raised, status):
    # the statuses main() gives whatever the mission command raises (0 and 1 are the
    # mission's own verdict: tests/cli/test_mission_cli.py; 124: test_mission_timeout.py)
    from uuvplan.errors import ScenarioError

    mission = importlib.import_module("uuvplan.cli.mission")

    def run(args):
        raise raised if raised is not None else ScenarioError("vehicle.speed: must be > 0")

    monkeypatch.setattr(mission, "run", run)
    assert main(["mission", "--quiet"]) == status
    err = capsys.readouterr().err
    assert err == ("interrupted\n" if status == 130 else "error: vehicle.speed: must be > 0\n")
