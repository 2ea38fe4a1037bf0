"""The ``turbotrack`` command line."""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import warnings

from .errors import Interrupted, TurbotrackError


def _engine(path):
    from .engine.model import EngineModel

    return EngineModel(path)


def _tsfc(v):
    return "   n/a" if v is None else f"{v * 1e6:6.2f}"


def _print_point(p, title):
    d = p.to_dict()
    a = p.arch
    print(title)
    print(
        f"  converged {d['converged']} in {d['iterations']} iterations "
        f"(residual {d['residual_norm']:.1e})"
    )
    print(
        f"  Fn {d['Fn_N'] / 1e3:9.3f} kN   Fg {d['Fg_N'] / 1e3:9.3f} kN   "
        f"ram drag {d['ram_drag_N'] / 1e3:8.3f} kN   TSFC {_tsfc(d['TSFC_kg_N_s'])} g/(kN s)"
    )
    line = [f"{k[:-5]} {v:8.4f} kg/s" for k, v in d.items() if k.endswith("_kg_s")]
    line += [f"{k[:-3]} {v:.4f} m2" for k, v in d.items() if k.endswith("_m2")]
    line += [f"BPR {d['BPR']:.4f}"] if "BPR" in d else []
    print("  " + "   ".join(line))
    print(
        "  "
        + "   ".join(
            [f"{sh.speed} {d[sh.speed + '_rpm']:8.1f} rpm" for sh in a.shafts]
            + [f"{k[:-2]} {v:7.1f} K" for k, v in d.items() if k.endswith("_K") and k != "dT_K"]
        )
    )
    for e in a.elements:
        b = d.get(e.name)
        if e.kind.type == "compressor":
            print(f"  {e.name:12s} PR {b['PR']:.3f} eff {b['eff']:.4f} SM {b['surge_margin']:.3f}")
        elif e.kind.type == "turbine":
            print(f"  {e.name:12s} PR {b['PR']:.3f} eff {b['eff']:.4f}")
        elif e.kind.type == "nozzle":
            print(
                f"  {e.name:12s} {'choked' if b['choked'] else 'unchoked'}, "
                f"Fg {b['Fg_N'] / 1e3:.3f} kN"
            )
    print("  station      W [kg/s]     Pt [kPa]      Tt [K]     FAR")
    for s, v in d["stations"].items():
        print(
            f"  {s:>6} {v['W_kg_s']:13.4f} {v['Pt_Pa'] / 1e3:12.3f} {v['Tt_K']:11.2f} "
            f"{v['FAR']:8.5f}"
        )
    for msg in d["diagnostics"]:
        print(f"  note: {msg}")


def _cmd_design(args):
    engine = _engine(args.engine)
    p = engine.design_point
    if args.json:
        d = p.to_dict()
        d["engine"] = engine.definition.name
        d["areas_m2"] = engine.design_areas()
        d["map_scalars"] = engine.map_scalars()
        d["shafts"] = {
            sh.name: {
                "mech_eff": sh.mech_eff,
                "mech_eff_source": "definition" if sh.mech_eff_given else "default",
            }
            for sh in engine.arch.shafts
        }
        print(json.dumps(d, indent=2))
    else:
        _print_point(
            p, f"Design point of {engine.definition.name} (H {p.alt_m:.0f} m, Ma {p.mach:.2f})"
        )
        print(
            "  areas [m2]: " + ", ".join(f"{k} {v:.4f}" for k, v in engine.design_areas().items())
        )
    return 0


def _parse_health(items):
    health = {}
    for item in items or []:
        if "=" not in item:
            raise TurbotrackError(f"--health expects NAME=VALUE, got {item!r}")
        k, v = item.split("=", 1)
        k = k.strip()
        if k in health:
            raise TurbotrackError(f"--health {k} is given twice")
        try:
            health[k] = float(v)
        except ValueError:
            raise TurbotrackError(f"--health {k}: {v!r} is not a number") from None
    return health


