"""The subcommands for a user's first hour and their tools: ``warmup`` (compile ahead) and
``fmu`` (export an FMI 2.0 co-simulation FMU). :func:`add_commands` adds them to the parser of
:mod:`turbotrack.cli`."""

from __future__ import annotations

import logging

_log = logging.getLogger("turbotrack")


def _cmd_warmup(args):
    from .warmup import warmup_command

    return warmup_command(force=args.force)


def _cmd_fmu(args):
    from .fmu import fmu_command

    return fmu_command(
        args.out,
        engine=args.engine,
        alt_m=args.alt,
        mach=args.mach,
        pla=args.pla,
        estimator=args.estimator,
        dt=args.dt,
    )


def add_commands(sub) -> None:
    """Add ``warmup`` and ``fmu`` to the subparsers ``sub``."""
    p = sub.add_parser(
        "warmup",
        help="compile the numba code ahead into the on-disk cache (for images and CI), so that "
        "the first real command starts at once",
    )
    p.add_argument("--force", action="store_true", help="run every part even when cached")
    p.set_defaults(func=_cmd_warmup)

    p = sub.add_parser(
        "fmu",
        help="export the engine with its control (and optionally a tracking filter) as an FMI "
        "2.0 co-simulation FMU (needs the fmi extra: pip install .[fmi])",
    )
    p.add_argument("--out", default=None, help="the .fmu file (default turbotrack-out/Engine.fmu)")
    p.add_argument("--engine", help="engine (packaged name or TOML file); default reference")
    p.add_argument("--alt", type=float, default=0.0, help="initial altitude [m] (default 0)")
    p.add_argument("--mach", type=float, default=0.0, help="initial Mach number [-] (default 0)")
    p.add_argument("--pla", type=float, default=50.0, help="initial PLA [deg] (default 50)")
    p.add_argument(
        "--estimator",
        choices=("none", "KTF", "CTF"),
        default="none",
        help="a tracking filter inside the FMU, its thrust estimate an output (default none)",
    )
    p.add_argument(
        "--dt", type=float, default=0.02, help="the FMU's internal step [s] (default 0.02)"
    )
    p.set_defaults(func=_cmd_fmu)


__all__ = ["add_commands"]
