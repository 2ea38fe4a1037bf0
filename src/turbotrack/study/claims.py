"""The paper's five claims, each judged from the measured metrics by a stated rule.

:func:`evaluate_claims` takes the metrics document (``metrics.json`` as a dict: experiment id ->
loop -> filter -> metrics) and returns, for each claim, the rule, the numbers it used and a verdict
per loop mode ('holds' / 'does not hold' / 'not measurable'), and an overall verdict: 'holds' when
it holds in every loop mode where it is measurable, 'does not hold' when it fails in any,
'not measurable' when no loop mode could be judged. Nothing is copied from the paper: every
verdict is recomputed from the numbers.
"""

from __future__ import annotations

import math

HOLDS, FAILS, NA = "holds", "does not hold", "not measurable"
#: the paper's two setups: the estimate outside the control loop, and closing it (thrust control)
CONTROL_LOOPS = ("open_loop", "closed_loop")

# thresholds of the rules (percent)
DESIGN_BAND_PCT = 0.02  # claim 1: both filters' |steady error| within the settling band
KTF_BIAS_MIN_PCT = 0.005  # claim 2: the KTF keeps an error above this on the last plateau
CTF_BIAS_MAX_PCT = 0.02  # claim 2: the CTF's is at most this, and at most KTF / 10
CTF_KTF_FACTOR = 10.0
TRACKING_MAX_PCT = 0.05  # claim 3: RMS tracking residual of every sensor (1/10 of P6's noise)
TRANSIENT_PEAK_MAX_PCT = 0.5  # claim 4: CTF's max |e_F| through the transients
PLATEAU_MAX_PCT = 0.02  # claim 4: CTF's |steady error| on every plateau after a transient
NOISE_RATIO_RANGE = (0.5, 2.0)  # claim 5: CTF / KTF noise std within a factor 2

CLAIMS = {
    1: "At the design point the KTF and the CTF estimate thrust about equally well.",
    2: "Off design the KTF keeps a steady-state thrust error; the CTF does not.",
    3: "The CTF's tuner estimates oscillate and need not equal the true health deltas, but the "
    "measured outputs are tracked well.",
    4: "The CTF estimates thrust well through PLA, Mach and altitude transients.",
    5: "Both reject 0.5 % sensor noise about equally.",
}

RULES = {
    1: f"P1: for each filter, max |steady error| over the plateaus after the first event "
    f"<= {DESIGN_BAND_PCT} % (both within the settling band). The numbers say which plateaus "
    f"are settled (>= 5 slowest time constants of the filter); an unsettled one is judged as "
    f"it stands, a transient value.",
    2: f"P2, last plateau (all four degraded): |KTF steady error| > {KTF_BIAS_MIN_PCT} % and "
    f"|CTF steady error| <= {CTF_BIAS_MAX_PCT} % and <= |KTF| / {CTF_KTF_FACTOR:g}.",
    3: f"P4 (view of P1), CTF: RMS tracking residual (y_engine - y_model) / y_design of every sensor "
    f"<= {TRACKING_MAX_PCT} % (one tenth of P6's 0.5 % sensor noise). The tuner part is "
    f"reported (final estimate vs truth, reversals, overshoot), not judged: the claim says they "
    f"need not match.",
    4: f"P5, CTF: max |e_F| from the first transient to the end <= {TRANSIENT_PEAK_MAX_PCT} % and "
    f"|steady error| <= {PLATEAU_MAX_PCT} % on every plateau after a transient except the one "
    f"ending on the Mach ramp (not steady).",
    5: f"P6 at matched response time (speed control, the P6 noise): the CTF at the paper's "
    f"design weight and the KTF with its Q weight tuned to the same t90 (after the four -0.1 % "
    f"steps, |F_est - F_e| within 10 % of the true change); noise std of e_F over a stationary "
    f"window of 5 slowest time constants, CTF / KTF within [{NOISE_RATIO_RANGE[0]}, "
    f"{NOISE_RATIO_RANGE[1]}]. The closed loop is not judged (t90 not matched there); its "
    f"default-weight ratio (mean over plateaus) is reported. Without the matched comparison the "
    f"default-weight ratio of each loop is judged.",
}


NOTES = {
    2: "The study runs the realistic control law (physical N1 <= 100 % of design, T5 <= its "
    "design value). At H 5 km, Ma 1 (T2 about 307 K) the limits hold the engine at N1c about "
    "0.957 (metrics.json P2.operating_point), a non-dimensional point that is not the design "
    "one, so the design-point KTF keeps a bias (about 0.04 %) while the CTF's integral action "
    "removes it. Under the paper's own law (the corrected-speed schedule, law = 'paper') the "
    "engine would sit at the design corrected speed there, the design point in disguise, and "
    "the KTF's bias would almost vanish (0.1's P2).",
    5: "At the paper's design weights the CTF (error weight q_e = 2e3, slowest time constant "
    "0.54 s) tracks faster than the KTF (Q = R = 4e-6 I, slowest mode 34 s) and so passes more "
    "noise: comparing them as they come compares two points of two trade-off curves. The "
    "matched comparison (P6.matched in metrics.json, figure fig_p6_tradeoff) puts both at the "
    "same t90; the default-weight ratio stays in the numbers.",
}