def _cmd_trim(args):
    engine = _engine(args.engine)
    kw = dict(health=_parse_health(args.health), a8=args.a8)
    for k in ("wf", "n1", "n2", "t4", "t5", "fn"):
        if getattr(args, k) is not None:
            kw[k] = getattr(args, k)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if args.throttle is not None:  # a fraction of the thrust at the design T4 here
            if not 0.05 <= args.throttle <= 1.0:
                raise TurbotrackError(
                    f"--throttle = {args.throttle!r} is outside the allowed range [0.05, 1]"
                )
            full = engine.trim(args.alt, args.mach, args.dT, t4=engine.design_point.T4, **kw)
            kw["fn"] = args.throttle * full.Fn
            kw["guess"] = full
        p = engine.trim(args.alt, args.mach, args.dT, **kw)
    if args.json:
        d = p.to_dict()
        a = engine.arch
        d["FAR"] = p.output(f"{a.elements_of('burner')[0].name}_FAR")  # main burner exit
        d["nozzle_areas_m2"] = {
            f"A{e.st_out[0]}": p.output(f"A{e.st_out[0]}") for e in a.elements_of("nozzle")
        }
        print(json.dumps(d, indent=2))
    else:
        _print_point(p, f"Trim at H {args.alt:.0f} m, Ma {args.mach:.3f}")
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return 0


def _cmd_linearize(args):
    from .linear import linearize, linearize_report
    from .linear.interop import model_arrays, save_model

    engine = _engine(args.engine)
    kw = {"health": _parse_health(args.health)}
    if args.tuners:
        kw["tuners"] = tuple(args.tuners)
    for k in ("pla", "n1", "t4"):
        if getattr(args, k) is not None:
            kw[k] = getattr(args, k)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model = linearize(engine, alt_m=args.alt, mach=args.mach, **kw)
    if args.out:
        from .linear.interop import packaged_gains

        path = save_model(model, args.out, args.units, gains=packaged_gains(model, engine))
        print(f"wrote {path} ({args.units} units)", file=sys.stderr)
    if args.json:
        d = model.to_dict()
        if args.units == "physical":
            d["physical"] = {k: v.tolist() for k, v in model.matrices("physical").items()}
            d["physical_units"] = model_arrays(model, "physical")["outputs_units"].tolist()
        print(json.dumps(d, indent=2))
    elif not args.out:
        print(linearize_report(model))
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    return 0


def _cmd_simulate(args):
    from .simulation.runner import simulate_command

    return simulate_command(
        args.scenario, args.out, progress=not args.no_progress, engine=args.engine, loop=args.loop
    )


def _cmd_bench(args):
    from .bench import run_benchmarks

    res = run_benchmarks(repeats=args.repeats)
    if args.json:
        print(json.dumps(res, indent=2))
    else:
        for k, v in res.items():
            print(f"  {k:28s} {v}")
    return 0


def _cmd_paper(args):
    from .study.paper import paper_command

    return paper_command(
        args.out,
        quick=args.quick,
        progress=not args.no_progress,
        engine=args.engine,
        workers=args.workers,
        scheduler=args.scheduler,
    )


_B7_ONLY = ("runs", "seed", "resume")


def _cmd_study(args):
    if args.name == "B7":
        from .study.fleet import b7_command

        return b7_command(
            args.runs if args.runs is not None else (8 if args.quick else 40),
            args.out,
            seed=args.seed or 0,
            workers=args.workers or 2,
            scheduler=args.scheduler,
            resume=args.resume,
            quick=args.quick,
            progress=not args.no_progress,
            engine=args.engine,
            setting=args.setting,
            onboard=args.onboard or "informed",
        )
    given = [f"--{k}" for k in _B7_ONLY if getattr(args, k) not in (None, False)]
    if given:
        raise TurbotrackError(
            f"{', '.join(given)}: batch options of study B7 only; study "
            f"{args.name} would ignore them"
        )
    from .study.beyond import study_command

    return study_command(
        args.name,
        args.out,
        quick=args.quick,
        engine=args.engine,
        setting=args.setting,
        workers=args.workers,
        scheduler=args.scheduler,
        onboard=args.onboard,
    )


def _cmd_montecarlo(args):
    from .batch import montecarlo_command

    return montecarlo_command(
        args.scenario,
        args.runs,
        args.seed,
        args.scatter,
        args.noise,
        args.amplitude,
        args.workers,
        args.out,
        progress=not args.no_progress,
        engine=args.engine,
        resume=args.resume,
        scheduler=args.scheduler,
        tls=args.tls,
        series=args.series,
    )


