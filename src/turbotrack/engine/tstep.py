"""The compiled fixed-step transient step of :class:`turbotrack.engine.transient.TransientEngine`.

Three integrators (``METHODS``, chosen per engine in the head of ``fb``):

``"lintrap"`` (the default, :data:`DEFAULT_METHOD`, since release 0.3: judged by its error against
the reference solution of :mod:`turbotrack.engine.step_accuracy`, inside the budget on every
reference transient and in closed loop): the linearly implicit trapezoidal rule on the spool speeds with the
algebraic unknowns eliminated through the kept matrices, one cycle evaluation a step. At the last
evaluation (z_c, p_c) with residual r_c and shaft torques t_c, the kept ``J = dR/dz``,
``G = dR/dp`` and ``K = dt/d(z, p)`` give the solution manifold to first order,
z(p) = z_c - J^-1 (r_c + G (p - p_c)), the accelerations on it, a(N) = (30/pi) t / I, and their
Jacobian A = da/dN (shafts x shafts). The speeds advance by

    (I - h/2 A) dN = h a(N_n),

second order in h where A is exact (A-stable; the spool eigenvalues, -1 to -10 1/s, give
|h lambda| <= 0.2 at 0.02 s), and the unknowns are predicted at the new speeds on the same
manifold, plus the last step's prediction error extrapolated by its trend (2 e_k - e_k-1 where
the two steps before kept one, else e_k: the error varies slowly along a transient; the residual
left is then of third order; the trend took the 7th-16th steps after a fuel step below ``LOOSE``,
1.45 -> 1.30 evaluations a step in the benchmark's fuel staircase). One evaluation there gives
the outputs, the residual and the torques; with them the speeds get the trapezoidal corrector N = N_n + h/2 (a_n + a_e)
(a_e: the accelerations of that evaluation, its torques moved onto the manifold), which makes
the step second order whatever the error of the kept A (the linearly implicit step alone leaves
h^2/2 dA a a step: 6.6e-5 of thrust on the throttle chop, 1.15e-4 in closed-loop P5; with the
corrector 1.5e-5 and 5.4e-5, Heun 2.1e-5 and 7.0e-5). Where the corrector moved the speeds by
more than ``SETTLE`` the step evaluates again at the corrected speeds (the unknowns moved along
the manifold), so the reported outputs are those of the reported speeds, and applies the
corrector again with that evaluation's accelerations (at most ``RECORRECT`` times: a
fixed-point iteration of the trapezoidal rule); about 1.45 evaluations a step in the benchmark's
fuel staircase (1.57 before the prediction error's trend, 2.17
before the iteration stopped at ``LOOSE`` and the matrices were refreshed every 1 % of speed),
Heun 4.2. A step whose solves took more than ``POOR_ITS`` Newton iterations (the kept
matrices predict poorly there) makes the next one start with a solve at its speeds and inputs:
reference-real's P5 re-acceleration was 1e-3 of thrust off the reference without it, 6.4e-5
with it (Heun 7.6e-5); one that did not start with a solve is itself taken again from one
(``STATUS_RETAKE``). The next step's prediction starts from the last evaluation. The
residual left is corrected by the next step's prediction, so a held input converges to the trim. The evaluation's change
against the prediction updates [J G; K] (Broyden). Where the residual exceeds ``LOOSE`` the step
iterates with the shared Newton until it is below ``LOOSE`` (so the reported outputs are those of a point within
``LOOSE`` of the solution: at 1e-5 the residual left biased the fuel flow of P5's speed loop
through the altitude sweep by 4.1e-4 of thrust and roughened the CTF's tuners); a change of
flight condition or a non-predicted actuator (afterburner fuel), or an input jump above
``JUMP``, is first solved at the current speeds (to ``JUMP_TOL``, looser than tol: see its
comment; a step that ends beyond a surge line is taken again from its start with fresh
matrices: :func:`retake`). A change of health alone (an onboard model at
its filter's tuners, every sample) is not: below ``HEALTH_LIN`` the residual and torques at the
current point are moved by the kept health Jacobian dR/dh (no evaluation, see
:func:`_health_residual`), above it evaluated there at the new health; either is solved first
only where that residual exceeds ``HEALTH_SOFT``.

``"lin1"`` (the one-evaluation step, chosen by name): the same step, but an evaluation whose
residual is below ``ACCEPT_1`` (3e-6, not ``LOOSE``) is accepted without Newton iterations; its
residual is not lost: the next step starts its prediction from that evaluation, so the kept
Jacobian's Newton correction, -J^-1 r, is part of the next step's guess (the manifold's w), and
only the reported outputs keep the off-manifold error (and no trend of the prediction error:
the accepted residuals make it noisy). 1.28 evaluations a step in the fuel staircase (lintrap
1.30); the Newton is left to the solves after large input changes (``JUMP``)
and to residuals above ``ACCEPT_1`` (the 2-4 steps after a fuel step, where the kept matrices
predict poorly). Errors against the reference (6 s transients, 70 s closed-loop P5): thrust
1.5e-5 (chop), P5 5.6e-5 (reference) and 4.6e-5 (reference-real); at ACCEPT_1 = 1e-5 P5 on
reference-real left 1.26e-4, outside the budget.

``"heun"`` (the reference, chosen by name: ``method="heun"``; the default up to release 0.2, and
the integrator of the reference solution at dt / 16): the integration of
:mod:`turbotrack.engine.dynamics` (Heun's method, three algebraic solves a step: the two stages
and a final solve at the new speeds), made cheaper where it can be without changing what is
solved (every solve converges to ``tol``):

* **Tangent predictor.** Besides the kept (Broyden-updated) Jacobian ``J = dR/dz`` of the
  algebraic unknowns, the step keeps ``G = dR/dp`` for the parameters that move between solves,
  p = (shaft speeds, continuous actuators: fuel flow, nozzle area) (normalised by
  ``pscale``). ``G`` is a forward-difference one, taken when
  ``J`` is, and corrected afterwards by the same least-change secant (Broyden) update applied to
  the extended matrix ``[J G]`` with the step between one solve's solution and the next solve's
  first evaluation. A solve starts from ``z + dz`` with ``J dz = -(r + G dp)`` instead of from the
  last solution ``z``, so its first residual is second order in the change of speeds and inputs.
* **No repeated evaluation.** The first solve of a step is at the speeds and inputs where the
  previous step's final solve converged; when the inputs, flight condition and health have not
  changed since, ``x`` and ``out`` already hold its converged solution and the solve is skipped
  (the result is bit-identical to re-evaluating it).
* **One call, no allocation.** Everything the step reads or writes lives in flat buffers
  (``fb`` mutable state and scratch, laid out by :func:`offsets` from the sizes in its head;
  ``mb`` the read-only parameters and maps, :func:`turbotrack.engine.design.pack_constants`;
  ``tab`` the element table and ``ix`` the index lists of :func:`index_lists`); the rollback to
  the last good state after a failed step happens inside the compiled code.
* **Any architecture.** One speed state per shaft; the sizes (unknowns, residuals, predictor
  parameters, shafts) are read from the head of ``fb`` at run time.

The algebraic solve is :mod:`turbotrack.engine.tstep_solve` (its Newton iterations are those of
the trim, :func:`turbotrack.engine.solver.newton_iterate`). Status codes: those of
:mod:`turbotrack.engine.solver` plus 5, non-finite or negative spool speed.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba import carray

from ..compile_workers import LIN_SUBSTEP_SYMBOL, SOLVE_SYMBOL
from .c_calls import (
    LIN_SUBSTEP_SCALARS,
    SOLVE_SCALARS,
    c_signature,
    call_lin_substep,
    call_solve_twice,
    compile_part,
    report,
    step_buffers,
)
from .cycle_ptr import address_as_pointer
from .solver import (
    JAC_BROYDEN,
    KEEP_J,
    NO_TARGET,
    _lu_solve,
    _lu_solve_w,
    _residuals,
    clipped_step,
    newton_iterate,
    prm_view,
)
from .tstep_solve import (
    as_matrix,
    as_vector,
    IX_ACTS,
    IX_FREE,
    IX_INERTIA,
    IX_NONPRED,
    IX_PRED,
    IX_RES,
    IX_SPEEDS,
    IX_TORQUE,
    MAX_STEP,
    SOLVE_FINAL,
    SOLVE_START,
    _ix,
    _solve,
    converged,
    param_step,
    refresh,
    same_context,
    secant_from,
)
from . import layout as L

_jit = numba.njit(cache=True)
# tstep and _lintrap, thin wrappers with one caller each, are inlined into it (numba's
# inline="always", at the IR): every separately compiled function is a library of its own, and
# numba links, re-optimizes and generates the machine code of a callee's whole call tree again in
# each caller's library, so each thin level above the solve paid the step's compile once more on
# a cold cache (measured: the step's compile 34 s of CPU with no inlining, 28 s with these two;
# inlining the large parts too was slower, 38 s: numba deep-copies an inlined function's IR at
# every level). The two large parts every step reaches, the solve (_solve_twice, from Heun's
# stages, _lin_start, _lin_substep and _settle) and the linearly implicit substep (_lin_substep,
# from _lintrap), are C functions of their own (solve_twice_cfunc, lin_substep_cfunc, at the end
# of this module) called through their symbols (:mod:`turbotrack.engine.c_calls`), each inlined
# into its C function: their callers link neither, and nothing re-optimizes their call trees
# (measured in the step's compile worker, cold: 60 s with both linked into their callers; 51 s
# with as_vector and as_matrix plain calls, which LLVM inlines, instead of inlined at the IR
# into _views' 23 views in each of the step's parts; 45 s with the solve behind its symbol;
# 37 s with the substep too and both inlined into their cfuncs; inlining _solve, _lin_start,
# _lin_advance and _settle into their one caller each was slower again, 47 s). The results are
# the same to the bit (P1, P2 and P5 in the compiled loop and the short reference transients of
# every method against the step linked in). Same arithmetic (no fast-math anywhere). Inlined
# too, for their run time: the
# helpers with one or two callers (_manifold, _correct_speeds, _recorrect, _onto_manifold,
# _health_residual, _jump, _moved, _small, _health_stale, _restore): a compiled call passes its
# arrays as their fields (7-9 machine words each, 10-18 arrays a call). So are the small
# functions that only return views of the buffers (_views, _lin_views, _health_views, _zpure): the
# arrays a separately compiled function returns are reference-counted across the call (measured
# from a compiled loop: _views 0.85 us a call compiled apart, 0.5 us inlined).
_inl = numba.njit(cache=True, inline="always")

STATUS_BAD_SPEED = 5
RPM_PER_RAD_S = 30.0 / math.pi
# the linearly implicit step iterates (to LOOSE) where its one evaluation leaves a residual above this
# (max-norm, normalised; the Newton tolerance is 1e-8): at 1e-5 the residual left biased P5's
# closed-loop thrust by 4.1e-4 through the altitude sweep (an ill-conditioned J turns a small
# residual into a larger error of the unknowns; the bias scales with LOOSE: 1.2e-5 at 3e-7). The
# iteration stops once the residual is below LOOSE too (the point is then as good as an accepted
# prediction; iterating on to 1e-8 took a second evaluation in most of the steps that iterate).
# Counted in the benchmark's fuel staircase (evaluations a step): iterating to 1e-8 above 1e-7
# 2.43, to 1e-7 2.02; with REFRESH_DN 1 % 1.79; LOOSE 3e-7 1.58
LOOSE = 3e-7
# "lin1" (the one-evaluation step) accepts its predicted evaluation, and the settling one, below
# this residual instead of LOOSE: the residual left is not iterated away but carried, through
# the kept matrices, into the next step's prediction (its start point is the evaluation, its
# residual rc is part of the manifold's w = -J^-1 (rc + G dp)); only the reported outputs keep
# the off-manifold error, which scales with the accepted residual (measured with lintrap: 1.2e-5
# of thrust in closed-loop P5 at LOOSE 3e-7, 4.1e-4 at 1e-5). At 1e-6: see step_accuracy's
# errors in docs/api/transient.md (inside the 1e-4 budget on every reference transient)
ACCEPT_1 = 3e-6
# an actuator change above this (normalised by its design value) is evaluated at the current speeds
# before the speeds advance: the step's linear extrapolation in the inputs errs by O(du^2)
# (measured: 4.3e-5 of N1 after a 12 % fuel step, the time integration's error ~ 3e-3 du^2)
JUMP = 5e-3
# an input jump (the flight condition and non-predicted actuators unchanged; the health may have
# moved too: an onboard model at its filter's tuners, whose fuel follows the engine's) is solved at
# the current speeds only until its residual is below this (max-norm, normalised), not to the
# Newton tolerance: its point, residual and torques start the step, whose prediction
# z = z_c - J^-1 (r_c + G dp) carries the Newton correction of the residual left (as for a health
# change, HEALTH_SOFT); the step's own evaluation is iterated to LOOSE as always. lintrap only
# (lin1, which accepts its step's evaluation at ACCEPT_1 already, solves its jumps to tol: with
# both, P5's first 20 s on reference-real left 1.09e-4 of thrust). A step that ends beyond a
# surge line is taken again from its start with the jump solved to tol
# (:func:`turbotrack.engine.stepping.eng_step`): B7's run 9151 (12 km, Ma 1.5) crossed the fan's
# surge line at R-line 0.009 without that retry. Measured against 0 (the jump solved to tol):
# the fuel staircase 1.425 -> 1.315 evaluations a step, the 2 % noisy fuel of
# tests/test_jump_step.py 4.47 -> 2.96 (thrust against its reference 1.39e-6 both), B7's noisy
# runs' real engine 4.0-4.4 -> 2.85-2.9; the reference transients' worst errors unchanged
# (thrust 1.48e-5, speeds 6.4e-6); 1500 benchmark runs replayed open loop (fleet cases 0-9,
# test engines 0-149): none over the budget, the worst 4.96e-5; the paper study's metrics moved
# by at most 0.00042 points. Tried in stop 34 and set back to 0 then: the benchmark's test engine
# 417 (4 km climb hold) and 644 (altitude sweep) left 6.2e-2 and 5.9e-4 of thrust; with
# STATUS_RETAKE and the refresh's base at x (stop 35, both fixes of steps whose start the kept
# matrices predicted poorly) they leave 3.9e-6 and 6.6e-7 at 1e-4 (closed loop against Heun at
# dt / 16, benchmarks/fleet_run_reference.py; the cause of the old errors not traced further)
JUMP_TOL = 1e-4
# a change of health alone (an onboard model at its filter's tuners: every sample) is not solved
# at the current speeds: the residual and torques are evaluated there at the new health (one
# evaluation), and the step's prediction, z = z_c - J^-1 (r_c + G dp), carries the Newton
# correction; only a residual there above this is solved first (a health step of the real engine).
# Measured on P1's onboard models: 3 evaluations a step (23 us) with the solve, 2 without; with
# the health Jacobian below HEALTH_LIN fewer (see docs/api/transient.md)
HEALTH_SOFT = 1e-4
# a change of health alone of at most HEALTH_LIN in every parameter (a tracker's sample) takes
# the residual and torques at the new health from the kept health Jacobian dR/dh (no
# evaluation; see _health_residual); a larger one (a filter's tuners moving fast, a health step
# of the real engine) is evaluated as above. dR/dh is kept from its last computation (after the
# matrices' refresh) while the speeds move by up to REFRESH_DN: its error times the change is
# left in the residual. At 1e-3 that moved the paper study's realistic/P5/closed_loop/CTF
# steady error by 0.0022 points (0.98591 -> 0.98374, the reference 0.98597: the CTF's tuners
# move up to 2e-3 a sample in P5's transients); at 1e-5 by 0.00004 (dR/dh computed afresh every
# step: 0.00001). The KTF's tuners move 1.8e-6 a sample at the median in P5 (99 %: 1.7e-5), the
# CTF's 5e-10 (99 %: 3.6e-5)
HEALTH_LIN = 1e-5
# the forward-difference step of the health Jacobian (health modifiers are fractions)
HEALTH_FD = 1e-6
# the kept matrices are recomputed when the speeds moved by more than this (normalised by the
# design speeds) since they were: they give the manifold's slope W and the predictor's A (the
# trapezoidal corrector makes the step second order whatever A's error, so they need only be good
# enough for the prediction's residual; without the corrector the h^2/2 dA a term gave 1.1e-4 of
# thrust on the throttle chop with the matrices of the start, 6.6e-5 refreshed at 1 %). At 1 %
# rather than 3 % the predictions' residuals are smaller (median 8e-8 against 7e-7 in the
# benchmark's fuel staircase) and fewer steps iterate: 1.79 evaluations a step against 2.02 (one
# refresh, n + np evaluations, every 1 % of speed; 0.5 % refreshed too often: 1.99)
REFRESH_DN = 0.01
# no secant update along a step shorter than this (normalised): round-off in the residuals would
# dominate the difference quotient
SECANT_MIN = 1e-7
# the speeds' corrector moving them by more than this (normalised) from the evaluation's makes the
# step evaluate again there (see _settle)
SETTLE = 1e-6
# at most this many more evaluations a step where the corrected speeds' accelerations move the
# trapezoidal corrector by more than SETTLE again (see _recorrect)
RECORRECT = 2
# a step whose solves took more than this many Newton iterations in all makes the next step start
# with a solve at its speeds and inputs: the linearly implicit step's a_n is otherwise the last
# evaluation's accelerations extrapolated to the new inputs through the kept K and W, whose error
# (reference-real's re-acceleration in P5, t = 18.5-18.8 s, where the maps are strongly curved
# and even Heun's solves take 9-12 iterations) slowed the speeds by up to 2.8e-5 of N2 a step:
# 1.0e-3 of thrust in all, ten times the budget
POOR_ITS = 4
# a step that did not start with a solve (its a_n, the accelerations at the step's start, were
# the last evaluation's extrapolated to the new inputs through the kept K and W, or moved by the
# health Jacobian) and whose evaluation at the new speeds then took more than POOR_ITS Newton
# iterations is taken again from its start with a solve there and fresh matrices (the retry of
# a failed step): the trapezoidal corrector keeps half of a_n, so an a_n that the kept matrices
# got wrong stays in the speeds however well the new point is solved. Measured on the benchmark's
# test engine 383 in the altitude sweep (production sensors, informed; t = 4.72 s, a fuel
# flow up 0.38 %, below JUMP; 20 Newton iterations at the new speeds): N2 leapt 110 rpm in one step,
# 1.8e-2 of thrust and 8.5e-3 of N2 off the dt / 16 reference, the leap proportional to the
# step (28 rpm at 0.005 s); taken again from a solve at its start the step lands within 0.2 rpm
# of Heun's. Internal: _lin_substep's status for it, never returned by tstep
STATUS_RETAKE = -1
# REFRESH_BASE (no constant: the rule of _lin_start): a refresh of the kept matrices at a step
# that did not start with a solve first evaluates the residual and torques at x. The heat soak
# advances the metal temperatures in x after each step, so the last evaluation's residual is not
# that of x: the forward differences against it were off by that change over the perturbation
# (8.3e-7 / 1e-6: the BPR column of J 2.9 times too large, its condition 56 against 7.5), and the
# speeds drifted on that J: the Mach sweep's test engine 393 replayed open loop 2.3e-4 of thrust
# off its dt / 16 reference after the refresh at 4.74 s, 1.1e-6 solved at every step's start
# the move onto the manifold, J^-1 r, is taken as noise where it exceeds the residual this many
# times (normalised; see _onto_manifold)
W_GAIN = 1e4
# the slot of corr (tstep_solve: one per solve kind of Heun's step) that keeps the linearly
# implicit step's last prediction error (Heun's stage-1 slot: the two methods never share a run)
C_LIN = 1

# head of fb: the sizes and the method
H_NX, H_NF, H_NP, H_NOUT, H_NHP, H_NSH, H_NACT, H_METHOD = range(8)
N_HEAD = 8
METHODS = ("lintrap", "heun", "lin1")
DEFAULT_METHOD = "lintrap"
M_LINTRAP, M_HEUN, M_LIN1 = range(3)


def index_lists(arch) -> np.ndarray:
    """The index lists ``ix`` of :func:`tstep` for an architecture."""

    pred = [s.xo for s in arch.shafts] + [
        i for i, v in enumerate(arch.variables) if v.kind == "actuator" and v.predicted
    ]
    nonpred = [i for i, v in enumerate(arch.variables) if v.kind == "actuator" and not v.predicted]
    lists = [
        list(arch.algebraic_slots),
        list(arch.element_residual_slots),
        pred,
        nonpred,
        list(arch.actuator_slots),
        [s.xo for s in arch.shafts],
        [s.oo + L.SO_TORQUE for s in arch.shafts],
        [s.po + L.SP_J for s in arch.shafts],
    ]
    flat = []
    for lst in lists:
        flat.append(len(lst))
        flat.extend(int(v) for v in lst)
    a = np.array(flat, dtype=np.int64)
    a.setflags(write=False)
    return a


@_inl
def offsets(nx, nf, np_, nout, nhp, nsh, nact):
    """Offsets in fb: N, x, u, fc, hp, out, J, G, xscale, xlo, xhi, pscale, fcc, hpc, save_N,
    save_x, save_out, flags, corr, scr, k1, k2, n0, nt, K, tc, lin, hj (the health Jacobian of
    :func:`_health_residual`), end. Inlined: a compiled call returning the 29-tuple was about
    0.6 % of P1's compiled loop (perf), where every engine access asks for it."""
    o_n = N_HEAD
    o_x = o_n + nsh
    o_u = o_x + nx
    o_fc = o_u + nact
    o_hp = o_fc + L.N_FC
    o_out = o_hp + nhp
    o_j = o_out + nout
    o_g = o_j + nf * nf
    o_xs = o_g + nf * np_
    o_xl = o_xs + nf
    o_xh = o_xl + nf
    o_ps = o_xh + nf
    o_fcc = o_ps + np_
    o_hpc = o_fcc + L.N_FC
    o_sn = o_hpc + nhp
    o_sx = o_sn + nsh
    o_so = o_sx + nx
    o_fl = o_so + nout
    o_corr = o_fl + 3
    o_scr = o_corr + 3 * nf + 3
    o_k1 = o_scr + 11 * nf + nf * nf + np_ + nsh
    o_k2 = o_k1 + nsh
    o_n0 = o_k2 + nsh
    o_nt = o_n0 + nsh
    o_k = o_nt + nsh
    o_tc = o_k + nsh * (nf + np_)
    o_lin = o_tc + 2 * nsh
    o_hj = o_lin + 7 * nf + nf * nsh + np_ + 4 * nsh + 2 * nsh * nsh + 1
    end = o_hj + (nf + nsh + 2) * nhp
    return (
        o_n,
        o_x,
        o_u,
        o_fc,
        o_hp,
        o_out,
        o_j,
        o_g,
        o_xs,
        o_xl,
        o_xh,
        o_ps,
        o_fcc,
        o_hpc,
        o_sn,
        o_sx,
        o_so,
        o_fl,
        o_corr,
        o_scr,
        o_k1,
        o_k2,
        o_n0,
        o_nt,
        o_k,
        o_tc,
        o_lin,
        o_hj,
        end,
    )