def _finite(*vals) -> bool:
    return all(v is not None and isinstance(v, (int, float)) and math.isfinite(v) for v in vals)


def _get(metrics, ex, loop, f, key):
    try:
        return metrics[ex][loop][f][key]
    except (KeyError, TypeError):
        return None


def claim1(metrics, loop) -> tuple[str, dict]:
    nums = {}
    for f in ("KTF", "CTF"):
        ss = _get(metrics, "P1", loop, f, "steady_error_pct")
        after = [abs(v) for v in (ss or [])[1:] if _finite(v)]
        nums[f"{f}_max_abs_steady_pct"] = max(after) if after else None
        nums[f"{f}_peak_pct"] = _get(metrics, "P1", loop, f, "peak_error_pct")
        nums[f"{f}_plateaus_settled"] = _get(metrics, "P1", loop, f, "steady_settled")
    a, b = nums["KTF_max_abs_steady_pct"], nums["CTF_max_abs_steady_pct"]
    if not _finite(a, b):
        return NA, nums
    return (HOLDS if a <= DESIGN_BAND_PCT and b <= DESIGN_BAND_PCT else FAILS), nums


def claim2(metrics, loop) -> tuple[str, dict]:
    k = _get(metrics, "P2", loop, "KTF", "steady_error_pct")
    c = _get(metrics, "P2", loop, "CTF", "steady_error_pct")
    nums = {
        "KTF_last_steady_pct": k[-1] if k else None,
        "CTF_last_steady_pct": c[-1] if c else None,
        "KTF_steady_pct": k,
        "CTF_steady_pct": c,
        "KTF_plateaus_settled": _get(metrics, "P2", loop, "KTF", "steady_settled"),
        "CTF_plateaus_settled": _get(metrics, "P2", loop, "CTF", "steady_settled"),
    }
    # supplementary evidence, not part of the rule: P5's PLA 40 plateau is off design in power
    # setting (a non-similar operating point), unlike P2 whose speed control holds the design
    # corrected fan speed (see NOTES[2])
    k5 = _get(metrics, "P5", loop, "KTF", "steady_error_pct")
    c5 = _get(metrics, "P5", loop, "CTF", "steady_error_pct")
    if k5 and c5 and len(k5) > 1 and len(c5) > 1:
        nums["P5_PLA40_KTF_steady_pct"] = k5[1]
        nums["P5_PLA40_CTF_steady_pct"] = c5[1]
    kv, cv = nums["KTF_last_steady_pct"], nums["CTF_last_steady_pct"]
    if not _finite(kv, cv):
        return NA, nums
    ok = (
        abs(kv) > KTF_BIAS_MIN_PCT
        and abs(cv) <= CTF_BIAS_MAX_PCT
        and abs(cv) <= abs(kv) / CTF_KTF_FACTOR
    )
    return (HOLDS if ok else FAILS), nums


def claim3(metrics, loop) -> tuple[str, dict]:
    tr = _get(metrics, "P4", loop, "CTF", "tracking_rms_pct") or {}
    tun = _get(metrics, "P3", loop, "CTF", "tuners") or {}
    nums = {
        "CTF_tracking_rms_pct": tr,
        "CTF_tuner_final_pct": {k: v.get("final_pct") for k, v in tun.items()},
        "true_final_pct": {k: v.get("true_final_pct") for k, v in tun.items()},
        "CTF_tuner_rms_error_pct": {k: v.get("rms_error_pct") for k, v in tun.items()},
        "CTF_tuner_reversals": {k: v.get("reversals") for k, v in tun.items()},
        "CTF_tuner_overshoot_pct": {k: v.get("overshoot_pct") for k, v in tun.items()},
    }
    vals = list(tr.values())
    if not vals or not _finite(*vals):
        return NA, nums
    nums["CTF_max_tracking_rms_pct"] = max(vals)
    return (HOLDS if max(vals) <= TRACKING_MAX_PCT else FAILS), nums