def _cmd_evaluate(args):
    from .benchmark.evaluate import evaluate_command

    return evaluate_command(
        args.suite,
        split=args.split,
        seed=args.seed,
        engines=args.engines,
        estimators=tuple(args.estimator or ()),
        onboard=args.onboard,
        sensors=args.sensors,
        quick=args.quick,
        out=args.out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.quiet,
    )


def _cmd_train(args):
    from .estimation.learned_train import train_command

    return train_command(
        args.estimator,
        args.engines,
        args.out,
        seed=args.seed,
        sensors=args.sensors,
        onboard=args.onboard,
        quick=args.quick,
        stride=args.stride,
        n_estimators=args.trees,
    )


def _train_parser(sub):
    p = sub.add_parser(
        "train",
        help="train a learned estimator (hybrid or direct) on the benchmark's train split "
        "(docs/guide/learned.md)",
    )
    p.add_argument("--estimator", choices=("hybrid", "direct"), required=True)
    p.add_argument("--engines", type=int, required=True, help="train-split engines 0..N-1")
    p.add_argument("--out", required=True, help="the model file to write (.npz)")
    p.add_argument("--seed", type=int, default=None, help="the fleet's master seed (2026)")
    p.add_argument("--sensors", choices=("paper", "production"), default="paper")
    p.add_argument("--onboard", choices=("lean", "informed", "full"), default="informed")
    p.add_argument("--quick", action="store_true", help="the fleet suite's quick cases only")
    p.add_argument("--stride", type=int, default=5, help="keep every STRIDE-th sample (5)")
    p.add_argument("--trees", type=int, default=120, help="trees per quantile (120)")
    p.set_defaults(func=_cmd_train)


def _cmd_map(args):
    from .report.mapview import map_command

    path = map_command(
        args.component,
        args.engine,
        args.run or (),
        args.out,
        sweep=not args.no_sweep,
        alt_m=args.alt,
        mach=args.mach,
        units=args.units,
        variants=args.variant or (),
    )
    logging.getLogger("turbotrack").info(f"turbotrack map: wrote {path}")
    return 0


def _cmd_run(args):
    from .mainjob import main_job

    return main_job(args.out, args.engine)


def _int_in(lo, hi):
    """An argparse type: an integer in [lo, hi] (the message names the range)."""

    def conv(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"{v} is outside the allowed range [{lo}, {hi}]")
        return v

    return conv