@_inl
def _views(fb):
    """The named views into fb (see :func:`offsets`). The step's separately compiled parts
    (_solve_twice, _heun, _lin_start, _lin_advance, _lin_substep, _settle) take fb and make
    these themselves (about 23 carrays from its head, a few ns): numba passes a tuple argument
    as its fields, and the 23 views were about 170 machine words copied at every call."""
    nx = int(fb[H_NX])
    nf = int(fb[H_NF])
    np_ = int(fb[H_NP])
    nout = int(fb[H_NOUT])
    nhp = int(fb[H_NHP])
    nsh = int(fb[H_NSH])
    nact = int(fb[H_NACT])
    o = offsets(nx, nf, np_, nout, nhp, nsh, nact)
    return (
        as_vector(fb, o[0], nsh),  # N
        as_vector(fb, o[1], nx),  # x
        as_vector(fb, o[2], nact),  # u
        as_vector(fb, o[3], L.N_FC),  # fc
        as_vector(fb, o[4], nhp),  # hp
        as_vector(fb, o[5], nout),  # out
        as_matrix(fb, o[6], nf, nf),  # J
        as_matrix(fb, o[7], nf, np_),  # G
        as_matrix(fb, o[24], nsh, nf + np_),  # K
        as_vector(fb, o[8], nf),  # xscale
        as_vector(fb, o[9], nf),  # xlo
        as_vector(fb, o[10], nf),  # xhi
        as_vector(fb, o[11], np_),  # pscale
        as_vector(fb, o[12], L.N_FC),  # fcc
        as_vector(fb, o[13], nhp),  # hpc
        as_vector(fb, o[17], 3),  # flags
        as_vector(fb, o[18], 3 * nf + 3),  # corr
        as_vector(fb, o[19], o[20] - o[19]),  # scr
        as_matrix(fb, o[20], 4, nsh),  # k1, k2, n0, Nt
        as_vector(fb, o[25], 2 * nsh),  # tc
        as_vector(fb, o[26], o[27] - o[26]),  # lin
        as_vector(fb, o[14], o[17] - o[14]),  # save: N, x, out
        as_vector(fb, o[27], o[28] - o[27]),  # hj
    )


