"""The paper study: metrics (unit tests on synthetic signals), `turbotrack paper --quick` (structure
and values of metrics.json, claims recomputed from the numbers, figures) and the report in a real
headless browser (Debian's chromium; the test fails, not skips, when it is missing)."""

from __future__ import annotations

import csv
import json
import math
import os
import re
import shutil
import subprocess
import time

import numpy as np
import pytest

from turbotrack.study import metrics as M

EXPERIMENTS = ("P1", "P2", "P3", "P4", "P5", "P6")
LOOPS = ("open_loop", "closed_loop")
FILTERS = ("KTF", "CTF")
CHROMIUM = "/usr/bin/chromium"


# ----------------------------------------------------------------------------- metrics (unit)
def test_thrust_error_pct():
    e = M.thrust_error_pct([101.0, 99.0, 100.0], [100.0, 100.0, 100.0])
    assert np.allclose(e, [1.0, -1.0, 0.0])


def test_plateaus():
    assert M.plateaus([5, 10], 20.0) == [(0.0, 5.0), (5.0, 10.0), (10.0, 20.0)]
    assert M.plateaus([10, 5, 5, 25], 20.0) == [(0.0, 5.0), (5.0, 10.0), (10.0, 20.0)]


def test_steady_errors_piecewise_constant():
    t = np.arange(0, 15.0 + 1e-9, 0.02)
    e = np.where(t < 5, 0.0, np.where(t < 10, 0.3, -0.2))
    e = e + np.where((t >= 5) & (t < 5.5), 5.0, 0.0)  # a transient that must not count
    ss = M.steady_errors(t, e, [5.0, 10.0])
    assert len(ss) == 3
    assert ss == pytest.approx([0.0, 0.3, -0.2], abs=1e-12)


def test_steady_error_window_is_last_second():
    t = np.arange(0, 4.0 + 1e-9, 0.02)
    e = t.copy()  # mean of t over [1, 2) is 1.49 (samples)
    ss = M.steady_errors(t, e, [2.0], t_end=4.0)
    assert ss[0] == pytest.approx(np.mean(t[(t >= 1 - 1e-9) & (t < 2 - 1e-9)]))
    assert ss[1] == pytest.approx(np.mean(t[t >= 3 - 1e-9]))


def test_peak_error_skips_startup():
    t = np.arange(0, 10.0, 0.02)
    e = np.zeros_like(t)
    e[t < 0.5] = 9.0
    e[np.argmin(abs(t - 4.0))] = -0.7
    assert M.peak_error(t, e) == pytest.approx(0.7)
    assert M.peak_error(t, e, t0=0.0) == pytest.approx(9.0)


def test_settling_time_exponential():
    dt, tau, a = 0.001, 0.5, 0.2
    t = np.arange(0, 20.0, dt)
    e = np.where(t < 5, 0.0, 0.1 + a * np.exp(-(t - 5) / tau))
    ts = M.settling_time(t, e, 5.0, 20.0, final=0.1, band=0.02)
    assert ts == pytest.approx(tau * math.log(a / 0.02), abs=2 * dt)
    # a step the error never leaves the band for settles at once; one still moving is NaN
    assert M.settling_time(t, np.zeros_like(t), 5.0, 20.0) == 0.0
    assert math.isnan(M.settling_time(t, t, 5.0, 20.0, final=0.0))
    st = M.settling_times(t, e, [5.0])
    assert len(st) == 1 and st[0] == pytest.approx(tau * math.log(a / 0.02), abs=2 * dt)


def test_noise_std_and_ratio():
    rng = np.random.default_rng(0)
    t = np.arange(0, 20.0, 0.02)
    e = np.where(t < 10, 0.0, 1.0) + 0.05 * rng.standard_normal(t.size)
    s = M.noise_std(t, e, [10.0])
    assert len(s) == 2
    assert s == pytest.approx([0.05, 0.05], rel=0.2)
    assert M.noise_ratio([0.2, 0.4], [0.1, 0.2]) == pytest.approx(2.0)
    assert math.isnan(M.noise_ratio([0.1], [0.0]))


def test_tracking_rms_and_oscillations():
    y = np.full(100, 1000.0)
    ym = y - np.where(np.arange(100) % 2 == 0, 1.0, -1.0)  # +-1 on a design value of 500
    assert M.tracking_rms_pct(y, ym, 500.0) == pytest.approx(0.2)
    t = np.linspace(0, 10, 100)
    assert M.tracking_rms_pct(y, ym * 0 + y, 500.0, t) == 0.0
    assert M.oscillation_count([0, 1, 2, 1, 0, 1]) == 2
    assert M.oscillation_count([0, 1, 2, 3]) == 0


