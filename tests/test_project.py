"""Project basics: one version, the licence files, the citation."""

import re
import tomllib
from pathlib import Path

import turbotrack
from turbotrack.cli import main

ROOT = Path(__file__).resolve().parents[1]


def test_version_in_one_place(capsys):
    pyproject = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert "version" in pyproject["project"]["dynamic"]
    assert pyproject["tool"]["setuptools"]["dynamic"]["version"]["attr"] == "turbotrack.__version__"
    try:
        main(["--version"])
    except SystemExit as exc:
        assert exc.code == 0
    assert capsys.readouterr().out.strip() == f"turbotrack {turbotrack.__version__}"
    cff = (ROOT / "CITATION.cff").read_text()
    assert re.search(rf"^version: {re.escape(turbotrack.__version__)}$", cff, re.M)
    assert f"## {turbotrack.__version__.split('.dev')[0]}" in (ROOT / "CHANGELOG.md").read_text()


def test_licence_and_notice_files():
    assert "Apache License" in (ROOT / "LICENSE").read_text()
    notice = (ROOT / "NOTICE").read_text()
    assert "om-pycycle 4.4.0" in notice and "NASA/TP-2002-211556" in notice
    assert (ROOT / "src" / "turbotrack" / "py.typed").is_file()
