"""Every command's --help renders (argparse formats help strings with %, so a stray % breaks it)."""

import argparse

import pytest

from splice_apps.cli.main import build_parser


def _commands(parser: argparse.ArgumentParser, prefix: tuple[str, ...] = ()) -> list[tuple[str, ...]]:
    """Every command path: ``("decode",)``, ``("data",)``, ``("data", "prepare")``, ..."""
    out = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in sorted(action.choices.items()):
                out += [(*prefix, name), *_commands(sub, (*prefix, name))]
    return out


@pytest.mark.parametrize("command", _commands(build_parser()), ids=" ".join)
def test_every_command_has_a_help(command, capsys):
    with pytest.raises(SystemExit) as stop:
        build_parser().parse_args([*command, "--help"])
    assert stop.value.code == 0
    assert "usage: splice" in capsys.readouterr().out