def test_overshoot():
    t = np.arange(0, 10.0, 0.1)
    true = np.where(t < 5, 0.0, -1.0)
    est = np.where(t < 5, 0.0, -1.0)
    est[(t > 6) & (t < 6.5)] = -1.5  # 50 % beyond the -1 step
    assert M.overshoot_pct(est, true, t, [5.0]) == pytest.approx(50.0)
    assert M.overshoot_pct(true, true, t, [5.0]) == 0.0


def test_finite_or_none():
    d = M.finite_or_none({"a": [1.0, float("nan")], "b": np.float64(2.0), "c": np.inf})
    assert d == {"a": [1.0, None], "b": 2.0, "c": None}


# ----------------------------------------------------------------------------- the quick study
@pytest.fixture(scope="module")
def quick_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    from turbotrack import cli

    choices = cli.build_parser()._subparsers._group_actions[0].choices
    t = time.perf_counter()
    if "paper" in choices:
        rc = cli.main(["paper", "--quick", "--out", str(out)])
    else:  # until the CLI carries the subcommand (see test_cli_has_paper)
        from turbotrack.study.paper import paper_command

        rc = paper_command(str(out), quick=True, progress=False)
    wall = time.perf_counter() - t
    return {
        "rc": rc,
        "out": out,
        "wall": wall,
        "metrics": json.loads((out / "metrics.json").read_text()),
        "claims": json.loads((out / "claims.json").read_text()),
    }


def test_cli_has_paper():
    from turbotrack import cli

    choices = cli.build_parser()._subparsers._group_actions[0].choices
    assert "paper" in choices, "cli.py lacks the `paper` subcommand"


def test_quick_study_runs(quick_study):
    assert quick_study["rc"] == 0
    assert quick_study["wall"] < 60.0, f"quick study took {quick_study['wall']:.1f} s"
    out = quick_study["out"]
    for name in ("metrics.json", "metrics.csv", "claims.json", "report.html"):
        assert (out / name).stat().st_size > 0, name
    pngs = sorted(out.glob("fig_*.png"))
    svgs = sorted(out.glob("fig_*.svg"))
    # the six figures of the paper, the P6 trade-off, the fan and HPC maps, the realistic P2
    # and the two settings side by side, with their data
    assert len(pngs) == 11 and len(svgs) == 11
    assert {p.stem for p in pngs} >= {
        "fig_map_fan",
        "fig_map_hpc",
        "fig_settings",
        "fig_p2_realistic",
    }
    import pandas as pd

    # the trade-off: the quick sweep's 4 points and the reference CTF (and the matched KTF where
    # t90 could be matched; under the realistic law's T5 limit it may not: P6.matched.not_matched)
    for p in pngs:
        series = pd.read_parquet(p.with_suffix(".parquet"))
        assert list(series.columns) == ["panel", "panel_label", "series", "x", "y"]
        assert len(series) >= (5 if "tradeoff" in p.stem else 51) and series["y"].notna().any(), p
        unnamed = series.loc[series["series"].str.fullmatch(r"line \d+"), "panel_label"]
        assert unnamed.empty, (p.stem, sorted(set(unnamed)))  # every series named
    p6 = pd.read_parquet(out / "fig_p6_sensor_noise.parquet")
    assert {"F_KTF (estimate) (0.5 s average)", "F_e (true, raw)"} <= set(p6["series"])
    import matplotlib.image as mpimg

    for p in pngs:
        img = mpimg.imread(p)
        assert img.shape[0] > 300 and img.shape[1] > 600, p
        assert float(np.std(img)) > 0.01, f"{p} looks blank"
    for s in svgs:
        text = s.read_text()
        assert text[:200].lstrip().startswith(("<?xml", "<svg"))
        # the labels as text (selectable; figures.SVG_RC), not glyph outlines
        assert "<text" in text and "DejaVu Sans" in text and 'id="DejaVuSans-' not in text, s


