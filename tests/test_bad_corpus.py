"""The bad-input corpus (tests/data/bad/cases.toml): every case ends in one line that names the
field or the reason, with its exit status, and never a traceback."""

import tomllib
from pathlib import Path

import pytest

from turbotrack.cli import main

BAD = Path(__file__).parent / "data" / "bad"
CASES = tomllib.loads((BAD / "cases.toml").read_text(encoding="utf-8"))["case"]


def _fill(text, out):
    return text.replace("{bad}", str(BAD)).replace("{out}", str(out))


def test_the_corpus_covers_every_file():
    used = {Path(a).name for c in CASES for a in c["argv"] if a.startswith("{bad}/")}
    files = {p.name for p in BAD.glob("*.toml") if p.name != "cases.toml"}
    assert files <= used, f"corpus files without a case: {sorted(files - used)}"


@pytest.mark.parametrize("case", CASES, ids=[" ".join(c["argv"])[:70] for c in CASES])
def test_bad_input_gives_its_message(case, tmp_path, capsys):
    argv = [_fill(a, tmp_path / "out") for a in case["argv"]]
    try:
        code = main(argv)
    except SystemExit as exc:  # argparse's own usage errors
        code = exc.code
    cap = capsys.readouterr()
    err = cap.err
    assert "Traceback" not in err and "Traceback" not in cap.out
    assert code == case["status"], err
    assert _fill(case["message"], tmp_path / "out") in err, err
    lines = [ln for ln in err.splitlines() if "error" in ln or "invalid" in ln]
    assert lines, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
