"""docs/cli.md, the CLI reference, against the parser: every command that ``biped --help``
lists has its section, and that section names every option of the command's own ``--help``
(and of its parser, the deprecated hidden ones included), with the default the parser uses;
the exit codes are those of ``biped/cli/exitcodes.py``."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

import pytest

from biped.cli import exitcodes
from biped.cli.app import build_parser

DOC = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
HELP = {"-h", "--help"}


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return dict(sub.choices)


def listed_in_help() -> list[str]:
    """The commands of ``biped --help``: its usage line's {a,b,…}."""
    (choices,) = re.findall(r"\{([a-z,-]+)\}", build_parser().format_usage())
    return choices.split(",")


def section(command: str) -> str:
    """The text of docs/cli.md under ``## `biped COMMAND```, up to the next heading."""
    text = DOC.read_text()
    match = re.search(rf"^## `biped {re.escape(command)}`\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert match, f"docs/cli.md has no section for `biped {command}`"
    return match.group(1)


def rendered(default: object) -> str | None:
    """A scalar default as the reference writes it (numbers as %g), else None."""
    if isinstance(default, bool) or default is None or default == argparse.SUPPRESS:
        return None
    if isinstance(default, (int, float)):
        return f"{default:g}"
    return default if isinstance(default, str) else None


def test_help_lists_every_command_of_the_parser():
    assert listed_in_help() == list(subcommands())
    assert "`biped COMMAND --help`" in DOC.read_text().split("\n## ")[0]


@pytest.mark.parametrize("command", listed_in_help())
def test_every_option_of_each_command_is_in_its_section(command):
    s, parser = section(command), subcommands()[command]
    in_help = set(re.findall(r"(?<![\w-])--?[a-z][a-z-]*", parser.format_help().split("exit codes:")[0]))
    in_parser = {o for a in parser._actions for o in a.option_strings}
    positional = {a.metavar or a.dest for a in parser._actions if not a.option_strings}
    every = (in_help | in_parser | positional) - HELP  # -h, --help: said once, at the top
    missing = sorted(o for o in every if o not in s)
    assert not missing, f"docs/cli.md, `biped {command}`: {missing} not described"


@pytest.mark.parametrize("command", listed_in_help())
def test_each_option_row_gives_the_parser_default(command):
    s, parser = section(command), subcommands()[command]
    rows = {line.split("`")[1].split(" ")[0].rstrip(","): line for line in s.splitlines() if line.startswith("| `")}
    wrong = []
    for action in parser._actions:
        if not action.option_strings or action.help == argparse.SUPPRESS or HELP & set(action.option_strings):
            continue
        option = action.option_strings[0]
        assert option in rows, f"docs/cli.md, `biped {command}`: no table row for {option}"
        default = rendered(action.default)
        if default is not None and f"| {default} |" not in rows[option]:
            wrong.append(f"{option} (the parser's default is {default})")
    assert not wrong, f"docs/cli.md, `biped {command}`: " + ", ".join(wrong)


def test_exit_codes_are_those_of_the_table():
    text = DOC.read_text().split("## Exit codes", 1)[1]
    rows = [line.strip() for line in exitcodes.TABLE.splitlines() if line.strip().startswith("|")]
    missing = [row for row in rows if row not in text]
    assert len(rows) == 7 and not missing, f"docs/cli.md's exit codes lack {missing}"