def _finite(v):
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def test_metrics_structure_and_ranges(quick_study):
    import turbotrack
    from turbotrack.engine.model import EngineModel

    doc = quick_study["metrics"]
    assert doc["version"] == turbotrack.__version__
    assert re.fullmatch(r"[0-9a-f]{64}", doc["engine"]["sha256"])
    assert doc["engine"]["sha256"] == EngineModel().definition.sha256
    assert doc["quick"] is True
    assert set(doc["seeds"]) >= {"P1", "P2", "P5", "P6"}
    assert all(isinstance(v, int) for v in doc["seeds"].values())
    assert doc["sensor_noise_P6"] == {"kind": "uniform", "amplitude": 0.005}
    assert set(doc["settings"]) == {"ideal", "realistic", "realistic_lean"}
    assert doc["onboard_fidelity"] == {"realistic": "informed", "realistic_lean": "lean"}
    # the ideal setting: the real engine is the onboard model
    ideal, real, lean = doc["ideal"], doc["realistic"], doc["realistic_lean"]
    assert ideal["onboard_model"]["is_real_engine"] and ideal["real_engine"]["effects"] == []
    # the realistic one: reference-real with every effect on, an informed onboard model, flow
    # wear; realistic_lean the same with the lean onboard model
    from turbotrack.engine.effects import EFFECTS, FIDELITY, LEAN_OFF

    assert real["real_engine"]["effects"] == sorted(EFFECTS)
    assert lean["real_engine"] == real["real_engine"]
    assert not real["onboard_model"]["is_real_engine"]
    assert real["onboard_model"]["fidelity"] == "informed"
    assert real["onboard_model"]["effects"] == sorted(set(EFFECTS) - set(FIDELITY["informed"]))
    assert lean["onboard_model"]["effects"] == sorted(set(EFFECTS) - set(LEAN_OFF))
    assert real["onboard_model"]["sha256"] != real["real_engine"]["sha256"]
    assert lean["onboard_model"]["sha256"] != real["onboard_model"]["sha256"]
    assert set(real["flow_wear"]) == {"fan_flow", "hpc_flow"}
    assert any(abs(v) > 1e-4 for v in real["scatter"].values())
    # the mismatch is real: the healthy design point is no longer estimated exactly
    for f in FILTERS:
        assert abs(real["P1"]["open_loop"][f]["steady_error_pct"][0]) > 0.01
    # sanity ranges (finite, not diverged): the realistic transients (P5) peak at several %
    for setting, bound, peak in (
        ("ideal", 1.0, 2.0),
        ("realistic", 3.0, 10.0),
        ("realistic_lean", 3.0, 10.0),
    ):
        _check_ranges(doc[setting], bound, peak)
    m = ideal
    # the ideal noise-free runs: no sensor declared failed (the model is the engine)
    for ex in ("P1", "P2", "P5"):
        for f in FILTERS:
            assert m[ex]["open_loop"][f]["sensor_faults_declared"] == []
    # the healthy plateau of the noise-free design-point runs: both filters exact to 1e-3 %
    for f in FILTERS:
        assert abs(m["P1"]["open_loop"][f]["steady_error_pct"][0]) < 1e-3
    # the CTF tracks the measured outputs (P4) to well under a percent
    for s, v in m["P4"]["open_loop"]["CTF"]["tracking_rms_pct"].items():
        assert _finite(v) and v < 0.5, s
    # the realistic control law: at H 5 km, Ma 1 (T2 about 307 K) the physical N1 cap holds
    # the engine below the design corrected speed (P2 is truly off design); at sea level the
    # degraded engine meets its T5 limit and loses thrust
    assert doc["control_law"] == "realistic"
    for op in m["P2"]["operating_point"]:
        assert op["N1c"] < 0.99 and op["T2_K"] > 300.0
        assert op["active_limiter"] in ("N1 limit", "T5 limit")  # on its limits, not the schedule
    assert all(op["N1c"] <= 1.0 + 1e-6 for op in m["P1"]["operating_point"])
    assert m["P1"]["open_loop"]["run"]["true_thrust_change_pct"][-1] < 0
    # P6 has noise, P1 none: the noise is what makes the difference
    for f in FILTERS:
        assert "noise_std_pct" not in m["P1"]["open_loop"][f]
    assert _finite(m["P6"]["open_loop"]["noise_ratio_ctf_ktf"])


