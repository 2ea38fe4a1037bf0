"""The paper's printed linear model and gains (Li, Sun, Wang 2011, sections 2 and 3).

A second, small reference model (design point H = 0, Ma = 0, PLA 70 deg, healthy), transcribed
from the paper's text. Normalized like ours (relative deviations), states [N1, N2], inputs
[Wf, A8], measured outputs [N1, N2, P3, T46], tuners the efficiency deltas of
[fan, HPC, LPT, HPT] (our fan_eff, hpc_eff, lpt_eff, hpt_eff).

Transcription and known misprints (see ``shared/paper/README.md``):

- The paper labels the 2x6 block of the augmented A_bar's top rows as "A": the plant A is its
  first two columns and G_eta its columns 3-6 (the four bottom rows are zero).
- B_bar and D_bar are printed with a transpose sign that does not belong there for B_bar (the
  bracket already reads as the 6x2 B_bar = [B; O]) and that does belong for D_bar (the bracket is
  2x4, D_bar = its transpose, 4x2). So B = [[-0.14, 2.01], [0.27, 0.19]] (rows dN1, dN2; columns
  Wf, A8) and D rows P3 = [0.69, -0.21], T46 = [0.19, -0.08].
- C_bar (KTF, section 2) and Cp (CTF, section 3) print different state columns for the P3 and T46
  rows: C_bar gives P3 [-0.14, -0.003], T46 [0.30, 0.28]; Cp gives P3 [-0.66, 3.89],
  T46 [0.31, -0.66]. Both are kept (``C`` from C_bar, ``Cp``). H_eta (C_bar's tuner columns)
  equals Dp.
- The CTF design (eq. 9-10) drops a term: with e = y_e - (Cp dx + Dp eta), de/dt carries
  -Dp d_eta/dt, so the consistent augmented input matrix is [Bp; -Dp]; as printed, [Bp; 0], the
  pair is only rank 4 of 6 controllable and the LQR has no solution. ``ctf_augmented(fixed=True)``
  gives the corrected one.
- The printed KTF gain Kf cannot be reproduced from the printed A_bar, C_bar, Q = 0.002^2 I6,
  R = 0.002^2 I4 (the Riccati solution differs by up to about 1 per element); it is kept as
  printed. Ke, Kx (eq. 13, d_eta = Ke * int(e) + Kx * dx) are kept as printed too.
- A has eigenvalues about -1.59 and -4.22 rad/s.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .linearize import LinearModel

__all__ = ["PaperModel", "paper_model"]

# A_bar top rows as printed (2 x 6): [A | G_eta]
_ABAR_TOP = [[-4.79, 12.20, 1.93, -1.49, 9.01, -5.16], [-0.15, -1.02, 0.50, -0.19, -1.88, -0.65]]
_B = [[-0.14, 2.01], [0.27, 0.19]]
_CBAR = [
    [1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, 1.0, 0.0, 0.0, 0.0, 0.0],
    [-0.14, -0.003, -0.13, -0.52, 0.97, -0.51],
    [0.30, 0.28, 0.50, 1.10, 0.04, -0.01],
]
_DBAR_PRINTED = [
    [0.0, 0.0, 0.69, 0.19],  # printed 2x4, to be transposed
    [0.0, 0.0, -0.21, -0.08],
]
_KF = [
    [2.04, -0.40, -0.90, -0.33],
    [0.54, 0.56, -0.82, -0.03],
    [0.08, -0.59, -0.29, 0.65],
    [-0.27, 0.15, -0.12, 0.55],
    [-0.03, -0.59, 0.77, -0.04],
    [-0.82, 0.20, 0.27, 0.18],
]
_AP = [[-4.79, 12.20], [-0.15, -1.02]]
_BP = [[1.93, -1.49, 9.01, -5.16], [0.50, -0.19, -1.88, -0.65]]
_CP_PRINTED = [
    [1.00, 0.00, -0.66, 0.31],  # printed 2x4, to be transposed
    [0.00, 1.00, 3.89, -0.66],
]
_DP = [
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [-0.13, -0.52, 0.97, -0.51],
    [0.50, 1.10, 0.04, -0.01],
]
_KE = [
    [15.51, 43.82, -19.76, 18.99],
    [-2.93, -18.78, -11.62, 18.94],
    [15.24, -16.02, -6.36, -5.25],
    [-3.85, 1.01, -24.86, -67.43],
]
_KX = [[-4.49, -6.39], [0.65, 4.12], [-4.56, 8.04], [-0.23, 6.98]]


def _ro(a):
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class PaperModel:
    """The paper's printed matrices. ``model`` is the KTF-section model as a :class:`LinearModel`
    (A, B, G from A_bar/B_bar; C, H from C_bar; D from D_bar; no unmeasured outputs: the paper does
    not print Cz, Dz, M). Ap, Bp, Cp, Dp are section 3's plant (eq. 8); Kf the printed KTF gain
    [6 x 4], Ke [4 x 4] and Kx [4 x 2] the printed CTF gains; Q, R the KTF covariances."""

    model: LinearModel
    Ap: np.ndarray
    Bp: np.ndarray
    Cp: np.ndarray
    Dp: np.ndarray
    Kf: np.ndarray
    Ke: np.ndarray
    Kx: np.ndarray
    Q: np.ndarray = field(default_factory=lambda: _ro(0.002**2 * np.eye(6)))
    R: np.ndarray = field(default_factory=lambda: _ro(0.002**2 * np.eye(4)))
    notes: str = __doc__

    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A [rad/s] (slowest first)."""
        return self.model.eigenvalues()

    def ctf_augmented(self, fixed: bool = True):
        """(A_bar, B_bar) of the CTF design (eq. 10) on [dx_dot; e]: A_bar = [[Ap, 0], [-Cp, 0]],
        B_bar = [Bp; -Dp] when ``fixed`` (the consistent form), [Bp; 0] as printed otherwise."""
        Abar = np.block([[self.Ap, np.zeros((2, 4))], [-self.Cp, np.zeros((4, 4))]])
        Bbar = np.vstack([self.Bp, -self.Dp if fixed else np.zeros((4, 4))])
        return Abar, Bbar

    def to_dict(self) -> dict:
        d = self.model.to_dict()
        for k in ("Ap", "Bp", "Cp", "Dp", "Kf", "Ke", "Kx"):
            d[k] = np.asarray(getattr(self, k)).tolist()
        return d


def paper_model() -> PaperModel:
    """The paper's printed design-point model and gains (see the module docstring for misprints)."""
    abar = np.array(_ABAR_TOP)
    cbar = np.array(_CBAR)
    model = LinearModel(
        A=abar[:, :2],
        B=np.array(_B),
        G=abar[:, 2:],
        C=cbar[:, :2],
        H=cbar[:, 2:],
        D=np.array(_DBAR_PRINTED).T,
        Cz=np.zeros((0, 2)),
        Dz=np.zeros((0, 2)),
        M=np.zeros((0, 4)),
        outputs=("N1", "N2", "P3", "T46"),
        unmeasured=(),
        tuners=("fan_eff", "hpc_eff", "lpt_eff", "hpt_eff"),
        alt_m=0.0,
        mach=0.0,
        label="paper",
    )
    return PaperModel(
        model=model,
        Ap=_ro(_AP),
        Bp=_ro(_BP),
        Cp=_ro(np.array(_CP_PRINTED).T),
        Dp=_ro(_DP),
        Kf=_ro(_KF),
        Ke=_ro(_KE),
        Kx=_ro(_KX),
    )
