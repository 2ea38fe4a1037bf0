"""The example notebooks (examples/*.ipynb): stored with their outputs (the docs site renders
them), set no Matplotlib backend, and run top to bottom here the way a kernel would show them
(examples/execute_notebooks.py: printed text, the last expression's rich display, the figures),
giving the same kinds of output as the stored ones. The Monte Carlo notebook runs a shortened
batch here (the stored one has 40 runs)."""

import importlib.util
import json
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))


def _runner():
    spec = importlib.util.spec_from_file_location(
        "execute_notebooks", EXAMPLES / "execute_notebooks.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _kinds(cell):
    return sorted(
        {o["output_type"] + ":" + ",".join(sorted(o.get("data", {}))) for o in cell["outputs"]}
    )


def test_there_are_three_notebooks():
    assert {p.stem for p in NOTEBOOKS} >= {
        "bring_your_own_engine",
        "linearize_and_design",
        "montecarlo",
    }


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_and_matches_its_stored_outputs(nb, tmp_path, monkeypatch):
    monkeypatch.setenv("TURBOTRACK_EXAMPLE_RUNS", "4")
    stored = json.loads(nb.read_text(encoding="utf-8"))
    assert stored["nbformat"] == 4
    code = [c for c in stored["cells"] if c["cell_type"] == "code"]
    assert len(code) >= 2
    assert all(c["outputs"] for c in code), f"{nb.name}: a code cell stored without outputs"
    assert any("image/png" in o.get("data", {}) for c in code for o in c["outputs"])
    assert not any("matplotlib.use" in "".join(c["source"]) for c in code)  # no forced backend
    fresh = _runner().run_notebook(nb, tmp_path)
    fresh_code = [c for c in fresh["cells"] if c["cell_type"] == "code"]
    for i, (a, b) in enumerate(zip(code, fresh_code)):
        assert _kinds(a) == _kinds(b), (nb.name, i)
    assert list(tmp_path.glob("*.png")), "the notebook saves its figures"