def _check_ranges(m, bound, peak):
    for ex in EXPERIMENTS:
        n_plateaus = len(m[ex]["plateaus"])
        assert n_plateaus == len(m[ex]["events_s"]) + 1 == 5
        for loop in LOOPS:
            for f in FILTERS:
                d = m[ex][loop][f]
                ss = d["steady_error_pct"]
                assert isinstance(ss, list) and len(ss) == n_plateaus, (ex, loop, f)
                # P5's plateaus are transients (quick: its PLA-40 plateau lasts 3 s, inside the
                # KTF's excursion, -3.1 % with the informed onboard model): the peak bounds them
                lim = peak if "transient_peak_error_pct" in d else bound
                assert all(_finite(v) and abs(v) < lim for v in ss), (ex, loop, f, ss)
                if "view_of" not in m[ex]:  # P3 and P4 are views of P1
                    assert isinstance(d["sensor_faults_declared"], list)
                assert _finite(d["peak_error_pct"]) and 0 <= d["peak_error_pct"] < peak
                assert d["peak_error_pct"] >= max(abs(v) for v in ss[1:]) - 1e-9
                if ex == "P6":
                    assert _finite(d["noise_std_pct"]) and 1e-4 < d["noise_std_pct"] < 1.0


def test_claims_are_computed_from_the_numbers(quick_study):
    from turbotrack.study.claims import (
        CTF_BIAS_MAX_PCT,
        CTF_KTF_FACTOR,
        KTF_BIAS_MIN_PCT,
        evaluate_claims,
    )

    doc, cc = quick_study["metrics"], quick_study["claims"]
    assert [x["id"] for x in cc["claims"]] == [1, 2, 3, 4, 5]
    for x in cc["claims"]:  # one verdict per claim and setting
        assert set(x["verdicts"]) == {"ideal", "realistic", "realistic_lean"}
        assert all(
            v in ("holds", "does not hold", "not settled", "not measurable")
            for v in x["verdicts"].values()
        )
    for setting in ("ideal", "realistic", "realistic_lean"):
        c = cc["settings"][setting]
        for x in c["claims"]:
            assert x["verdict"] in ("holds", "does not hold", "not settled", "not measurable")
            assert x["rule"] and set(x["loops"]) == set(LOOPS)
            assert cc["claims"][x["id"] - 1]["verdicts"][setting] == x["verdict"]
        # the claims file is what the rules give on the metrics file
        again = json.loads(json.dumps(M.finite_or_none(evaluate_claims(doc[setting]))))
        assert [x["verdict"] for x in again["claims"]] == [x["verdict"] for x in c["claims"]]
    m, c = doc["ideal"], cc["settings"]["ideal"]
    # claim 2 by hand from the metrics, open loop
    k = m["P2"]["open_loop"]["KTF"]["steady_error_pct"][-1]
    t = m["P2"]["open_loop"]["CTF"]["steady_error_pct"][-1]
    expect = (
        "holds"
        if abs(k) > KTF_BIAS_MIN_PCT
        and abs(t) <= CTF_BIAS_MAX_PCT
        and abs(t) <= abs(k) / CTF_KTF_FACTOR
        else "does not hold"
    )
    c2 = c["claims"][1]["loops"]["open_loop"]
    # an unsettled plateau is judged at its value and its extrapolation: 'not settled' when they
    # disagree (the quick study's 2 s plateaus against the KTF's 34 s slowest mode)
    assert c2["verdict"] == expect or (
        c2["numbers"]["unsettled"] and c2["verdict"] == "not settled"
    )
    assert c["claims"][1]["control_law"] == m["P2"]["control_law"] == "realistic"
    assert "realistic control law" in c["claims"][1]["verdict_text"]
    assert c2["numbers"]["KTF_last_steady_pct"] == pytest.approx(k)
    # changing the numbers changes the verdict (the rule is not a constant)
    import copy

    fake = copy.deepcopy(m)
    # claim 5 is judged at matched response time (P6.matched), open loop only (a matched pair
    # by hand: under the realistic law the quick sweep may not match, P6.matched.not_matched)
    pair = {"t90_s": 1.6, "noise_std_pct": 0.1, "window_is_5tau": True, "weight": 1e-4}
    fake["P6"]["matched"] = {"reference_CTF": pair, "matched_KTF": pair, "ratio_ctf_ktf": 1.0}
    c5 = evaluate_claims(fake)["claims"][4]
    assert c5["loops"]["closed_loop"]["verdict"] == "not measurable"
    fake["P6"]["matched"]["ratio_ctf_ktf"] = 3.0
    assert evaluate_claims(fake)["claims"][4]["loops"]["open_loop"]["verdict"] == "does not hold"
    fake["P6"]["matched"]["ratio_ctf_ktf"] = 1.0
    assert evaluate_claims(fake)["claims"][4]["loops"]["open_loop"]["verdict"] == "holds"
    # without it, the default-weight ratio of each loop
    del fake["P6"]["matched"]
    for f in ("KTF", "CTF"):  # settled plateaus (the quick ones are not, for the KTF)
        fake["P6"]["open_loop"][f]["steady_settled"] = [True] * 5
    fake["P6"]["open_loop"]["KTF"]["noise_std_pct"] = 0.1
    fake["P6"]["open_loop"]["CTF"]["noise_std_pct"] = 0.1
    assert evaluate_claims(fake)["claims"][4]["loops"]["open_loop"]["verdict"] == "holds"
    fake["P6"]["open_loop"]["CTF"]["noise_std_pct"] = 1.0
    assert evaluate_claims(fake)["claims"][4]["loops"]["open_loop"]["verdict"] == "does not hold"
    fake["P6"]["open_loop"]["CTF"]["noise_std_pct"] = None
    assert evaluate_claims(fake)["claims"][4]["loops"]["open_loop"]["verdict"] == "not measurable"


