"""The run dataset's speed paths keep its guarantees: a part it wrote is read back from memory
only while the file's bytes are the ones it wrote (an edited or replaced part is checked again),
and the meta record of a run shares, read-only, the arrays of an estimator's options."""

import dataclasses
import struct

import numpy as np
import pandas as pd
import pytest

from turbotrack.batch.dataset import RunDataset

COLS = ["run", "noise_seed", "status", "error", "wall_s", "x"]


def _ds(folder, identity="batch-a"):
    ds = RunDataset(folder, COLS, identity)
    ds.prepare()
    for i in range(5):
        ds.write({"run": i, "noise_seed": 10 + i, "status": "ok", "error": "", "x": i / 7})
    return ds


def test_read_back_parses_nothing_it_wrote_and_equals_a_cold_read(tmp_path, monkeypatch):
    ds = _ds(tmp_path)
    cold = RunDataset(tmp_path, COLS, "batch-a").read(5)  # a fresh process's view: parsed
    parsed = []
    real = RunDataset._check
    monkeypatch.setattr(RunDataset, "_check", lambda s, d, r: parsed.append(r) or real(s, d, r))
    warm = ds.read(5)
    assert parsed == []
    pd.testing.assert_frame_equal(warm, cold)
    assert warm["x"].tolist() == [i / 7 for i in range(5)]


def test_an_edited_or_replaced_part_is_checked_again(tmp_path):
    ds = _ds(tmp_path)
    p1, p3 = (ds.folder / f"part-{i:08d}.parquet" for i in (1, 3))
    value = struct.pack("<d", 1 / 7)
    flipped = p1.read_bytes().replace(value, bytes([value[0] ^ 1]) + value[1:])
    assert flipped != p1.read_bytes()
    p1.write_bytes(flipped)  # same size, same file: its checksum no longer matches
    other = RunDataset(tmp_path / "o", COLS, "batch-a")  # the same batch, another writer
    other.prepare()
    other.write({"run": 3, "noise_seed": 13, "status": "ok", "error": "", "x": 99.0})
    p3.write_bytes((other.folder / p3.name).read_bytes())
    df = ds.read(5)
    assert df["run"].tolist() == [0, 2, 3, 4]
    assert df.loc[df["run"] == 3, "x"].item() == 99.0


def test_run_meta_shares_option_arrays_read_only():
    from turbotrack.simulation.runner import _plain

    @dataclasses.dataclass(frozen=True)
    class Model:
        A: np.ndarray
        names: tuple = ("a", "b")

    @dataclasses.dataclass(frozen=True)
    class Config:
        kind: str
        options: tuple = ()
        sensors: list = dataclasses.field(default_factory=list)

    A = np.arange(6.0).reshape(2, 3)
    cfg = Config("KTF", (("linear_model", Model(A)), ("q", 1e-3)), ["N1", {"T5": [1, 2]}])
    got, ref = _plain(cfg), dataclasses.asdict(cfg)
    assert got.keys() == ref.keys() and got["kind"] == "KTF"
    lm, lm_ref = got["options"][0][1], ref["options"][0][1]
    assert np.array_equal(lm["A"], lm_ref["A"]) and lm["names"] == lm_ref["names"]
    assert got["options"][1] == ref["options"][1] and got["sensors"] == ref["sensors"]
    assert got["sensors"][1] is not cfg.sensors[1]  # containers rebuilt, as asdict does
    assert np.shares_memory(lm["A"], A) and not lm["A"].flags.writeable
    with pytest.raises(ValueError):
        lm["A"][0, 0] = 1.0
    assert A.flags.writeable  # the shared model itself is untouched
