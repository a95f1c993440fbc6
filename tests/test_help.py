"""[robust-2] item 5: every command's --help renders, in the user's words.

A help text is built from the docstrings of the dataclasses (silo_dolfinx.options): a ``%`` left
unescaped prints argparse's dictionary, and a cross-reference left in names code the user never
sees (KAPPA, resolve_cell_mean). Each command's help is rendered and searched for both.
"""

import importlib
import pkgutil
import re

import pytest

import silo_dolfinx
from silo_dolfinx.cases import CASES
from silo_dolfinx.cli import parser

COMMANDS = [[], ["run"], ["sweep"], ["show"]] + [["run", case] for case in CASES]


def _code_names() -> set[str]:
    """Public names of the package's modules that look like code: snake_case or CONSTANTS."""
    names = set()
    for info in pkgutil.walk_packages(silo_dolfinx.__path__, "silo_dolfinx."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        names |= {
            n
            for n in vars(module)
            if not n.startswith("_") and ("_" in n or (n.isupper() and len(n) > 3))
        }
    return names


def _help(command: list[str], capsys) -> str:
    with pytest.raises(SystemExit) as stop:
        parser().parse_args([*command, "--help"])
    assert stop.value.code == 0
    return capsys.readouterr().out


@pytest.mark.parametrize("command", COMMANDS, ids=lambda c: " ".join(c) or "top")
def test_help_has_no_format_dictionary_and_no_code_names(command, capsys):
    text = _help(command, capsys)
    assert "usage: silo-dolfinx" in text
    assert "{'" not in text and "%(" not in text
    # metavars repeat the flag's name in capitals (--order ORDER): not a description
    prose = re.sub(r"--[\w-]+[ =][A-Z][A-Z0-9_]*", "", text)
    leaked = set(re.findall(r"\b[A-Za-z_][A-Za-z0-9_]*\b", prose)) & _code_names()
    assert not leaked, f"code names in --help: {sorted(leaked)}"


@pytest.mark.parametrize("case", list(CASES))
def test_every_flag_is_spelled_with_dashes(case):
    # a flag generated from a field keeps no underscore (--top_pressure was one)
    sub = parser()._subparsers._group_actions[0].choices["run"]
    case_parser = sub._subparsers._group_actions[0].choices[case]
    flags = [f for a in case_parser._actions for f in a.option_strings]
    assert "--top-pressure" in flags and "--out" in flags
    assert [f for f in flags if "_" in f] == []