def test_quick_verdicts_say_not_settled(quick_study):
    """The quick study's runs are too short for the KTF (2 s plateaus, a 34 s slowest mode): the
    verdict table itself (claims.json's rows and the report's first table) says 'not settled'
    where they are, with what is too short."""
    rows = quick_study["claims"]["claims"]
    unsettled = [
        (r["id"], st) for r in rows for st, v in r["verdicts"].items() if v == "not settled"
    ]
    assert (1, "ideal") in unsettled, unsettled
    for i, st in unsettled:
        text = rows[i - 1]["verdict_texts"][st]
        assert text.startswith("not settled (") and "runs too short to judge: " in text
    html = (quick_study["out"] / "report.html").read_text()
    part = html.split("verdicts in each setting</h2>", 1)[1]
    table = part.split("</table>", 1)[0]
    assert table.count('class="unsettled">not settled') == len(unsettled)
    assert "runs too short to judge" in table
    assert "the runs are too short to judge the claim" in part.split("<h2>", 1)[0]


def test_metrics_csv(quick_study):
    with open(quick_study["out"] / "metrics.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert rows and set(rows[0]) == {
        "setting",
        "experiment",
        "loop",
        "filter",
        "metric",
        "plateau",
        "value",
        "text",
    }
    for r in rows:  # tidy: a number in value, or text in its own column
        assert r["value"] == "" or r["text"] == ""
        if r["value"]:
            float(r["value"])
    for setting in ("ideal", "realistic"):
        ss = [
            r
            for r in rows
            if r["setting"] == setting
            and r["experiment"] == "P2"
            and r["loop"] == "open_loop"
            and r["filter"] == "KTF"
            and r["metric"] == "steady_error_pct"
        ]
        vals = quick_study["metrics"][setting]["P2"]["open_loop"]["KTF"]["steady_error_pct"]
        assert [float(r["value"]) for r in ss] == pytest.approx(vals, rel=1e-6, abs=1e-12)


# ----------------------------------------------------------------------------- the browser
def test_report_in_headless_chromium(quick_study, tmp_path):
    assert os.path.isfile(CHROMIUM) and os.access(CHROMIUM, os.X_OK), (
        f"{CHROMIUM} is missing: apt-get install -y chromium (Debian's package)"
    )
    report = quick_study["out"] / "report.html"
    text = report.read_text()
    n_img = len(re.findall(r"<img\b", text))
    n_tab = len(re.findall(r"<table\b", text))
    # six paper figures, the P6 trade-off, two maps, the realistic P2 and the settings figure
    assert n_img == 11 and n_tab > 10
    assert "realistic setting" in text and "verdict: realistic" in text
    assert 'src="http' not in text and 'href="http' not in text  # self-contained
    profile = tmp_path / "chromium-profile"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
        f"--user-data-dir={profile}",
        "--virtual-time-budget=5000",
        "--dump-dom",
        report.resolve().as_uri(),
    ]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr[-2000:]
    mt = re.search(r'<p id="load-summary"([^>]*)>', p.stdout)
    assert mt, "no load summary in the dumped DOM"
    attrs = dict(re.findall(r'data-([a-z-]+)="(\d+)"', mt.group(1)))
    assert attrs, f"the page's script did not run: {mt.group(0)}"
    assert int(attrs["images-total"]) == n_img
    assert int(attrs["images-loaded"]) == n_img, attrs
    assert int(attrs["tables-total"]) == n_tab
    assert int(attrs["tables-filled"]) == n_tab, attrs
    shutil.rmtree(profile, ignore_errors=True)


