"""Which compiled copy of the sample loop a run takes: :func:`loop_kernel.run_block` compiles once
per set of the optional estimator kinds it updates (EKF, prior, learned, compiled law:
:func:`turbotrack.estimation.layout.kind_flags`; the KTF and the CTF are in every copy). A run
takes the copy already compiled (in this process or in numba's on-disk cache) with the fewest
optional kinds that holds all of its own, else compiles one for its own kinds: a benchmark case
rerun without an estimator that diverged, or a run of fewer kinds after a run of more, compiles
nothing (each copy was 30-40 s of a cold compile on 2 cores). A copy with more kinds than the
run has computes the same: the kinds' updates are only reached by estimators of those kinds.
"""

from __future__ import annotations

import logging

from numba.core import types

from ..estimation import layout as L
from .loop_kernel import run_block


def compiled_kind_sets() -> set:
    """The optional kinds of each compiled copy of run_block (frozensets): those this process
    compiled or loaded and those in numba's on-disk index of run_block."""
    sigs = list(run_block.signatures)
    try:
        sigs += [key[0] for key in run_block._cache._cache_file._load_index()]
    except Exception:  # no cache (caching off) or an unreadable index: the in-process copies
        pass
    sets = set()
    for sig in sigs:
        last = sig[-1] if len(sig) else None
        if isinstance(last, types.BaseTuple) and len(last) == len(L.OPTIONAL_KINDS):
            sets.add(frozenset(k for k, t in zip(L.OPTIONAL_KINDS, last) if t != types.none))
    return sets


# the choice for each set of kinds while this process's copies stay the same (reading the on-disk
# index is 0.8 ms, 1.5 % of a 30 s P1 run; a fleet runs thousands)
_CHOSEN: dict = {}


def loop_flags(kinds) -> tuple:
    """run_block's kind flags for a run with estimators of ``kinds`` (module docstring)."""
    need = frozenset(int(k) for k in kinds) & frozenset(L.OPTIONAL_KINDS)
    if not need:
        return L.kind_flags(())
    key = (need, len(run_block.signatures))
    if key not in _CHOSEN:
        have = [s for s in compiled_kind_sets() if need <= s]
        if not have:
            _announce(need)
        _CHOSEN[key] = min(have, key=lambda s: (len(s), sorted(s))) if have else need
    return L.kind_flags(_CHOSEN[key])


#: the kinds' names in the announcement of a copy's compile
KIND_NAMES = {
    L.KIND_EKF: "EKF",
    L.KIND_PRIOR: "prior EKF",
    L.KIND_LEARNED: "learned (hybrid, direct)",
    L.KIND_LAW: "compiled law",
}
#: a copy's cold compile on 2 cores (an EKF beside P1's filters: 38 s, nearly idle)
COPY_ABOUT_S = 40


def _announce(need) -> None:
    """One line (the ``turbotrack`` logger at INFO, which the command line prints) before a copy
    of the loop for the kinds ``need`` compiles: the first run of those kinds on a cold cache
    would otherwise sit silent for about COPY_ABOUT_S."""
    names = ", ".join(KIND_NAMES[k] for k in L.OPTIONAL_KINDS if k in need)
    logging.getLogger("turbotrack").info(
        f"turbotrack: compiling the sample loop with the {names} update(s) with numba: about "
        f"{COPY_ABOUT_S} s on 2 cores, once (then cached)"
    )
