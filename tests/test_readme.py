"""The README stays true and stays a front door: at most 900 words, the install line and the two
make commands in its first 150 words, its Python blocks run, every `turbotrack ...` command in
it runs, and the command synopsis of the docs names real subcommands and options."""

import re
import shlex
from pathlib import Path

import pytest

from turbotrack.cli import build_parser, main

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
CLI_PAGE = (ROOT / "docs" / "guide" / "cli.md").read_text()


def _words(text):
    return re.findall(r"\S+", text)


def test_readme_is_short_with_install_first():
    words = _words(README)
    assert len(words) <= 900, len(words)
    head = " ".join(words[:150])
    assert "pip install ." in head
    assert "`make run`" in head and "`make test`" in head
    assert "![" in README  # a picture
    for target in re.findall(r"\]\((docs/[^)]+)\)", README):
        assert (ROOT / target).is_file(), target


def test_python_blocks_run():
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert blocks
    code_lines = [ln for b in blocks for ln in b.splitlines() if ln.strip()]
    assert len(code_lines) <= 12  # the 10-line example
    for code in blocks:
        exec(compile(code, "README.md", "exec"), {})


def test_usage_lines_parse():
    """Each usage line of the docs' command synopsis names a real subcommand with real options."""
    block = re.search(r"```text\n(.*?)```", CLI_PAGE, re.S).group(1)
    parser = build_parser()
    subs = parser._subparsers._group_actions[0].choices
    lines = [ln for ln in block.strip().splitlines() if ln.startswith("turbotrack ")][1:]
    named = set()
    for line in lines:
        words = line.split()
        assert words[1] in subs, line
        named.add(words[1])
        opts = set(re.findall(r"--[a-z0-9][a-z0-9-]*", line))
        known = {o for a in subs[words[1]]._actions for o in a.option_strings}
        assert opts <= known, (line, opts - known)
    assert named == set(subs), set(subs) - named


COMMAND = re.compile(r"^turbotrack [a-z]+(?: [^:]*)?$")  # not a message "turbotrack cmd: ..."
EXAMPLES = sorted(
    {c for c in re.findall(r"`(turbotrack [a-z][^`]*)`", README) if COMMAND.match(c)}
    | {
        ln.split("#")[0].strip()
        for b in re.findall(r"```text\n(.*?)```", README, re.S)
        for ln in b.splitlines()
        if COMMAND.match(ln.split("#")[0].strip())
    }
)


def test_there_are_examples():
    assert EXAMPLES
    assert "turbotrack warmup" in EXAMPLES


@pytest.mark.parametrize("cmd", EXAMPLES)
def test_commands_run(cmd, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(shlex.split(cmd)[1:]) == 0