def _cluster_args(p, default: str, local: str = "of the local Dask cluster") -> None:
    p.add_argument(
        "--workers",
        type=_int_in(1, 256),
        help=f"worker processes {local}, 1 = in this process (default {default})",
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run on the Dask cluster of this scheduler (tcp://HOST:PORT, or tls://HOST:PORT "
        "with the --tls options) instead of a local one: the scheduler and its workers are "
        "trusted to run the tasks (docs/guide/batch.md, Trust model)",
    )
    _tls_args(p)


def _tls_args(p) -> None:
    """The certificate options of a tls:// scheduler."""
    p.add_argument("--tls-ca-file", metavar="FILE", help="tls://: the certificate authority (PEM)")
    p.add_argument("--tls-cert", metavar="FILE", help="tls://: this client's certificate (PEM)")
    p.add_argument("--tls-key", metavar="FILE", help="tls://: this client's private key (PEM)")


def _sigterm_interrupts():
    """Every command: SIGTERM interrupts like SIGINT (exit 130, locks released, clusters shut
    down; simulate and the batches keep what finished)."""
    from .batch.cluster import interrupt_on_sigterm

    return interrupt_on_sigterm()


def _python_loop_asked(args) -> bool:
    """Whether the command is to run the Python loop (warmup's ``python_loop`` part): plug-ins
    allowed (``--plugin``) or ``--loop python`` (or ``TURBOTRACK_LOOP=python``)."""
    loop = getattr(args, "loop", None) or os.environ.get("TURBOTRACK_LOOP")
    return bool(getattr(args, "plugin", None)) or loop == "python"


def _allow_plugins(args) -> None:
    """The modules of --plugin: the plug-ins the user allows (turbotrack.plugins)."""
    if args.plugin:
        from .plugins import allow

        allow(*args.plugin)


def _check_cluster_args(args):
    """A command's --scheduler and --tls options, checked before it starts (one line, status
    2, for an empty, unknown-protocol or malformed address, or tls:// without certificates);
    returns the context in which the certificate files are Dask's TLS configuration for the
    client the command opens."""
    import contextlib

    if not hasattr(args, "scheduler"):
        return contextlib.nullcontext()
    from .batch.cluster import TLSFiles, check_scheduler

    tls = TLSFiles(args.tls_ca_file, args.tls_cert, args.tls_key)
    args.scheduler = check_scheduler(args.scheduler, tls)
    args.tls = tls if tls.given() else None
    if args.tls is None:
        return contextlib.nullcontext()
    import dask
    import distributed  # noqa: F401 - its defaults in dask.config before the set (undone on exit)

    return dask.config.set(
        {
            "distributed.comm.tls.ca-file": tls.ca_file,
            "distributed.comm.tls.client.cert": tls.cert,
            "distributed.comm.tls.client.key": tls.key,
            "distributed.comm.require-encryption": True,
        }
    )


def _evaluate_parser(sub):
    from .benchmark.splits import DEFAULT_SEED

    p = sub.add_parser(
        "evaluate",
        help="the thrust-estimator benchmark: score estimators side by side on the fleet and "
        "write a leaderboard (docs/benchmark.md)",
    )
    p.add_argument(
        "--suite",
        nargs="+",
        action="extend",
        choices=("paper", "fleet", "effects", "faults"),
        help="the suites to run (default fleet)",
    )
    p.add_argument(
        "--split", choices=("train", "dev", "test"), default="test", help="the fleet's split"
    )
    p.add_argument(
        "--seed", type=int, default=DEFAULT_SEED, help=f"the fleet's master seed ({DEFAULT_SEED})"
    )
    p.add_argument(
        "--engines", type=int, default=None, help="engines of the fleet (default 1000; --quick 2)"
    )
    p.add_argument(
        "--estimator",
        nargs="+",
        action="extend",
        metavar="KIND|pkg.mod:Class",
        help="estimators to score on the same runs (default: KTF, CTF, KTF-opt, CTF-opt, EKF, "
        "prior_ekf, the untuned OpenModel; also hybrid, direct); an import path names a "
        "plug-in (allowed by naming it here)",
    )
    p.add_argument(
        "--onboard",
        choices=("lean", "informed", "full"),
        default="informed",
        help="the onboard models' fidelity (default informed)",
    )
    p.add_argument(
        "--sensors", choices=("paper", "production"), default="paper", help="the sensor suite"
    )
    p.add_argument("--quick", action="store_true", help="a few cases on 2 engines (< 60 s)")
    p.add_argument("--out", default=None, help="output folder (default turbotrack-out/evaluate)")
    p.add_argument(
        "--workers", type=int, default=2, help="worker processes of the local Dask cluster"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="join the Dask cluster of this scheduler instead of starting a local one "
        "(docs/guide/batch.md, Trust model)",
    )
    _tls_args(p)
    p.add_argument(
        "--resume", action="store_true", help="finish an interrupted evaluation in --out"
    )
    p.set_defaults(func=_cmd_evaluate)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    ap = argparse.ArgumentParser(prog="turbotrack", description=__doc__)
    ap.add_argument("--version", action="version", version=f"turbotrack {__version__}")
    ap.add_argument("--debug", action="store_true", help="show the traceback of an error")
    ap.add_argument(
        "--plugin",
        action="append",
        metavar="MODULE",
        help="allow the plug-ins (estimators named 'MODULE:Class' in a scenario) of this module: "
        "importing it runs its code (docs/guide/batch.md, Trust model); repeat for several",
    )
    ap.add_argument("-v", "--verbose", action="count", default=0, help="more messages (-v: debug)")
    ap.add_argument(
        "-q",
        "--quiet",
        action="store_true",
        help="only warnings and errors (no summaries, no progress)",
    )
    sub = ap.add_subparsers(dest="cmd", required=True)

    p = sub.add_parser("design", help="size the engine at its design point and print it")
    p.add_argument(
        "--engine",
        help="engine: a packaged name (reference, turbojet, hbtf) or a definition file (TOML); default reference",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_design)

    p = sub.add_parser("trim", help="a steady operating point")
    p.add_argument("--alt", type=float, required=True, help="altitude [m]")
    p.add_argument("--mach", type=float, required=True, help="flight Mach number [-]")
    p.add_argument("--dT", type=float, default=0.0, help="ISA temperature offset [K]")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--wf", type=float, help="main fuel flow [kg/s] (with --a8)")
    g.add_argument("--n1", type=float, help="fan speed target [fraction of design N1]")
    g.add_argument("--n2", type=float, help="core speed target [fraction of design N2]")
    g.add_argument("--t4", type=float, help="burner exit temperature target [K]")
    g.add_argument("--t5", type=float, help="station-5 (LPT exit) temperature target [K]")
    g.add_argument("--fn", type=float, help="net thrust target [N]")
    g.add_argument(
        "--throttle",
        type=float,
        help="a fraction of the maximum thrust at the flight condition (the thrust at the "
        "design T4) [0.05-1]",
    )
    p.add_argument("--a8", type=float, help="nozzle throat area [m^2] (default: design A8)")
    p.add_argument(
        "--health",
        nargs="+",
        action="extend",
        metavar="NAME=VALUE",
        help="health modifiers, e.g. fan_eff=-0.01 (a name given twice is an error)",
    )
    p.add_argument(
        "--engine",
        help="engine: a packaged name (reference, turbojet, hbtf) or a definition file (TOML); default reference",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_trim)

    p = sub.add_parser(
        "linearize",
        help="small-perturbation state-space model at an operating "
        "point (print, --json, or --out FILE.npz|.mat)",
    )
    p.add_argument("--alt", type=float, required=True, help="altitude [m]")
    p.add_argument("--mach", type=float, required=True, help="flight Mach number [-]")
    g = p.add_mutually_exclusive_group(required=True)
    g.add_argument("--pla", type=float, help="power lever angle [deg] (20 idle, 70 max dry)")
    g.add_argument("--n1", type=float, help="fan speed [fraction of design N1]")
    g.add_argument("--t4", type=float, help="burner exit temperature [K]")
    p.add_argument(
        "--health",
        nargs="+",
        action="extend",
        metavar="NAME=VALUE",
        help="health modifiers at the point, e.g. hpc_eff=-0.01 (as in trim)",
    )
    p.add_argument(
        "--tuners",
        nargs="+",
        metavar="NAME",
        help="health parameters of the G, H, M matrices (default: the paper's tuners "
        "fan_eff hpc_eff lpt_eff hpt_eff)",
    )
    p.add_argument(
        "--units",
        choices=("normalized", "physical"),
        default="normalized",
        help="normalized (relative deviations, the paper's) or physical (rpm, kg/s, "
        "m^2, Pa, K, N) for --out and --json",
    )
    p.add_argument("--out", help="write the model to FILE.npz (numpy) or FILE.mat (MATLAB)")
    p.add_argument(
        "--engine",
        help="engine: a packaged name (reference, turbojet, hbtf) or a definition file (TOML); default reference",
    )
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_cmd_linearize)

    p = sub.add_parser("simulate", help="run a scenario file (or a packaged one: P1, P2, P5)")
    p.add_argument("scenario", help="scenario TOML file or packaged name")
    p.add_argument("--out", default=None, help="output folder (default turbotrack-out/<name>)")
    p.add_argument(
        "--engine", help="engine (packaged name or TOML file) instead of the scenario's own"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--loop",
        choices=("auto", "compiled", "python"),
        default=None,
        help="the sample loop: compiled where every part has a compiled step (auto, the "
        "default; TURBOTRACK_LOOP overrides it), required, or the Python loop",
    )
    p.set_defaults(func=_cmd_simulate)

    p = sub.add_parser("bench", help="speed benchmarks (median of repeats, one core)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.add_argument("--repeats", type=_int_in(1, 100), default=5, help="repeats per figure [1, 100]")
    p.set_defaults(func=_cmd_bench)

    p = sub.add_parser(
        "paper",
        help="the paper study: experiments P1-P6 open and closed loop, "
        "metrics, claims, figures and report.html",
    )
    p.add_argument("--out", default=None, help="output folder (default turbotrack-out/paper)")
    p.add_argument("--quick", action="store_true", help="shortened runs (for the tests)")
    p.add_argument(
        "--engine", help="engine (packaged name or TOML file); default reference (the paper's)"
    )
    _cluster_args(p, "the machine's cores up to 4, or TURBOTRACK_WORKERS", "(forks of this one)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_paper)

    p = sub.add_parser(
        "study",
        help="a study beyond the paper: B1 realistic wear, B2 off-design "
        "grid with design-point and local filters, B3 abrupt fault, "
        "B5 an EKF next to the paper's filters, B6 sensor faults, B7 a fleet across flight "
        "conditions on Dask, B8 each effect of a real engine alone against its mismatch",
    )
    p.add_argument("name", choices=("B1", "B2", "B3", "B5", "B6", "B7", "B8"), help="which study")
    p.add_argument(
        "--setting",
        choices=("realistic", "ideal"),
        default="realistic",
        help="B1-B7: the real engine reference-real with every effect on and onboard "
        "models of the --onboard fidelity (realistic, the default), or the real engine as its "
        "own model (ideal)",
    )
    p.add_argument(
        "--onboard",
        choices=("lean", "informed", "full"),
        default=None,
        help="the realistic setting's onboard fidelity (turbotrack.engine.effects.FIDELITY): "
        "lean, informed (the default: it knows the customer bleed and offtake demands, the "
        "Reynolds corrections, the nominal actuator and sensor dynamics) or full (heat soak "
        "too); B8: the model each effect it leaves out is added to, alone",
    )
    p.add_argument("--engine", help="engine (packaged name or TOML file); default reference")
    p.add_argument(
        "--out",
        default=None,
        help="output folder (default turbotrack-out/studies; B7: turbotrack-out/studies/B7)",
    )
    p.add_argument("--quick", action="store_true", help="shortened runs (for the tests)")
    p.add_argument(
        "--runs",
        type=_int_in(1, 1_000_000),
        help="B7: engines in the fleet (default 40, --quick 8)",
    )
    p.add_argument("--seed", type=_int_in(0, 2**62), help="B7: master seed (default 0)")
    _cluster_args(p, "B7: 2; the others: the machine's cores up to 4, or TURBOTRACK_WORKERS")
    p.add_argument("--resume", action="store_true", help="B7: finish an interrupted study")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("montecarlo", help="Monte Carlo over noise seeds and fleet health scatter")
    p.add_argument("scenario", help="scenario TOML file or packaged name (e.g. B4)")
    p.add_argument("--runs", type=int, default=100, help="number of runs")
    p.add_argument("--seed", type=int, default=0, help="master seed (recorded)")
    p.add_argument(
        "--scatter",
        type=float,
        default=0.0,
        help="1-sigma initial health scatter of each of the 8 modifiers [fraction]",
    )
    p.add_argument(
        "--noise",
        choices=("none", "gaussian", "uniform"),
        default=None,
        help="sensor noise kind (default: the scenario's)",
    )
    p.add_argument(
        "--amplitude",
        type=float,
        default=None,
        help="sensor noise amplitude [fraction of the value] (default: the scenario's)",
    )
    p.add_argument(
        "--workers", type=int, default=2, help="worker processes of the local Dask cluster"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="join the Dask cluster of this scheduler (tcp://HOST:PORT, or tls://HOST:PORT with "
        "the --tls options) instead of starting a local one: the scheduler and its workers are "
        "trusted to run the tasks (docs/guide/batch.md, Trust model)",
    )
    _tls_args(p)
    p.add_argument(
        "--resume",
        action="store_true",
        help="finish an interrupted batch in --out: run only the missing run ids",
    )
    p.add_argument(
        "--engine", help="engine (packaged name or TOML file) instead of the scenario's own"
    )
    p.add_argument(
        "--series",
        action="store_true",
        help="keep each run's whole time series too (OUT/series, one Parquet file per run; "
        "turbotrack.batch.read_series reads them as one table indexed by run and t)",
    )
    p.add_argument("--out", default=None, help="output folder (default turbotrack-out/montecarlo)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_montecarlo)

    _evaluate_parser(sub)
    _train_parser(sub)

    p = sub.add_parser(
        "map",
        help="a component's map (speed lines, surge line, efficiency "
        "contours) with the engine's operating line and runs on it",
    )
    p.add_argument("component", help="the element's name, e.g. fan, hpc, hpt, lpt")
    p.add_argument("--engine", help="engine (packaged name or TOML file); default reference")
    p.add_argument(
        "--run",
        nargs="+",
        action="extend",
        metavar="RESULTS",
        help="results files of simulate (.parquet or .csv) to draw on the map",
    )
    p.add_argument(
        "--no-sweep",
        action="store_true",
        help="no trim-sweep operating line (N1 60-100 %% at the design condition)",
    )
    p.add_argument(
        "--out", help="figure file (.png or .svg; default turbotrack-out/map_COMPONENT.png)"
    )
    p.add_argument("--alt", type=float, help="altitude of the trim sweep [m] (default: design)")
    p.add_argument("--mach", type=float, help="Mach number of the trim sweep (default: design)")
    p.add_argument(
        "--units",
        choices=("engine", "map"),
        default="engine",
        help="the engine's scaled units (default) or the map table's own",
    )
    p.add_argument(
        "--variant",
        action="append",
        metavar="LABEL:NAME=VALUE[,NAME=VALUE]",
        help="the operating line of another health over the baseline's, e.g. "
        "'worn HPC:hpc_eff=-0.02,hpc_flow=-0.01' (fractions; repeatable)",
    )
    p.set_defaults(func=_cmd_map)

    p = sub.add_parser(
        "run",
        help="the engine at a glance: the design point and a table of off-design "
        "trims across the envelope (`make run` runs `paper`)",
    )
    p.add_argument("--out", default="turbotrack-out", help="output folder")
    p.add_argument("--engine", default=None, help="engine (packaged name or TOML file)")
    p.set_defaults(func=_cmd_run)

    from .newcomer_cli import add_commands

    add_commands(sub)
    return ap


def _configure_logging(level) -> None:
    """The library logs to the ``turbotrack`` logger; the command line shows its messages on
    stderr, one line each (replacing the handler of an earlier call in the same process)."""
    lg = logging.getLogger("turbotrack")
    for h in list(lg.handlers):
        if getattr(h, "turbotrack_cli", False):
            lg.removeHandler(h)
    h = logging.StreamHandler(sys.stderr)
    h.setFormatter(logging.Formatter("%(message)s"))
    h.turbotrack_cli = True
    lg.addHandler(h)
    lg.setLevel(level)
    lg.propagate = False


def main(argv=None) -> int:
    """Run the command line. Every failure a user can cause ends in one line and status 2 (bad
    input, a file that cannot be read or written); an interrupt ends with 130; anything else is
    a bug, reported in one line with status 1 (``--debug`` shows the traceback)."""
    args = build_parser().parse_args(argv)
    _configure_logging(
        logging.WARNING if args.quiet else logging.DEBUG if args.verbose else logging.INFO
    )
    if args.quiet and hasattr(args, "no_progress"):
        args.no_progress = True
    try:
        _allow_plugins(args)
        if not args.quiet:
            from .warmup import first_run  # deferred: only commands that run, not --help

            # a cold numba cache: say what compiles, how long, then progress
            first_run(args.cmd, python_loop=_python_loop_asked(args))
        with _check_cluster_args(args), _sigterm_interrupts():
            return args.func(args)
    except Interrupted as exc:  # SIGINT / SIGTERM: what was kept is said in the message
        print(f"turbotrack {args.cmd}: {exc}", file=sys.stderr)
        return 130
    except TurbotrackError as exc:
        if args.debug:
            raise
        print(f"turbotrack {args.cmd}: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `turbotrack ... | head`: the reader has gone, not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        if args.debug:
            raise
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"turbotrack {args.cmd}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"turbotrack {args.cmd}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - the one place that turns a bug into a message
        if args.debug:
            raise
        print(
            f"turbotrack {args.cmd}: internal error ({type(exc).__name__}: {exc}); this is a "
            "bug: run again with --debug for the traceback and report it",
            file=sys.stderr,
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
