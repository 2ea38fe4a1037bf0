"""mkdocs hooks of the turbotrack site (mkdocs.yml ``hooks``):

- the version: the site is ``turbotrack <version>`` (``turbotrack.__version__``), published under
  ``<site_url><major>.<minor>/`` so that releases sit side by side; ``TURBOTRACK_SITE_URL`` and
  ``TURBOTRACK_REPO_URL`` override the addresses of mkdocs.yml;
- the changelog page: ``CHANGELOG.md`` of the repository, added to the site as ``changelog.md``
  (one source, no copy to go stale);
- the notebooks: each ``examples/*.ipynb`` (stored with its outputs) as a page
  ``notebooks/<name>.md``: markdown cells as they are, code cells as code, text outputs as text,
  figures as embedded PNG images; no Jupyter needed to build;
- Sphinx cross-references (``:class:`~turbotrack.errors.MatchingError```) in the API reference's
  docstrings rendered as the code names they point to (the last part after ``~``), not as raw
  roles.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[2]
_ROLES = r":(?:py:)?(?:class|func|meth|mod|attr|exc|data|obj|const):"
ROLE = re.compile(_ROLES + r"(?:<code>(~?)([\w.]+)(\(\))?</code>|`(~?)([\w.]+)(\(\))?`)")


def version() -> str:
    init = (ROOT / "src" / "turbotrack" / "__init__.py").read_text()
    return re.search(r'^__version__ = "([^"]+)"', init, re.M).group(1)


def on_config(config):
    import os

    v = version()
    config["site_name"] = f"turbotrack {v}"
    base = os.environ.get("TURBOTRACK_SITE_URL", config.get("site_url") or "")
    if base:
        major_minor = ".".join(v.split(".")[:2])
        config["site_url"] = base.rstrip("/") + f"/{major_minor}/"
    repo = os.environ.get("TURBOTRACK_REPO_URL")
    if repo:
        config["repo_url"] = repo
    return config


def notebook_markdown(nb: dict) -> str:
    """The markdown of a notebook with its outputs."""
    out = []
    for cell in nb["cells"]:
        src = "".join(cell["source"])
        if cell["cell_type"] == "markdown":
            out.append(src)
            continue
        if cell["cell_type"] != "code":
            continue
        out.append(f"```py\n{src}\n```")
        for o in cell.get("outputs", []):
            data = o.get("data", {})
            if o.get("output_type") == "stream":
                out.append("```text\n" + "".join(o["text"]).rstrip() + "\n```")
            elif "image/png" in data:
                png = "".join(data["image/png"]).replace("\n", "")
                out.append(f'<img alt="figure" src="data:image/png;base64,{png}"/>')
            elif "text/html" in data:
                out.append("".join(data["text/html"]))
            elif "text/plain" in data:
                out.append("```text\n" + "".join(data["text/plain"]).rstrip() + "\n```")
    return "\n\n".join(out) + "\n"


def on_files(files, config):
    changelog = ROOT / "CHANGELOG.md"
    if changelog.is_file():
        files.append(File.generated(config, "changelog.md", content=changelog.read_text()))
    for nb in sorted((ROOT / "examples").glob("*.ipynb")):
        doc = json.loads(nb.read_text(encoding="utf-8"))
        files.append(
            File.generated(config, f"notebooks/{nb.stem}.md", content=notebook_markdown(doc))
        )
    return files


def _name(m) -> str:
    if m.group(2) is not None:
        tilde, ident, call = m.group(1), m.group(2), m.group(3) or ""
    else:
        tilde, ident, call = m.group(4), m.group(5), m.group(6) or ""
    return f"<code>{ident.rsplit('.', 1)[-1] if tilde else ident}{call}</code>"


def on_page_content(html, page, config, files):
    return ROLE.sub(_name, html)