def claim4(metrics, loop) -> tuple[str, dict]:
    peak = _get(metrics, "P5", loop, "CTF", "transient_peak_error_pct")
    ss = _get(metrics, "P5", loop, "CTF", "steady_error_pct") or []
    labels = (metrics.get("P5") or {}).get("plateaus") or []
    judged = [
        abs(v) for i, v in enumerate(ss) if i >= 1 and not (i < len(labels) and "ramp" in labels[i])
    ]
    nums = {
        "CTF_transient_peak_pct": peak,
        "CTF_steady_pct": ss,
        "KTF_transient_peak_pct": _get(metrics, "P5", loop, "KTF", "transient_peak_error_pct"),
        "KTF_steady_pct": _get(metrics, "P5", loop, "KTF", "steady_error_pct"),
        "CTF_max_abs_steady_judged_pct": max(judged) if judged and _finite(*judged) else None,
    }
    if not _finite(peak) or nums["CTF_max_abs_steady_judged_pct"] is None:
        return NA, nums
    ok = peak <= TRANSIENT_PEAK_MAX_PCT and nums["CTF_max_abs_steady_judged_pct"] <= PLATEAU_MAX_PCT
    return (HOLDS if ok else FAILS), nums


def claim5(metrics, loop) -> tuple[str, dict]:
    k = _get(metrics, "P6", loop, "KTF", "noise_std_pct")
    c = _get(metrics, "P6", loop, "CTF", "noise_std_pct")
    nums = {
        "default_weights_KTF_noise_std_pct": k,
        "default_weights_CTF_noise_std_pct": c,
        "default_weights_ratio_ctf_ktf": (c / k) if _finite(k, c) and k > 0 else None,
    }
    matched = (metrics.get("P6") or {}).get("matched")
    if matched is not None:
        if loop != "open_loop":
            return NA, nums
        ref, kk = matched.get("reference_CTF") or {}, matched.get("matched_KTF") or {}
        nums.update(
            {
                "matched_t90_CTF_s": ref.get("t90_s"),
                "matched_t90_KTF_s": kk.get("t90_s"),
                "matched_KTF_q": kk.get("weight"),
                "matched_noise_std_CTF_pct": ref.get("noise_std_pct"),
                "matched_noise_std_KTF_pct": kk.get("noise_std_pct"),
                "ratio_ctf_ktf": matched.get("ratio_ctf_ktf"),
            }
        )
    else:
        nums["ratio_ctf_ktf"] = nums["default_weights_ratio_ctf_ktf"]
    r = nums["ratio_ctf_ktf"]
    if not _finite(r):
        return NA, nums
    lo, hi = NOISE_RATIO_RANGE
    return (HOLDS if lo <= r <= hi else FAILS), nums


_JUDGES = {1: claim1, 2: claim2, 3: claim3, 4: claim4, 5: claim5}
_EXPERIMENTS = {1: ["P1"], 2: ["P2"], 3: ["P3", "P4"], 4: ["P5"], 5: ["P6"]}


def overall(verdicts) -> str:
    vs = [v for v in verdicts if v != NA]
    if not vs:
        return NA
    return HOLDS if all(v == HOLDS for v in vs) else FAILS


def evaluate_claims(metrics: dict) -> dict:
    """{'rule_overall': ..., 'claims': [{id, claim, rule, experiments, loops: {loop: {verdict,
    numbers}}, verdict}, ...]}"""
    out = []
    for i, judge in _JUDGES.items():
        loops = {}
        for loop in CONTROL_LOOPS:
            v, nums = judge(metrics, loop)
            loops[loop] = {"verdict": v, "numbers": nums}
        item = {
            "id": i,
            "claim": CLAIMS[i],
            "rule": RULES[i],
            "experiments": _EXPERIMENTS[i],
            "loops": loops,
            "verdict": overall(x["verdict"] for x in loops.values()),
        }
        if i in NOTES:
            item["note"] = NOTES[i]
        out.append(item)
    return {
        "rule_overall": "per loop mode by the claim's rule; overall 'holds' when it holds in "
        "every loop mode where it is measurable, 'does not hold' when it fails "
        "in any, 'not measurable' when none could be judged",
        "claims": out,
    }


def combine_settings(by_setting: dict) -> dict:
    """claims.json of a study in several settings: the per-setting documents of
    :func:`evaluate_claims` under ``settings``, and one row per claim with its verdict in each."""
    names = list(by_setting)
    first = by_setting[names[0]]["claims"]
    rows = []
    for i, c in enumerate(first):
        row = {k: c[k] for k in ("id", "claim", "rule", "experiments") if k in c}
        if c.get("note"):
            row["note"] = c["note"]
        row["verdicts"] = {n: by_setting[n]["claims"][i]["verdict"] for n in names}
        rows.append(row)
    return {
        "rule_overall": by_setting[names[0]]["rule_overall"],
        "claims": rows,
        "settings": by_setting,
    }


__all__ = [
    "evaluate_claims",
    "combine_settings",
    "CLAIMS",
    "RULES",
    "NOTES",
    "HOLDS",
    "FAILS",
    "NA",
    "overall",
]
