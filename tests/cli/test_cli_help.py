"""Every command's help shows full examples, and the configs they name exist."""

import re
from pathlib import Path

import pytest

from neckid.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    out = []
    for name, p in sub.choices.items():
        inner = [a for a in p._actions if a.__class__.__name__ == "_SubParsersAction"]
        if inner:
            out += [(f"{name} {n}", q) for n, q in inner[0].choices.items()]
        out.append((name, p))
    return out


@pytest.mark.parametrize("name,parser", _commands(), ids=[n for n, _ in _commands()])
def test_help_has_examples_with_existing_configs(name, parser):
    text = parser.description or ""
    assert "example" in text, f"neckid {name}: no examples in its help"
    assert f"neckid {name.split()[0]}" in text, f"neckid {name}: examples do not show the command"
    for path in re.findall(r"configs/[\w./-]+\.ya?ml", text):
        assert (ROOT / path).is_file(), f"neckid {name} --help names {path}, which does not exist"
