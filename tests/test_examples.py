"""The example notebooks (examples/*.ipynb) run top to bottom: each code cell is executed in
order in one namespace, in a fresh folder (the notebooks are stored without outputs; running them
needs no Jupyter kernel). The Monte Carlo notebook runs a shortened batch here."""

import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def test_there_are_three_notebooks():
    assert {p.stem for p in NOTEBOOKS} >= {
        "bring_your_own_engine",
        "linearize_and_design",
        "montecarlo",
    }


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(nb, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TURBOTRACK_EXAMPLE_RUNS", "4")
    doc = json.loads(nb.read_text(encoding="utf-8"))
    assert doc["nbformat"] == 4
    ns = {"__name__": "__main__"}
    n = 0
    for i, cell in enumerate(doc["cells"]):
        if cell["cell_type"] != "code":
            continue
        assert not cell.get("outputs"), f"{nb.name} cell {i} is stored with outputs"
        exec(compile("".join(cell["source"]), f"{nb.name}[{i}]", "exec"), ns)  # noqa: S102
        n += 1
    assert n >= 2
    assert list(tmp_path.glob("*.png")), "the notebook saves its figures"
