"""The documentation: the site builds with no warning (mkdocs --strict), and every code block in
it runs: ```python blocks in order, one namespace per page; ```console lines `$ turbotrack ...`
through the command line (exit status 0). ```text blocks (file layouts, command synopses) and
```py blocks (excerpts of the library's own source, in the element walkthrough) are shown, not
run."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = sorted(p for p in DOCS.rglob("*.md"))
FENCE = re.compile(r"^```(\w+)\n(.*?)^```", re.S | re.M)


def blocks(page):
    return [(m.group(1), m.group(2)) for m in FENCE.finditer(page.read_text(encoding="utf-8"))]


def test_site_builds_without_warnings(tmp_path):
    r = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "site" / "api" / "engine" / "index.html").stat().st_size > 10_000
    assert "WARNING" not in r.stderr, r.stderr
    site = tmp_path / "site"
    # no raw Sphinx cross-reference (:class:`X`) left in the API reference
    roles = re.compile(r":(?:py:)?(?:class|func|meth|mod|attr|exc|data|obj|const):[`<]")
    raw = {
        str(p.relative_to(site)): len(roles.findall(p.read_text(encoding="utf-8")))
        for p in site.rglob("*.html")
    }
    assert sum(raw.values()) == 0, {k: v for k, v in raw.items() if v}
    # the changelog, the troubleshooting page and the notebooks (with their figures) are in it
    assert "Changelog" in (site / "changelog" / "index.html").read_text(encoding="utf-8")
    assert (site / "guide" / "troubleshooting" / "index.html").is_file()
    for nb in sorted((ROOT / "examples").glob("*.ipynb")):
        page = (site / "notebooks" / nb.stem / "index.html").read_text(encoding="utf-8")
        assert "data:image/png;base64," in page, nb.stem


def test_every_guide_page_has_runnable_code():
    runnable = {p.name for p in PAGES if any(k in ("python", "console") for k, _ in blocks(p))}
    for name in (
        "index.md",
        "install.md",
        "scenarios.md",
        "estimators.md",
        "linear.md",
        "maps.md",
        "studies.md",
        "batch.md",
        "cli.md",
    ):
        assert name in runnable, name


@pytest.mark.parametrize(
    "page",
    [p for p in PAGES if any(k in ("python", "console") for k, _ in blocks(p))],
    ids=lambda p: str(p.relative_to(DOCS)),
)
def test_code_blocks_run(page, tmp_path, monkeypatch, capsys):
    from turbotrack.cli import main

    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(ROOT / "examples"))
    ns = {"__name__": f"docs_{page.stem}"}
    for kind, code in blocks(page):
        if kind == "python":
            exec(compile(code, f"{page.name}", "exec"), ns)  # noqa: S102 - the docs' own code
        elif kind == "console":
            for line in code.splitlines():
                if not line.startswith("$ "):
                    continue
                argv = shlex.split(line[2:])
                assert argv[0] == "turbotrack", line
                try:
                    code_ = main(argv[1:])
                except SystemExit as exc:  # --version
                    code_ = exc.code
                assert code_ == 0, (line, capsys.readouterr().err)
