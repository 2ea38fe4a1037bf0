"""Run the example notebooks and store them with their outputs (what the docs site renders):

    PYTHONPATH=src python examples/execute_notebooks.py [NOTEBOOK ...]

Each code cell runs in order in one namespace, in a scratch folder, the way a Jupyter kernel would
show it: what it prints (a ``stream`` output), the value of its last expression (``text/html``
from ``_repr_html_`` where the object has one, and ``text/plain``) and every Matplotlib figure it
leaves open (``image/png``, then closed). No Jupyter kernel is needed (the tests run the notebooks
the same way). The notebooks themselves set no Matplotlib backend: this runner uses Agg.
"""

from __future__ import annotations

import ast
import base64
import contextlib
import io
import json
import os
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _figures() -> list[dict]:
    import matplotlib.pyplot as plt

    out = []
    for num in plt.get_fignums():
        buf = io.BytesIO()
        plt.figure(num).savefig(buf, format="png", dpi=70)
        png = base64.b64encode(buf.getvalue()).decode()
        out.append({"output_type": "display_data", "metadata": {}, "data": {"image/png": png}})
    plt.close("all")
    return out


def _value(v) -> list[dict]:
    if v is None:
        return []
    data = {"text/plain": repr(v)}
    html = getattr(v, "_repr_html_", None)
    if callable(html):
        data["text/html"] = html()
    return [{"output_type": "display_data", "metadata": {}, "data": data}]


def run_cell(source: str, ns: dict, name: str) -> list[dict]:
    """Run one cell in ``ns``; returns its outputs (nbformat 4)."""
    tree = ast.parse(source, name)
    last = tree.body.pop() if tree.body and isinstance(tree.body[-1], ast.Expr) else None
    buf = io.StringIO()
    value = None
    with contextlib.redirect_stdout(buf):
        exec(compile(tree, name, "exec"), ns)  # noqa: S102 - the notebook's own code
        if last is not None:
            value = eval(compile(ast.Expression(last.value), name, "eval"), ns)  # noqa: S307
    outputs = []
    if buf.getvalue():
        outputs.append({"output_type": "stream", "name": "stdout", "text": buf.getvalue()})
    return outputs + _value(value) + _figures()


def run_notebook(path: Path, folder: Path) -> dict:
    """The notebook at ``path`` run in ``folder``, with fresh outputs."""
    import matplotlib

    matplotlib.use("Agg")
    doc = json.loads(Path(path).read_text(encoding="utf-8"))
    ns = {"__name__": "__main__"}
    cwd = os.getcwd()
    os.chdir(folder)
    try:
        n = 0
        for i, cell in enumerate(doc["cells"]):
            if cell["cell_type"] != "code":
                continue
            n += 1
            cell["outputs"] = run_cell("".join(cell["source"]), ns, f"{Path(path).name}[{i}]")
            cell["execution_count"] = n
    finally:
        os.chdir(cwd)
    return doc


def store(path: Path) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        doc = run_notebook(path, Path(tmp))
    Path(path).write_text(json.dumps(doc, indent=1, ensure_ascii=False) + "\n", encoding="utf-8")


if __name__ == "__main__":
    for p in sys.argv[1:] or sorted(HERE.glob("*.ipynb")):
        store(Path(p))
        print("stored", p)
