"""`synth --version` and help on every positional argument."""
import argparse

import pytest

import synth
from synth.cli import build_parser, main


def _positionals(parser: argparse.ArgumentParser, path=()):
    """(command path, action) of every positional argument, subcommands included."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _positionals(sub, path + (name,))
        elif not action.option_strings:
            yield path, action


def test_version(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"synth {synth.__version__} (traffic-synth)"


def test_every_positional_argument_has_help():
    found = list(_positionals(build_parser()))
    assert {(p, a.dest) for p, a in found} >= {(("list",), "directory"), (("render",), "scenario")}
    assert [(p, a.dest) for p, a in found if not a.help] == []
