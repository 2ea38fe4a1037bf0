"""Saving a laid-out figure draws it once per file, and the files are the same bytes as
matplotlib's own two-draw save (simulation.files.layout_done)."""

import hashlib

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from figure_draws import count_draws  # noqa: E402

from turbotrack.simulation.files import layout_done, save_figure  # noqa: E402


def _figure():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 30.0, 1501)
    fig, axs = plt.subplots(2, 2, figsize=(9, 5), sharex=True)
    for k, a in enumerate(axs.ravel()):
        a.plot(t, np.sin(t * (k + 1)) + 0.01 * rng.standard_normal(t.size), label="y")
        a.axvline(10.0, ls=":")
        a.text(10.0, 1.01, "event", transform=a.get_xaxis_transform(), ha="center")
        a.legend(loc="lower left")
    fig.suptitle("test")
    fig.tight_layout()
    return fig


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_one_draw_per_file_and_the_same_bytes(tmp_path, monkeypatch):
    matplotlib.rcParams["svg.hashsalt"] = "turbotrack"
    svg_kw = {"metadata": {"Date": None}}
    ref = _figure()  # matplotlib's own save: the placeholder engine kept, two draws a file
    ref.savefig(tmp_path / "ref.png", dpi=100)
    ref.savefig(tmp_path / "ref.svg", **svg_kw)
    plt.close(ref)

    draws = count_draws(monkeypatch)
    fig = _figure()
    save_figure(fig, tmp_path / "one.png", dpi=100)
    save_figure(fig, tmp_path / "one.svg", **svg_kw)
    plt.close(fig)
    assert len(draws) == 2, draws  # before layout_done: four (a layout draw before each)
    assert _digest(tmp_path / "one.png") == _digest(tmp_path / "ref.png")
    assert _digest(tmp_path / "one.svg") == _digest(tmp_path / "ref.svg")


def test_a_real_layout_engine_is_kept():
    fig = plt.figure(layout="constrained")
    layout_done(fig)
    assert fig.get_layout_engine() is not None  # constrained layout needs its draw
    plt.close(fig)