@_inl
def _solve_twice(Nt, fb, prm, tab, mb, ix, tol, maxit, kind):
    """The solve at speeds Nt, retried with a fresh Jacobian on failure."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xs, xlo, xhi, ps, fcc, hpc, flags, corr, scr = v[:18]
    tc = v[19]
    its = 0
    nevs = 0
    for fresh in (False, True):
        st, it, nev = _solve(
            Nt,
            x,
            u,
            fc,
            hp,
            prm,
            tab,
            mb,
            ix,
            out,
            J,
            G,
            K,
            xs,
            xlo,
            xhi,
            ps,
            fcc,
            hpc,
            flags,
            tol,
            maxit,
            fresh,
            scr,
            kind,
            corr,
            tc,
        )
        its += it
        nevs += nev
        if st == 0:
            break
    return st, its, nevs


@_inl
def _solve_via_symbol(Nt, fb, prm, tab, mb, ix, tol, maxit, kind):
    """:func:`_solve_twice` through its C symbol (``solve_twice_cfunc``, the one compiled copy of
    the solve: Heun's stages, _lin_start, _lin_substep and _settle call it here)."""
    return call_solve_twice(Nt, fb, mb, tab, ix, float(tol), int(maxit), int(kind))


@_jit
def _heun(fb, prm, tab, mb, ix, h, substeps, tol, maxit):
    """``substeps`` Heun steps of h (each stage's solve converged to tol)."""
    v = _views(fb)
    N = v[0]
    out = v[5]
    kk = v[18]
    k1, k2, n0, Nt = kk[0], kk[1], kk[2], kk[3]
    torque = _ix(ix, IX_TORQUE)
    jslots = _ix(ix, IX_INERTIA)
    nsh = N.size
    its = 0
    nevs = 0
    st = 0
    for s in range(substeps + 1):
        if s < substeps:
            for i in range(nsh):
                n0[i] = N[i]
        for stage in range(2):
            if s == substeps and stage == 1:
                break
            kind = 2 if s == substeps else stage
            for i in range(nsh):
                Nt[i] = N[i] if stage == 0 else n0[i] + h * k1[i]
            st, it, nev = _solve_via_symbol(Nt, fb, prm, tab, mb, ix, tol, maxit, kind)
            its += it
            nevs += nev
            if st != 0:
                return st, its, nevs
            for i in range(nsh):
                a = RPM_PER_RAD_S / prm[jslots[i]] * out[torque[i]]
                if stage == 0:
                    k1[i] = a
                else:
                    k2[i] = a
        if s < substeps:
            for i in range(nsh):
                N[i] = n0[i] + 0.5 * h * (k1[i] + k2[i])
    return st, its, nevs


@_inl
def _manifold(J, G, K, rc, tc, dp, prm, jslots, pscale, h, lin, scr, n, nsh):
    """The first-order solution manifold at the current speeds and inputs: w = dz to it
    (J w = -(rc + G dp)), W = dz/dN (normalised), and the linearly implicit speed step dN
    ((I - h/2 A) dN = h a). Returns (ok, w, W, dN)."""
    w = lin[0:n]
    W = as_matrix(lin, n, n, nsh)
    o = n + n * nsh
    a = lin[o : o + nsh]
    dN = lin[o + nsh : o + 2 * nsh]
    Mn = as_matrix(lin, o + 2 * nsh, nsh, nsh)
    Mt = as_matrix(lin, o + 2 * nsh + nsh * nsh, nsh, nsh)
    M = as_matrix(scr, 9 * n, n, n)
    for i in range(n):
        s = rc[i]
        for j in range(dp.size):
            s += G[i, j] * dp[j]
        w[i] = s
        for j in range(nsh):
            W[i, j] = G[i, j]
    if not _lu_solve_w(J, w, W, nsh, M):
        return False, w, W, dN
    for i in range(n):
        w[i] = -w[i]
        for j in range(nsh):
            W[i, j] = -W[i, j]
    for i in range(nsh):
        jinv = RPM_PER_RAD_S / prm[jslots[i]]
        t = tc[i]
        for k in range(n):
            t += K[i, k] * w[k]
        for j in range(dp.size):
            t += K[i, n + j] * dp[j]
        a[i] = h * jinv * t
        for j in range(nsh):
            d = K[i, n + j]
            for k in range(n):
                d += K[i, k] * W[k, j]
            Mn[i, j] = (1.0 if i == j else 0.0) - 0.5 * h * jinv * d / pscale[j]
    ok = _lu_solve(Mn, a, dN, Mt)
    return ok, w, W, dN


@_inl
def _jump(N, x, u, pslots, acts, pscale, nsh, dp):
    """Whether an actuator moved by more than ``JUMP`` (normalised) since the last evaluation."""
    param_step(N, x, u, pslots, acts, pscale, nsh, dp)
    for j in range(nsh, dp.size):
        if abs(dp[j]) > JUMP:
            return True
    return False


@_inl
def _lin_views(lin, scr, n, nsh, np_):
    """zc, rc, dp, the secant scratch (in lin) and z, zt, r, rt, dz, M (in scr) of the linearly
    implicit step."""
    o = n + n * nsh + 2 * nsh + 2 * nsh * nsh
    return (
        as_vector(lin, o, n),
        as_vector(lin, o + n, n),
        as_vector(lin, o + 2 * n, np_),
        as_vector(lin, o + 2 * n + np_, lin.size - (o + 2 * n + np_)),
        as_vector(scr, 0, n),
        as_vector(scr, n, n),
        as_vector(scr, 2 * n, n),
        as_vector(scr, 3 * n, n),
        as_vector(scr, 4 * n, n),
        as_matrix(scr, 9 * n, n, n),
    )


@_inl
def _moved(N, nref, pscale):
    """Whether the speeds moved by more than ``REFRESH_DN`` since the matrices were computed."""
    for j in range(N.size):
        if abs(N[j] - nref[j]) > REFRESH_DN * pscale[j]:
            return True
    return False


@_inl
def _small(hp, hpc):
    """Whether the health moved by at most ``HEALTH_LIN`` in every parameter."""
    for k in range(hp.size):
        if abs(hp[k] - hpc[k]) > HEALTH_LIN:
            return False
    return True


@_inl
def _health_views(hj, n, nsh, nhp):
    """The health Jacobian's parts in hj: H = dR/dh (n x nhp), Kh = d torque / dh (nsh x nhp),
    each column's validity (1: computed since the matrices were), a health scratch vector."""
    o = (n + nsh) * nhp
    return (
        as_matrix(hj, 0, n, nhp),
        as_matrix(hj, n * nhp, nsh, nhp),
        hj[o : o + nhp],
        hj[o + nhp : o + 2 * nhp],
    )


@_inl
def _health_stale(hj, nhp):
    """Every column of the health Jacobian to be recomputed where next needed."""
    o = hj.size - 2 * nhp
    for k in range(nhp):
        hj[o + k] = 0.0


@_inl
def _health_residual(
    zc, rc, tc, rt, x, free, xscale, res, torque, fc, hp, hpc, prm, tab, mb, out, hj, nsh
):
    """The residual and torques at the last evaluation's point (zc) with the new health hp, to
    first order from those at its health hpc: rc = r + H (hp - hpc), tc = t + Kh (hp - hpc), the
    kept health Jacobian H = dR/dh, Kh = d torque / dh (tc's first nsh values). A column of a
    parameter that moved and was not computed since the matrices were is computed first by a
    forward difference of ``HEALTH_FD`` at (zc, hpc), from a fresh evaluation there (one
    evaluation more: the heat soak moves the metal temperatures after the last one); only the
    columns of the parameters that move (a tracker's tuners) are ever computed. Returns (max
    |rc|, evaluations); max |rc| is inf where an evaluation left the physical range."""
    n, nhp = zc.size, hp.size
    H, Kh, valid, ht = _health_views(hj, n, nsh, nhp)
    for i in range(n):
        rc[i] = out[res[i]]
    for i in range(nsh):
        tc[i] = out[torque[i]]
    nev = 0
    for k in range(nhp):
        if hp[k] == hpc[k] or valid[k] != 0.0:
            continue
        if nev == 0:
            for j in range(nhp):
                ht[j] = hpc[j]
            nev = 1
            b = _residuals(
                zc, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, ht, prm, tab, mb, out, rc
            )
            if not (b < math.inf):
                return math.inf, nev
            for i in range(nsh):
                tc[i] = out[torque[i]]
        ht[k] = hpc[k] + HEALTH_FD
        b = _residuals(zc, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, ht, prm, tab, mb, out, rt)
        ht[k] = hpc[k]
        nev += 1
        if not (b < math.inf):
            return math.inf, nev
        for i in range(n):
            H[i, k] = (rt[i] - rc[i]) / HEALTH_FD
        for i in range(nsh):
            Kh[i, k] = (out[torque[i]] - tc[i]) / HEALTH_FD
        valid[k] = 1.0
    for k in range(nhp):
        d = hp[k] - hpc[k]
        if d != 0.0:
            for i in range(n):
                rc[i] += H[i, k] * d
            for i in range(nsh):
                tc[i] += Kh[i, k] * d
    norm = 0.0
    for i in range(n):
        norm = max(norm, abs(rc[i]))
    return norm, nev


@_jit
def _lin_start(fb, prm, tab, mb, ix, tol, maxit, jtol):
    """The last evaluation made current: solved at the current speeds (to tol) after a change
    of context or a large input change (a change of health alone: its residual and torques
    moved by the health Jacobian where every parameter moved by at most HEALTH_LIN and the
    matrices stay, else evaluated at the new health; solved only above HEALTH_SOFT); its point,
    residual and torques kept (zc, rc, tc); the matrices recomputed there when stale or the
    speeds moved by REFRESH_DN since they were (the health Jacobian's columns then where next
    needed). An input jump is solved to ``jtol``. Returns (status, iterations, evaluations,
    whether the step's start was solved: then its accelerations a_n are those of a solution)."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xscale, xlo, xhi, pscale, fcc, hpc, flags = v[:16]
    scr, tc, lin = v[17], v[19], v[20]
    free = _ix(ix, IX_FREE)
    res = _ix(ix, IX_RES)
    pslots = _ix(ix, IX_PRED)
    acts = _ix(ix, IX_ACTS)
    torque = _ix(ix, IX_TORQUE)
    n, nsh = free.size, N.size
    zc, rc, dp, _, _, zt, _, rt, _, _ = _lin_views(lin, scr, n, nsh, pslots.size)
    its = 0
    nev = 0
    nonpred = _ix(ix, IX_NONPRED)
    ctx = flags[2] != 0.0
    same = ctx and same_context(x, u, fc, hp, fcc, hpc, nonpred, acts)
    health_alone = ctx and not same and same_context(x, u, fc, hp, fcc, hp, nonpred, acts)
    # an input jump is looked for once (dp: the predicted increments, rewritten by _lin_advance),
    # where no change of context makes the step solve first anyway
    jump = (same or health_alone) and _jump(N, x, u, pslots, acts, pscale, nsh, dp)
    nref = lin[lin.size - nsh :]
    hj = v[22]
    kept = False  # zc, rc, tc set here (the health Jacobian's residual), not from x and out
    solved = False
    if health_alone and not jump:
        v[16][3 * n + C_LIN] = 0.0
        for i in range(n):
            zc[i] = x[free[i]] / xscale[i]
        if flags[0] != 0.0 and not _moved(N, nref, pscale) and _small(hp, hpc):
            # the kept matrices stay: the residual at the new health from dR/dh
            norm, k = _health_residual(
                zc,
                rc,
                tc,
                rt,
                x,
                free,
                xscale,
                res,
                torque,
                fc,
                hp,
                hpc,
                prm,
                tab,
                mb,
                out,
                hj,
                nsh,
            )
            kept = True
        else:
            # the matrices are refreshed below: the residual evaluated at the new health (their
            # base point), dR/dh recomputed where next needed
            norm = _residuals(
                zc, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, rc
            )
            k = 1
        nev += k
        same = norm <= HEALTH_SOFT
        if not same:
            flags[2] = 0.0  # solved below from this evaluation's point
            kept = False
    if not same or jump:
        v[16][3 * n + C_LIN] = 0.0
        if not same and not health_alone:
            _health_stale(hj, hp.size)  # a new flight condition or non-predicted actuator
        solved = True
        # an input jump (the flight condition unchanged) is solved to jtol only
        st, its, k = _solve_via_symbol(
            N, fb, prm, tab, mb, ix, jtol if jump else tol, maxit, SOLVE_START
        )
        nev += k
        if st != 0:
            return st, its, nev, True
    if not kept:
        for i in range(n):
            zc[i] = x[free[i]] / xscale[i]
            rc[i] = out[res[i]]
        for i in range(nsh):
            tc[i] = out[torque[i]]
    if _moved(N, nref, pscale):
        flags[0] = 0.0
    if flags[0] == 0.0:
        nev += _lin_refresh(fb, prm, tab, mb, ix, solved)
    return 0, its, nev, solved


@_jit
def _lin_refresh(fb, prm, tab, mb, ix, solved):
    """The kept matrices J, G, K recomputed by forward differences at the last evaluation
    (made current by :func:`_lin_start`; its residual and torques evaluated at x first where the
    step did not start with a solve), the speeds of the refresh kept, the health Jacobian marked
    stale. Returns the evaluations."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xscale, xlo, xhi, pscale = v[:13]
    flags, scr, tc, lin, hj = v[15], v[17], v[19], v[20], v[22]
    free = _ix(ix, IX_FREE)
    res = _ix(ix, IX_RES)
    pslots = _ix(ix, IX_PRED)
    torque = _ix(ix, IX_TORQUE)
    n, nsh = free.size, N.size
    zc, rc, _, _, _, zt, _, rt, _, _ = _lin_views(lin, scr, n, nsh, pslots.size)
    nref = lin[lin.size - nsh :]
    nev = 0
    for j in range(nsh):
        nref[j] = N[j]
    _health_stale(hj, hp.size)
    if not solved:
        # x has moved since out was evaluated (the heat soak advances the metal temperatures
        # after each step; a health change's residual may come from dR/dh): the forward
        # differences take the residual and torques of x itself as their base (see
        # REFRESH_BASE)
        _residuals(zc, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, rc)
        nev += 1
        for i in range(nsh):
            tc[i] = out[torque[i]]
    return nev + refresh(
        zc,
        rc,
        x,
        free,
        res,
        pslots,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        G,
        K,
        torque,
        tc,
        xscale,
        pscale,
        zt,
        rt,
        flags,
    )


@_jit
def _lin_advance(fb, prm, tab, mb, ix, h, trended):
    """The speeds advanced by the linearly implicit trapezoidal rule from the current last
    evaluation, the unknowns predicted on the manifold there (plus the last prediction error,
    extrapolated by its trend where ``trended``), and the one evaluation. Returns (status: 0, or
    2 for a singular matrix, residual norm, |dp|^2)."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xscale, xlo, xhi, pscale = v[:13]
    corr, scr, tc, lin = v[16], v[17], v[19], v[20]
    free = _ix(ix, IX_FREE)
    pslots = _ix(ix, IX_PRED)
    acts = _ix(ix, IX_ACTS)
    speeds = _ix(ix, IX_SPEEDS)
    n, nsh, np_ = free.size, N.size, pslots.size
    zc, rc, dp, _, z, _, r, _, dz, _ = _lin_views(lin, scr, n, nsh, np_)
    zpure = _zpure(lin, n, nsh)
    usec = corr[3 * n + C_LIN] != 0.0
    eprev, prev = _eprev(lin, n, nsh)
    trend = trended and usec and prev[0] != 0.0
    param_step(N, x, u, pslots, acts, pscale, nsh, dp)
    ok, w, W, dN = _manifold(
        J, G, K, rc, tc, dp, prm, _ix(ix, IX_INERTIA), pscale, h, lin, scr, n, nsh
    )
    if not ok:
        return 2, math.inf, 0.0
    # the unknowns predicted at the new speeds on the manifold (step-limited, clipped)
    big = 0.0
    for i in range(n):
        s = w[i]
        for j in range(nsh):
            s += W[i, j] * dN[j] / pscale[j]
        zpure[i] = zc[i] + s
        if trend:
            s += 2.0 * corr[C_LIN * n + i] - eprev[i]
        elif usec:
            s += corr[C_LIN * n + i]
        dz[i] = s
        big = max(big, abs(s))
    clipped_step(zc, dz, 1.0 if big <= MAX_STEP else MAX_STEP / big, xlo, xhi, xscale, z)
    pp = 0.0
    for j in range(np_):
        if j < nsh:
            dp[j] += dN[j] / pscale[j]
        pp += dp[j] * dp[j]
    for j in range(nsh):
        N[j] += dN[j]
        x[speeds[j]] = N[j]
    for j in range(acts.size):
        x[acts[j]] = u[j]
    norm = _residuals(
        z, x, free, xscale, _ix(ix, IX_RES), NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, r
    )
    return 0, norm, pp


@_inl
def _lin_substep(fb, prm, tab, mb, ix, h, tol, maxit, loose, retake):
    """One linearly implicit trapezoidal step of h (see the module docstring); an evaluation
    whose residual is below ``loose`` (LOOSE, or ACCEPT_1 for lin1) is accepted. With ``retake``,
    a step that did not start with a solve and whose evaluation took more than ``POOR_ITS``
    Newton iterations returns ``STATUS_RETAKE`` (the caller takes it again from its start)."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xscale, xlo, xhi, pscale, fcc, hpc, flags = v[:16]
    scr, tc, lin = v[17], v[19], v[20]
    free = _ix(ix, IX_FREE)
    pslots = _ix(ix, IX_PRED)
    torque = _ix(ix, IX_TORQUE)
    n, nsh = free.size, N.size
    zc, rc, dp, sscr, z, zt, r, rt, dz, M = _lin_views(lin, scr, n, nsh, pslots.size)
    pscale = v[12]
    n0 = v[18][2]  # the speeds at the step's start (Heun's stage buffer: unused here)
    for i in range(nsh):
        n0[i] = N[i]
    # lintrap solves an input jump to max(tol, JUMP_TOL), lin1 to tol
    jtol = tol if loose > LOOSE else max(tol, JUMP_TOL)
    st, its, nev, solved = _lin_start(fb, prm, tab, mb, ix, tol, maxit, jtol)
    if st != 0:
        return st, its, nev
    # lintrap extrapolates the prediction error by its trend; lin1, whose accepted residuals (up
    # to ACCEPT_1) make the error noisy, does not (with the trend: 1.28 -> 1.31 evaluations a
    # step in the staircase)
    st, norm, pp = _lin_advance(fb, prm, tab, mb, ix, h, loose <= LOOSE)
    if st != 0:
        flags[0] = 0.0
        return st, its, nev
    nev += 1
    if not (norm < math.inf):
        # the prediction left the physical range: solve at the new speeds from the last point
        for i in range(n):
            x[free[i]] = zc[i] * xscale[i]
        flags[2] = 0.0
        v[16][3 * n + C_LIN] = 0.0
        st, it, k = _solve_via_symbol(N, fb, prm, tab, mb, ix, tol, maxit, SOLVE_FINAL)
        return st, its + it, nev + k
    ss = pp
    for i in range(n):
        ss += (z[i] - zc[i]) ** 2
    if ss > SECANT_MIN * SECANT_MIN:
        secant_from(J, G, K, z, zc, r, rc, dp, pp, out, torque, tc, sscr)
    if norm > loose:
        rx = tc[nsh : 2 * nsh]
        for i in range(nsh):
            rx[i] = out[torque[i]]
        st, it, _, k, refreshed = newton_iterate(
            z,
            r,
            norm,
            x,
            free,
            xscale,
            xlo,
            xhi,
            _ix(ix, IX_RES),
            NO_TARGET,
            0.0,
            1.0,
            fc,
            hp,
            prm,
            tab,
            mb,
            out,
            J,
            max(tol, loose),
            maxit,
            MAX_STEP,
            JAC_BROYDEN,
            KEEP_J,
            pslots,
            pscale,
            G,
            torque,
            rx,
            K,
            zt,
            rt,
            dz,
            M,
        )
        its += it
        nev += k
        if refreshed:
            flags[1] = 1.0
        if st != 0:
            flags[0] = 0.0
            return st, its, nev
    _correct_speeds(N, out, J, K, z, r, prm, ix, h, lin, scr, v[16], n, nsh, tol, flags)
    for p in range(RECORRECT + 1):
        st, it, k = _settle(fb, prm, tab, mb, ix, tol, maxit, loose)
        its += it
        nev += k
        if st != 0:
            flags[0] = 0.0
            return st, its, nev
        if k == 0 or p == RECORRECT:
            break
        if not _recorrect(N, out, J, K, prm, ix, h, lin, scr, n0, pscale, n, nsh, tol, flags):
            break
    if retake and not solved and its > POOR_ITS:
        return STATUS_RETAKE, its, nev
    converged(fc, hp, fcc, hpc, flags)
    if its > POOR_ITS:
        # the kept matrices predict poorly here: the next step starts with a solve at its own
        # speeds and inputs (its accelerations a_n solved, not extrapolated through K and W)
        flags[2] = 0.0
    return 0, its, nev


@_jit
def _settle(fb, prm, tab, mb, ix, tol, maxit, loose):
    """Where the corrector moved the speeds by more than ``SETTLE`` (normalised) from those of
    the evaluation, the unknowns moved along the manifold's slope W to the corrected speeds and
    evaluated there (iterated to tol where the residual exceeds ``loose``): the reported outputs
    are then those of the reported speeds, not of the predictor's (which differ by the
    corrector's h^2/2 dA a, up to 1e-5 in a throttle transient, and by a different amount in
    every engine: a tracking filter's onboard model and the engine it tracks disagreed by that
    much). Returns (status, iterations, evaluations)."""
    v = _views(fb)
    N, x, u, fc, hp, out, J, G, K, xscale, xlo, xhi, pscale = v[:13]
    scr, lin = v[17], v[20]
    free = _ix(ix, IX_FREE)
    speeds = _ix(ix, IX_SPEEDS)
    n, nsh = free.size, N.size
    big = 0.0
    for j in range(nsh):
        big = max(big, abs(N[j] - x[speeds[j]]) / pscale[j])
    if big <= SETTLE:
        return 0, 0, 0
    W = as_matrix(lin, n, n, nsh)
    z = scr[0:n]
    zt = scr[n : 2 * n]
    r = scr[2 * n : 3 * n]
    rt = scr[3 * n : 4 * n]
    dz = scr[4 * n : 5 * n]
    M = as_matrix(scr, 9 * n, n, n)
    for i in range(n):
        s = 0.0
        for j in range(nsh):
            s += W[i, j] * (N[j] - x[speeds[j]]) / pscale[j]
        dz[i] = s
    for i in range(n):
        zt[i] = z[i]
    clipped_step(zt, dz, 1.0, xlo, xhi, xscale, z)
    for j in range(nsh):
        x[speeds[j]] = N[j]
    res = _ix(ix, IX_RES)
    norm = _residuals(z, x, free, xscale, res, NO_TARGET, 0.0, 1.0, fc, hp, prm, tab, mb, out, r)
    if not (norm < math.inf):
        for i in range(n):
            x[free[i]] = zt[i] * xscale[i]
        v[15][2] = 0.0
        st, it, k = _solve_via_symbol(N, fb, prm, tab, mb, ix, tol, maxit, SOLVE_FINAL)
        return st, it, k + 1
    if norm <= loose:
        return 0, 0, 1
    torque = _ix(ix, IX_TORQUE)
    tc = v[19]
    rx = tc[nsh : 2 * nsh]
    for i in range(nsh):
        rx[i] = out[torque[i]]
    st, it, _, k, refreshed = newton_iterate(
        z,
        r,
        norm,
        x,
        free,
        xscale,
        xlo,
        xhi,
        res,
        NO_TARGET,
        0.0,
        1.0,
        fc,
        hp,
        prm,
        tab,
        mb,
        out,
        J,
        tol,
        maxit,
        MAX_STEP,
        JAC_BROYDEN,
        KEEP_J,
        _ix(ix, IX_PRED),
        pscale,
        G,
        torque,
        rx,
        K,
        zt,
        rt,
        dz,
        M,
    )
    if refreshed:
        v[15][1] = 1.0
    return st, it, k + 1


@_inl
def _onto_manifold(J, r, w, M, tol, flags):
    """w = J^-1 r, the move of the last evaluation onto the solution manifold (its torques
    then move by -K w), or 0 where that evaluation is already on it to the solve's own tolerance
    (max |r| <= tol) or where the kept J amplifies the residual by more than ``W_GAIN`` (a
    secant-degraded J: w is then noise, not a correction; the matrices are marked stale and
    recomputed at the next step). Measured on reference-real's re-acceleration in P5 (t =
    18.6-18.8 s, 9-12 Newton iterations a step with the secant-updated J): the torques moved by
    J^-1 r of a converged point slowed the speeds by 4e-5 of N1 a step, 1e-3 of thrust in all."""
    rn = 0.0
    for i in range(r.size):
        rn = max(rn, abs(r[i]))
    ok = rn > tol and _lu_solve(J, r, w, M)
    if ok:
        wn = 0.0
        for i in range(w.size):
            wn = max(wn, abs(w[i]))
        if wn > W_GAIN * rn:
            ok = False
            flags[0] = 0.0
    if not ok:
        for i in range(w.size):
            w[i] = 0.0


@_inl
def _recorrect(N, out, J, K, prm, ix, h, lin, scr, n0, pscale, n, nsh, tol, flags):
    """The trapezoidal corrector again, with the accelerations of the evaluation :func:`_settle`
    made at the corrected speeds: N = N_n + h/2 (a_n + a(N)), a fixed-point iteration of the
    trapezoidal rule (each pass shrinks the speeds' error by h/2 |da/dN|, <= 0.1 at 0.02 s).
    The first corrector is exact to second order only where the predictor's speeds are close:
    where the kept A is far off (a refresh across a strongly curved stretch of the maps, e.g.
    reference-real's re-acceleration in P5 at t = 18.7 s, where even Heun's solves take 9-12
    iterations) its error, h/2 a' (dN - dN_exact), reached 4.6e-5 of N1 a step and 6.4e-4 of
    thrust in closed loop. Returns whether the speeds moved by more than ``SETTLE``
    (normalised): then the caller evaluates there again (at most ``RECORRECT`` times)."""
    o = n + n * nsh
    ha = lin[o : o + nsh]
    w = lin[0:n]
    r = scr[2 * n : 3 * n]  # the residual of _settle's evaluation
    M = as_matrix(scr, 9 * n, n, n)
    _onto_manifold(J, r, w, M, tol, flags)
    torque = _ix(ix, IX_TORQUE)
    jslots = _ix(ix, IX_INERTIA)
    big = 0.0
    for i in range(nsh):
        t = out[torque[i]]
        for k in range(n):
            t -= K[i, k] * w[k]
        nn = n0[i] + 0.5 * (ha[i] + h * RPM_PER_RAD_S / prm[jslots[i]] * t)
        big = max(big, abs(nn - N[i]) / pscale[i])
        N[i] = nn
    return big > SETTLE


@_inl
def _correct_speeds(N, out, J, K, z, r, prm, ix, h, lin, scr, corr, n, nsh, tol, flags):
    """The trapezoidal corrector of the speeds: N = N_n + h/2 (a_n + a_e), a_e the accelerations
    at the step's last evaluation (its torques moved onto the solution manifold, K J^-1 r). The
    linearly implicit step alone is second order only with the exact A = da/dN; the kept A
    (secant-updated, refreshed after REFRESH_DN) errs by dA and leaves h^2/2 dA a a step, which
    the corrector removes (N_n + h/2 (a_n + a(N_n + dN)) - (N_n + dN) = h^2/2 (a' - A) a +
    O(h^3)), at no evaluation. The unknowns and outputs stay those of the evaluation at
    N_n + dN (x keeps those speeds): the next step's prediction starts from there with the
    speed change N - (N_n + dN) as part of its parameter step.

    Also keeps the error of this step's prediction on the manifold, (z - J^-1 r) - z_pred
    (``corr``, slot C_LIN): the next step adds it to its own prediction (the error varies
    slowly along a transient), which leaves a residual of third order."""
    o = n + n * nsh
    ha = lin[o : o + nsh]
    dN = lin[o + nsh : o + 2 * nsh]
    w = lin[0:n]
    M = as_matrix(scr, 9 * n, n, n)
    _onto_manifold(J, r, w, M, tol, flags)
    zpure = _zpure(lin, n, nsh)
    eprev, prev = _eprev(lin, n, nsh)
    prev[0] = corr[3 * n + C_LIN]
    for i in range(n):
        eprev[i] = corr[C_LIN * n + i]
        corr[C_LIN * n + i] = z[i] - w[i] - zpure[i]
    corr[3 * n + C_LIN] = 1.0
    torque = _ix(ix, IX_TORQUE)
    jslots = _ix(ix, IX_INERTIA)
    for i in range(nsh):
        t = out[torque[i]]
        for k in range(n):
            t -= K[i, k] * w[k]
        N[i] += 0.5 * (ha[i] + h * RPM_PER_RAD_S / prm[jslots[i]] * t) - dN[i]


@_inl
def _lintrap(fb, prm, tab, mb, ix, h, substeps, tol, maxit, loose):
    """``substeps`` linearly implicit steps of h; a failed one (or one whose start the kept
    matrices predicted poorly: ``STATUS_RETAKE``) is retried once from the step's start with a
    fresh solve and fresh matrices."""
    v = _views(fb)
    N, x, out, flags = v[0], v[1], v[5], v[15]
    save = v[21]
    nsh, nx = N.size, x.size
    its = 0
    nevs = 0
    st = 0
    for attempt in range(2):
        for _ in range(substeps):
            st, it, nev = call_lin_substep(
                fb, mb, tab, ix, float(h), float(tol), int(maxit), float(loose), int(attempt == 0)
            )
            its += it
            nevs += nev
            if st != 0:
                break
        if st == 0 or attempt == 1:
            break
        _restore(N, x, out, save, nsh, nx)
        flags[0] = 0.0
        flags[2] = 0.0
        corr = v[16]
        corr[corr.size - 3 + C_LIN] = 0.0
    return st, its, nevs


@_inl
def _eprev(lin, n, nsh):
    """The prediction error of the step before the last (n values) and whether it is valid (a
    step whose own last error was valid kept it): the next prediction extrapolates the two."""
    o = lin.size - nsh - 2 * n - 1
    return lin[o : o + n], lin[o + n : o + n + 1]


@_inl
def _zpure(lin, n, nsh):
    """The last step's prediction on the manifold, before the kept prediction error is added."""
    return lin[lin.size - nsh - n : lin.size - nsh]


@_jit
def retake(fb):
    """The engine in ``fb`` put back to the start of its last step (speeds, unknowns, outputs),
    its kept matrices and solution marked stale: the step taken again from there solves at its
    start to tol (an input jump too) with fresh matrices, as the retry of a
    failed step does (:func:`_lintrap`). :func:`turbotrack.engine.stepping.eng_step` retakes a
    step that ended beyond a surge line."""
    v = _views(fb)
    N, x, out, flags, save = v[0], v[1], v[5], v[15], v[21]
    _restore(N, x, out, save, N.size, x.size)
    flags[0] = 0.0
    flags[2] = 0.0
    corr = v[16]
    corr[corr.size - 3 + C_LIN] = 0.0


@_inl
def _restore(N, x, out, save, nsh, nx):
    for i in range(nsh):
        N[i] = save[i]
    for i in range(nx):
        x[i] = save[nsh + i]
    for i in range(out.size):
        out[i] = save[nsh + nx + i]


@_inl
def tstep(fb, mb, tab, ix, dt, substeps, tol, maxit):
    """Advance the engine held in ``fb`` by ``dt`` [s] in ``substeps`` steps of its method.

    Returns (status, iterations, evaluations). On failure (status != 0) the speeds, unknowns and
    outputs are restored to their values at the start of the step and the kept Jacobian is
    marked stale.
    """
    v = _views(fb)
    N, x, out, flags, save = v[0], v[1], v[5], v[15], v[21]
    nsh, nx = N.size, x.size
    for i in range(nsh):
        save[i] = N[i]
    for i in range(nx):
        save[nsh + i] = x[i]
    for i in range(out.size):
        save[nsh + nx + i] = out[i]
    prm = prm_view(mb)
    h = dt / substeps
    method = int(fb[H_METHOD])
    if method == M_HEUN:
        st, its, nevs = _heun(fb, prm, tab, mb, ix, h, substeps, tol, maxit)
    else:
        loose = ACCEPT_1 if method == M_LIN1 else LOOSE
        st, its, nevs = _lintrap(fb, prm, tab, mb, ix, h, substeps, tol, maxit, loose)
    if st == 0:
        for i in range(nsh):
            if not (N[i] > 0.0 and N[i] < math.inf):
                st = STATUS_BAD_SPEED
    if st != 0:
        _restore(N, x, out, save, nsh, nx)
        flags[0] = 0.0
        flags[2] = 0.0
    return st, its, nevs


# ------------------------------------------------------------------- the parts' C functions
# (compiled, or loaded from numba's cache, as the module is imported; stubs in the loop's compile
# worker: turbotrack.compile_workers)
def solve_twice_cfunc(pnt, nnt, pfb, nfb, pmb, nmb, ptab, ntab, pix, nix, tol, maxit, kind, pinfo):
    Nt = carray(address_as_pointer(pnt), (nnt,), np.float64)
    fb, mb, tab, ix = step_buffers(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix)
    st, its, nevs = _solve_twice(Nt, fb, prm_view(mb), tab, mb, ix, tol, maxit, kind)
    return report(pinfo, st, its, nevs)


solve_twice_cfunc = compile_part(SOLVE_SYMBOL, c_signature(5, SOLVE_SCALARS), solve_twice_cfunc)


def lin_substep_cfunc(
    pfb, nfb, pmb, nmb, ptab, ntab, pix, nix, h, tol, maxit, loose, retake, pinfo
):
    fb, mb, tab, ix = step_buffers(pfb, nfb, pmb, nmb, ptab, ntab, pix, nix)
    st, its, nevs = _lin_substep(fb, prm_view(mb), tab, mb, ix, h, tol, maxit, loose, retake != 0)
    return report(pinfo, st, its, nevs)


lin_substep_cfunc = compile_part(
    LIN_SUBSTEP_SYMBOL, c_signature(4, LIN_SUBSTEP_SCALARS), lin_substep_cfunc
)
