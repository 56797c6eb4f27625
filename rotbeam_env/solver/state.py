"""The integrator's per-sample state, grouped by meaning (B samples, n modes, k low modes).

The numpy step (`substep`) and the compiled one (`compiled.bridge`) read and update the same
objects: the modal state, the history of rho, the re-linearised low modes, the hub's rates at
the last step end, the chord Newton's matrices, the failure and validity records and the run's
statistics. Each knows how to put samples back at rest (`reset`, for the resets of a vector
environment).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class ModalState:
    """eta [m-ish modal amplitude] and eta' [1/s] of B samples in the mass-normalised modes, (B, n) each."""

    eta: np.ndarray
    deta: np.ndarray

    @classmethod
    def at_rest(cls, B: int, n: int) -> ModalState:
        return cls(np.zeros((B, n)), np.zeros((B, n)))

    def reset(self, idx) -> None:
        self.eta[idx] = 0.0
        self.deta[idx] = 0.0


@dataclass
class RhoHistory:
    """rho at the start of the next step (r0) and at the start of the last one (r_prev), (B, n), with
    the last step's length tau_prev [s] and whether there was one (has_prev), (B,): the predictor
    extrapolates rho through them, and the damped stiff modes take rho quadratic through them."""

    r0: np.ndarray
    r_prev: np.ndarray
    tau_prev: np.ndarray
    has_prev: np.ndarray

    @classmethod
    def starting_at(cls, r0: np.ndarray) -> RhoHistory:
        """A start with nothing to extrapolate from."""
        B = r0.shape[0]
        return cls(r0, np.zeros_like(r0), np.ones(B), np.zeros(B, bool))

    def add_jump(self, jump: np.ndarray) -> None:
        """rho(t+) - rho(t-) added to r0 and to the past value (the extrapolation carries over)."""
        self.r0 = self.r0 + jump
        self.r_prev = self.r_prev + jump

    def reset(self, idx) -> None:
        """At rest with the hub at rest rho = 0; nothing to extrapolate from. (Copies first: the
        last Step's arrays may share r0's memory.)"""
        self.r0 = self.r0.copy()
        self.r_prev = self.r_prev.copy()
        self.r0[idx] = self.r_prev[idx] = 0.0
        self.has_prev[idx] = False


@dataclass
class LowModes:
    """The k low modes (those the step resolves) re-linearised every step: their stiffness carries
    the step's mean centrifugal term psi'^2 (g - 1) (`rho.stiffening`).

    g1 (B, k): g - 1 per unit psi'^2 [-]; shift (B, k): this step's psi'^2 (g - 1) [1/s^2], moved
    out of rho into the propagator."""

    k: int
    g1: np.ndarray
    shift: np.ndarray

    def reset(self, idx, g1: np.ndarray) -> None:
        self.g1[idx] = g1
        self.shift[idx] = 0.0


@dataclass
class HubEnd:
    """The hub's rates where the last step ended: t (B,) [s], psi' w (B,) [rad/s] and, when known,
    psi'' a (B,) [rad/s^2] from the left (psi' is continuous: the next step starts from w); and
    `advance`, (psi', psi'') where the last advance ended, from which set_law(continuous) jumps."""

    t: np.ndarray | None = None
    w: np.ndarray | None = None
    a: np.ndarray | None = None
    advance: tuple | None = None

    def forget_step(self) -> None:
        self.t = self.w = self.a = None

    def reset(self, idx) -> None:
        """Samples idx with the hub at rest."""
        w, a = (np.array(x, float) for x in self.advance)
        w[idx] = a[idx] = 0.0
        self.advance = (w, a)
        self.forget_step()


@dataclass
class ChordState:
    """The chord Newton's state per sample: whether a sample is on Newton (it needed it in its last
    step), and its last Newton matrix, as an inverse Jinv (the numpy path) or as LU factors with
    pivots (the compiled path), (B, n, n), each with a flag (B,) saying it is usable."""

    newton: np.ndarray
    Jinv: np.ndarray
    J_ok: np.ndarray
    LU: np.ndarray
    piv: np.ndarray
    LU_ok: np.ndarray

    @classmethod
    def empty(cls, B: int, n: int) -> ChordState:
        return cls(
            np.zeros(B, bool),
            np.full((B, n, n), np.nan),
            np.zeros(B, bool),
            np.full((B, n, n), np.nan),
            np.zeros((B, n), np.int64),
            np.zeros(B, bool),
        )

    def invalidate(self, idx) -> None:
        """Forget the matrices of samples idx (their state jumped: a reset, an impulse)."""
        self.J_ok[idx] = self.LU_ok[idx] = False

    def reset(self, idx) -> None:
        self.newton[idx] = False
        self.invalidate(idx)


@dataclass
class Records:
    """Failure flags per sample: failed (B,) (the state is frozen from t_fail [s] on), diverged (B,)
    (the failure was a divergence, not a failed solve); and q_end (B, nf) [m, rad], the free dofs at
    the last step end (the Eq. 37 integrand's trapezoid)."""

    failed: np.ndarray
    diverged: np.ndarray
    t_fail: np.ndarray
    q_end: np.ndarray

    @classmethod
    def clean(cls, B: int, nf: int) -> Records:
        return cls(np.zeros(B, bool), np.zeros(B, bool), np.full(B, np.inf), np.zeros((B, nf)))

    def reset(self, idx) -> None:
        self.failed[idx] = self.diverged[idx] = False
        self.t_fail[idx] = np.inf
        self.q_end[idx] = 0.0


@dataclass
class Stats:
    steps: int = 0  # global steps taken
    substeps: int = 0  # steps including restarts at breakpoints
    evaluations: int = 0  # evaluations of rho (batched)
    newton_samples: int = 0  # sample-steps that needed Newton
    jacobians: int = 0  # Newton Jacobians formed (per sample)
    retries: int = 0  # sample-steps taken again in halves after a failed solve (retry)
    max_slope: np.ndarray | None = None  # (B,) max |v'| over the beam and time [rad]
    max_rotation: np.ndarray | None = None  # (B,) max |theta| [rad]
    q_norm2_integral: np.ndarray | None = None  # (B,) int ||q||^2 dt (Eq. 37 integrand) [m^2 s]
    # the co-rotational model's small-strain record (fem.corotational.validity; zero for the others)
    max_strain: np.ndarray | None = None  # (B,) max axial strain of an element [-]
    max_local_rotation: np.ndarray | None = None  # (B,) max end rotation relative to an element's chord [rad]

    RECORDS = ("max_slope", "max_rotation", "q_norm2_integral", "max_strain", "max_local_rotation")

    @classmethod
    def of(cls, B: int) -> Stats:
        return cls(**{name: np.zeros(B) for name in cls.RECORDS})

    def reset(self, idx) -> None:
        for name in self.RECORDS:
            getattr(self, name)[idx] = 0.0


@dataclass
class StepperState:
    """Everything a step reads and updates, by group."""

    modal: ModalState
    history: RhoHistory
    low: LowModes
    hub: HubEnd
    chord: ChordState
    records: Records
    stats: Stats = field(default_factory=Stats)
