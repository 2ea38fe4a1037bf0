"""The README stays true: its Python blocks run, and its example commands run."""

import re
import shlex
from pathlib import Path

import pytest

from turbotrack.cli import build_parser, main

README = (Path(__file__).resolve().parents[1] / "README.md").read_text()


def test_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert blocks
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_usage_lines_parse():
    """Each usage line of the command-line block names a real subcommand with real options."""
    block = re.search(r"## Command line\n\n```\n(.*?)```", README, re.S).group(1)
    parser = build_parser()
    subs = parser._subparsers._group_actions[0].choices
    for line in block.strip().splitlines():
        words = line.split()
        assert words[0] == "turbotrack" and words[1] in subs, line
        opts = set(re.findall(r"--[a-z0-9][a-z0-9-]*", line))
        known = {o for a in subs[words[1]]._actions for o in a.option_strings}
        assert opts <= known, (line, opts - known)


EXAMPLES = [
    c
    for c in re.findall(r"`(turbotrack [a-z]+ --[^`]*)`", README)
    if not any(w.isupper() for w in c.split())
]  # usage patterns are parsed above


def test_there_are_examples():
    assert EXAMPLES


@pytest.mark.parametrize("cmd", EXAMPLES)
def test_inline_examples_run(cmd, capsys):
    assert main(shlex.split(cmd)[1:]) == 0


def test_toml_blocks_are_valid_scenarios():
    import tomllib
    from turbotrack.simulation.scenario import parse_scenario

    blocks = re.findall(r"```toml\n(.*?)```", README, re.S)
    assert blocks
    for text in blocks:
        sc = parse_scenario(tomllib.loads(text), "README.md")
        assert sc.duration_s > 0