def test_claim5_at_matched_response_time(quick_study):
    """The sweep runs the experiments' control law; the KTF tuned to the CTF's t90 within 10 %
    (or why it could not be, and then claim 5 is not measurable), noise measured over stationary
    windows, the trade-off sweep monotone: a faster setting of a filter passes more noise."""
    real = quick_study["metrics"]["realistic"]["P6"]["matched"]
    m = quick_study["metrics"]["ideal"]["P6"]["matched"]
    law = quick_study["metrics"]["ideal"]["P6"]["control_law"]
    assert m["definition"]["control_law"] == real["definition"]["control_law"] == law
    assert all(p["control_law"] == law for ps in m["sweep"].values() for p in ps)
    ref, k = m["reference_CTF"], m["matched_KTF"]
    assert ref["weight"] == 2000.0 and real["reference_CTF"]["weight"] == 2000.0
    c5 = quick_study["claims"]["settings"]["ideal"]["claims"][4]
    if k is None:  # not matchable: said why, and not judged
        assert m["not_matched"] and m["ratio_ctf_ktf"] is None
        assert c5["verdict"] == "not measurable" and "t90 not matched" in c5["verdict_text"]
    else:
        # the realistic setting runs the ideal setting's matched weights
        assert real["matched_KTF"]["weight"] == pytest.approx(k["weight"])
        assert real["ratio_ctf_ktf"] == pytest.approx(
            real["reference_CTF"]["noise_std_pct"] / real["matched_KTF"]["noise_std_pct"]
        )
        assert 1.0 < ref["t90_s"] < 3.0
        assert abs(k["t90_s"] / ref["t90_s"] - 1.0) <= 0.10
        assert m["ratio_ctf_ktf"] == pytest.approx(ref["noise_std_pct"] / k["noise_std_pct"])
    for kind, pts in m["sweep"].items():
        good = sorted(
            (p for p in pts if p["error"] is None and p["t90_s"]), key=lambda p: p["t90_s"]
        )
        noise = [p["noise_std_pct"] for p in good]
        assert noise == sorted(noise, reverse=True), (kind, noise)
    from turbotrack.study.matched import t90

    t = np.arange(0.0, 10.0, 0.02)
    true = np.where(t < 2.0, 100.0, 90.0)
    est = np.where(t < 2.0, 100.0, 90.0 + 10.0 * np.exp(-(t - 2.0) / 0.5))
    assert t90(t, est, true) == pytest.approx(0.5 * np.log(10.0), abs=0.021)


def test_matched_point_on_another_engine():
    """The claim-5 sweep's scenarios follow the engine's health names (hbtf has an LPC)."""
    from turbotrack import EngineModel
    from turbotrack.study import matched as MT

    e = EngineModel("hbtf")
    p = MT.point(e, "CTF", 2000.0, amplitude=0.005, seed=6, noise_kind="uniform", max_run_s=10.0)
    assert p["error"] is None and p["t90_s"] > 0 and p["noise_std_pct"] > 0


def test_quick_study_on_an_existing_cluster(quick_study, tmp_path):
    """``paper --scheduler ADDRESS``: the runs and the sweep on a cluster started elsewhere (its
    workers need not see the output folder: the figures are drawn here); every metric and
    claim equals the local-cluster study's."""
    from dask.distributed import LocalCluster

    from turbotrack import cli

    out = tmp_path / "remote"
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as cluster:
        argv = ["paper", "--quick", "--scheduler", cluster.scheduler_address, "--out", str(out)]
        assert cli.main([*argv, "--no-progress"]) == 0
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["timing"]["scheduler"] == "remote" and doc["timing"]["workers"] == 2

    def untimed(d):  # each run's wall time and real-time factor are the machine's
        if isinstance(d, dict):
            return {k: untimed(v) for k, v in d.items() if k not in ("wall_s", "realtime_factor")}
        return [untimed(v) for v in d] if isinstance(d, list) else d

    for setting in ("ideal", "realistic", "realistic_lean"):
        assert untimed(doc[setting]) == untimed(quick_study["metrics"][setting]), setting
    assert json.loads((out / "claims.json").read_text()) == quick_study["claims"]
    assert (out / "fig_p2_off_design.png").stat().st_size > 10_000
    assert (out / "report.html").exists()
