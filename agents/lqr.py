"""LQR tracking of the cycloidal reference on a reduced modal model, with a steady-state Kalman filter.

Reduced model (continuous time)
-------------------------------
The NOMINAL plant of an env config: the non-rotating modes of the beam at the mean springs and
clamping angle (rotbeam_env.solver.stepper.modal_system, the same basis as the environment's
integrator), of which the first `n_modes` bending modes are kept. The hub angle psi is a double
integrator of the held hub acceleration u, and u excites the modes through the tangential load
of Eq. 28 (rho contains -psi'' Phi^T f_T):

    psi'' = u,
    eta_i'' + c_i eta_i' + omega_i^2 eta_i = -fT_i u,         i = 1 .. n_modes.

Neglected: the centrifugal and Coriolis terms of rho (psi'^2 (Phi^T f_A + eta), Ghat (psi''/2 eta
+ psi' eta')), the non-linear force and the modes above n_modes. The hub rates of the task are
small against the first frequency (SlewFlexible: psi' <= 0.4 rad/s, omega_1 = 13.3 rad/s,
psi'^2 / omega_1^2 ~ 1e-3), so these terms shift the frequencies by ~0.1 % and force the beam
by ~1e-3 of the tangential load; the higher modes are driven by fT_i / omega_i^2, two orders
below the first one. The model is linear time-invariant.

State z = (psi, psi', eta_1..k, eta_1'..k'), input u [rad/s^2]. Discretised with a zero-order
hold over control.dt (exact: expm of the augmented matrix [[F, G], [0, 0]]), which is how the
environment applies an action (held over the interval); the hub part is then exactly the plant's
psi += psi' dt + u dt^2 / 2, psi' += u dt.

Control law
-----------
Error state x = z - z_ref with psi_ref the cycloidal rest-to-rest law of the observed task
(psi*, T0) and z_ref(t) = (psi_ref, psi_ref', eta_qs, eta_qs'), eta_qs = -fT psi_ref'' / omega^2
the quasi-static deflection of the reference (eta_qs' = -fT psi_ref''' / omega^2); the
feedforward u_ff is the interval-mean reference acceleration (agents.policies, module
docstring), which makes the hub follow psi_ref at the interval boundaries. The modal reference
matters: with z_ref = (psi_ref, psi_ref', 0, 0) the regulator fights the quasi-static bending that
any acceleration must cause, holds the hub back and overshoots the target (measured on
SlewFlexible-v0: residual RMS 4.7e-3 m, worse than the cycloidal law alone); about the
quasi-static state only the vibration is penalised (1.3e-4 m). Both vanish after T0, so the
error is then the true state. The feedback du = -K x regulates the hub error and damps the
vibration the feedforward (or a tip impulse) excites. K is the discrete LQR gain of

    J = sum_k x_k^T Q x_k + du_k^T R du_k,
    x^T Q x = (e_psi / s_psi)^2 + (e_rate / s_rate)^2
              + sum_i [(Phi_tip,i eta_i / s_v)^2 + (Phi_tip,i eta_i' / (omega_i s_v))^2],
    du^T R du = (du / s_u)^2,

(Bryson scaling: the tip deflection of each mode and its velocity per omega_i, both in metres of
tip motion), solved with scipy.linalg.solve_discrete_are. The action is
clip((u_ff - K x) / max_accel, -1, 1).

Estimator: a steady-state (discrete) Kalman filter
---------------------------------------------------
The observation gives the hub angle error and rate, tip_v, tip_v_dot and the root strain (scaled
by the Core's scales, with the config's sensor noise) but not the modal coordinates. A static
least-squares reconstruction from the three beam signals would pass the sensor noise straight
into the feedback (and, with two modes and three signals, has little redundancy); the Kalman
filter of the same discrete model weighs the signals by their noise, uses the known input (the
applied action, obs "last_action", which carries no noise), and follows the modes between
samples. It is therefore the choice here. Measurement model y = C z + v:

    angle   = psi (from angle_error: psi = psi* - angle_error psi_s),   rate = psi',
    tip_v   = sum_i Phi_tip,i eta_i,   tip_v_dot = sum_i Phi_tip,i eta_i',
    root_strain = sum_i (row_root . Phi[:, i]) eta_i   (rotbeam_env.envs.plant.root_strain_row),

with R = diag(std^2) from disturbance.noise (in each signal's physical units), floored at
`noise_floor` of the scale (a positive definite R when the noise is off; it also stands for the
unmodelled modes). Process noise Q_w: random increments of the modal velocities (std
`process_modal` per step, modal units) standing for the tip impulses, the model error (random
springs, clamping angle and ply modulus: frequencies off by a few per cent) and the neglected
rotation terms, and of the hub rate (`process_hub` [rad/s] per step). The filter runs in absolute
coordinates (z, not x), predict then update: z_k|k-1 = A z_k-1|k-1 + B u_k-1,
z_k|k = z_k|k-1 + L (y_k - C z_k|k-1), L = P C^T (C P C^T + R)^-1 with P the predicted
steady-state covariance (solve_discrete_are(A^T, C^T, Q_w, R)).

Two modes are retained by default: with one, the second mode (83 rad/s, below the 157 rad/s
Nyquist frequency of the 20 ms interval, and dominant in the root strain per unit eta) is
unmodelled in the filter and the loop spills over into it (SlewFlexible-v0: the action
saturates, residual RMS 6e-3 m).

Policy state (SB3 recurrent convention): `state` is the filter estimate z, (nz,) for one
observation, (N, nz) for a batch, one row per environment; rows where
`episode_start` is True (and every row when state is None) restart from rest, z = 0 (every
episode starts with the plant at rest), before the update with the current observation.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.linalg

from rotbeam_env.envs.config import EnvConfig, load_env_config
from rotbeam_env.laws import make_law

from .rule import RulePolicy
from .shaping import nominal_first_mode

#: The signals the filter can use, in the rows of ReducedModel.measurement_matrix; an env observes some of them
_SIGNALS = ("angle_error", "rate", "tip_v", "tip_v_dot", "root_strain")


@dataclass(frozen=True)
class ReducedModel:
    """Continuous (F, G) and ZOH-discrete (A, B) reduced model; z = (psi, psi', eta, eta')."""

    omega: np.ndarray  # (k,) [rad/s]
    c: np.ndarray  # (k,) [1/s]
    fT: np.ndarray  # (k,) modal tangential load
    tip: np.ndarray  # (k,) Phi[tip_v, i]
    strain: np.ndarray  # (k,) root strain per unit eta_i
    dt: float
    F: np.ndarray
    G: np.ndarray
    A: np.ndarray
    B: np.ndarray

    @property
    def k(self) -> int:
        return self.omega.size

    @property
    def nz(self) -> int:
        return 2 + 2 * self.k

    def measurement_matrix(self) -> np.ndarray:
        """C (5, nz): angle psi, rate psi', tip_v, tip_v_dot, root strain (physical units)."""
        k = self.k
        C = np.zeros((5, self.nz))
        C[0, 0] = C[1, 1] = 1.0
        C[2, 2 : 2 + k] = self.tip
        C[3, 2 + k :] = self.tip
        C[4, 2 : 2 + k] = self.strain
        return C


def continuous_matrices(omega, c, fT) -> tuple[np.ndarray, np.ndarray]:
    """(F, G) of z' = F z + G u for psi'' = u, eta'' + c eta' + omega^2 eta = -fT u."""
    omega, c, fT = (np.atleast_1d(np.asarray(v, float)) for v in (omega, c, fT))
    k = omega.size
    nz = 2 + 2 * k
    F = np.zeros((nz, nz))
    G = np.zeros((nz, 1))
    F[0, 1] = 1.0
    G[1, 0] = 1.0
    e, d = slice(2, 2 + k), slice(2 + k, nz)
    F[e, d] = np.eye(k)
    F[d, e] = -np.diag(omega**2)
    F[d, d] = -np.diag(c)
    G[d, 0] = -fT
    return F, G


def zoh(F: np.ndarray, G: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation: expm([[F, G], [0, 0]] dt) = [[A, B], [0, I]]."""
    n, m = G.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n], M[:n, n:] = F, G
    E = scipy.linalg.expm(M * dt)
    return E[:n, :n], E[:n, n:]


def reduced_model(config: EnvConfig, n_modes: int = 2) -> ReducedModel:
    """The reduced modal model of the nominal plant of `config` (module docstring)."""
    from rotbeam_env.envs import randomize
    from rotbeam_env.envs.plant import root_strain_row
    from rotbeam_env.simulate import model_from_config
    from rotbeam_env.solver.stepper import modal_system

    model = model_from_config(config.plant)
    m = randomize.means(config, model.k_auto)
    s = modal_system(model, m["hub.k_v"], m["hub.k_theta"], m["beam.clamp_angle"], tuple(config.plant.damping.zeta))
    k = int(n_modes)
    if not 1 <= k <= s.omega.shape[1]:
        raise ValueError(f"n_modes = {n_modes} is not admissible: must be in [1, {s.omega.shape[1]}]")
    row = root_strain_row(model, config.plant)[0]
    Phi = s.Phi[0]
    omega, c, fT = s.omega[0, :k], s.c[0, :k], s.fT[0, :k]
    F, G = continuous_matrices(omega, c, fT)
    A, B = zoh(F, G, config.control.dt)
    return ReducedModel(
        omega=omega.copy(),
        c=c.copy(),
        fT=fT.copy(),
        tip=Phi[model.tip_v, :k].copy(),
        strain=(row @ Phi)[:k].copy(),
        dt=config.control.dt,
        F=F,
        G=G,
        A=A,
        B=B,
    )


def lqr_weights(rm: ReducedModel, s_psi: float, s_rate: float, s_v: float, s_u: float) -> tuple[np.ndarray, np.ndarray]:
    """(Q, R) of the module docstring."""
    k = rm.k
    Q = np.zeros((rm.nz, rm.nz))
    Q[0, 0] = 1.0 / s_psi**2
    Q[1, 1] = 1.0 / s_rate**2
    idx = np.arange(k)
    Q[2 + idx, 2 + idx] = (rm.tip / s_v) ** 2
    Q[2 + k + idx, 2 + k + idx] = (rm.tip / (rm.omega * s_v)) ** 2
    return Q, np.array([[1.0 / s_u**2]])


def dlqr(A, B, Q, R) -> tuple[np.ndarray, np.ndarray]:
    """(K, P): u = -K x minimises sum x^T Q x + u^T R u; P the cost-to-go matrix."""
    P = scipy.linalg.solve_discrete_are(A, B, Q, R)
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return K, P


class LQRPolicy(RulePolicy):
    """Cycloidal feedforward + LQR feedback on the reduced modal model, steady-state Kalman filter.

    Parameters (defaults tuned on SlewFlexible-v0): `n_modes` retained bending modes; the Bryson
    scales of the LQR weights `s_psi` [rad], `s_rate` [rad/s], `s_v` [m of tip motion], `s_u`
    [rad/s^2]; the estimator's `noise_floor` (fraction of each signal's scale), `process_modal`
    (std of the modal velocity increment per step [modal units / s]) and `process_hub` (std of the
    hub rate increment per step [rad/s]); `fade` = (a, b) [s]: the gains on the modal states fall
    linearly to 0 between T0 + a and T0 + b (None: never). Why: the tip signals carry 2 % sensor
    noise (0.7 mm on SlewFlexible, twice the residual vibration that is left), so a vibration loop
    that stays on keeps the hub jittering and the episode ends 1-5 mrad/s off rest (measured: 16
    of 64 held-out episodes reached the 1e-3 rad, 1e-3 rad/s target; with the fade from T0 + 1 s
    to T0 + 1.5 s and s_psi 5e-4 rad, 64 of 64, at a residual RMS of 0.36 mm instead of 0.32 mm).
    """

    name = "lqr"

    def __init__(
        self,
        config: EnvConfig,
        n_modes: int = 2,
        s_psi: float = 5e-4,
        s_rate: float = 1e-2,
        s_v: float = 1e-4,
        s_u: float = 1.0,
        noise_floor: float = 2e-3,
        process_modal: float = 2e-3,
        process_hub: float = 1e-4,
        fade: tuple[float, float] | None = (1.0, 1.5),
    ):
        super().__init__(config)
        self.model = rm = reduced_model(config, n_modes)
        self.Q, self.R = lqr_weights(rm, s_psi, s_rate, s_v, s_u)
        self.K, self.P = dlqr(rm.A, rm.B, self.Q, self.R)
        self.fade = None if fade is None else (float(fade[0]), float(fade[1]))
        # the observation's scales (rotbeam_env.envs.core.Core._scales)
        from rotbeam_env.envs.plant import fibre_distance

        L = config.plant.beam.length
        v_s = 0.01 * L
        rate_s = 2.0 * self.psi_s / self.T_s
        w1 = nominal_first_mode(config)[0]
        eps_s = 3.0 * v_s / L**2 * fibre_distance(config.plant)
        # the signals this env observes (observation.signals), in the order of _SIGNALS
        self.used = [n for n in _SIGNALS if n in self.columns]
        if "last_action" not in self.columns or not {"angle_error", "rate"} <= set(self.used):
            raise ValueError(
                f"policy {self.name!r} needs angle_error, rate and last_action in observation.signals, "
                f"got {list(config.signals)}"
            )
        self.rows = rows = [_SIGNALS.index(n) for n in self.used]
        self.scales = np.array([self.psi_s, rate_s, v_s, v_s * w1, eps_s])[rows]  # per self.used
        noise = config.disturbance.noise
        std = np.array([max(float(noise.get(n, 0.0)), noise_floor) for n in self.used]) * self.scales
        self.Rv = np.diag(std**2)
        k = rm.k
        Gw = np.zeros((rm.nz, 1 + k))
        Gw[1, 0] = process_hub
        Gw[2 + k :, 1:] = np.eye(k) * process_modal
        self.Qw = Gw @ Gw.T
        C = rm.measurement_matrix()[rows]
        self.C = C
        Pp = scipy.linalg.solve_discrete_are(rm.A.T, C.T, self.Qw, self.Rv)
        self.P_filter = Pp
        self.L = Pp @ C.T @ np.linalg.inv(C @ Pp @ C.T + self.Rv)

    # -- the reference ---------------------------------------------------------------------------
    def reference(self, target, T0):
        return make_law("cycloidal", psi0=target, T0=T0)

    def reference_state(self, law, t: np.ndarray) -> np.ndarray:
        """z_ref (N, nz) at t (N,): psi_ref, psi_ref' and the quasi-static modal state
        eta_qs = -fT psi_ref'' / omega^2, eta_qs' = -fT psi_ref''' / omega^2 (module docstring)."""
        m = self.model
        psi, rate, acc = law.evaluate(t)
        h = 1e-4 * self.dt
        jerk = (law.evaluate(t + h)[2] - law.evaluate(np.maximum(t - h, 0.0))[2]) / (t + h - np.maximum(t - h, 0.0))
        g = -m.fT / m.omega**2
        return np.concatenate([psi[:, None], rate[:, None], acc[:, None] * g, jerk[:, None] * g], axis=1)

    # -- measurements ----------------------------------------------------------------------------
    def measurements(self, obs: np.ndarray, target: np.ndarray) -> np.ndarray:
        """y (N, m) in physical units: psi, psi' and those of tip_v, tip_v_dot, root strain observed (self.used)."""
        y = obs[:, [self.columns[n] for n in self.used]] * self.scales
        y[:, 0] = target - y[:, 0]  # angle_error = (psi* - psi) / psi_s
        return y

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Action (1,) or (N, 1) float32 in [-1, 1], and the filter state (nz,) or (N, nz)."""
        t, target, T0, single = self.decode(observation)
        obs = np.asarray(observation, dtype=float).reshape(-1, self.obs_size)
        N, nz = obs.shape[0], self.model.nz
        if state is None:
            z = np.zeros((N, nz))
            start = np.ones(N, bool)
        else:
            z = np.array(state, dtype=float).reshape(-1, nz)
            if z.shape[0] != N:
                raise ValueError(f"state has {z.shape[0]} rows for {N} observations")
            start = (
                np.zeros(N, bool)
                if episode_start is None
                else np.broadcast_to(np.asarray(episode_start, bool).reshape(-1), (N,))
            )
        # predict with the action applied over the last interval (obs last_action, noise-free)
        u_prev = obs[:, self.columns["last_action"]] * self.max_accel
        m = self.model
        z_pred = z @ m.A.T + u_prev[:, None] * m.B[:, 0]
        z_pred = np.where(start[:, None], 0.0, z_pred)  # an episode starts at rest
        y = self.measurements(obs, target)
        z_new = z_pred + (y - z_pred @ self.C.T) @ self.L.T
        # control: feedforward + LQR on the error state
        law = self.reference(target, T0)
        _, rate0, _ = law.evaluate(t)
        _, rate1, _ = law.evaluate(t + self.dt)
        u_ff = (rate1 - rate0) / self.dt
        x = z_new - self.reference_state(law, t)
        K = np.broadcast_to(self.K[0], (x.shape[0], self.K.shape[1])).copy()
        if (
            self.fade is not None
        ):  # vibration feedback fades out over [T0 + a, T0 + b]: the hub loop alone ends the episode
            a, b = self.fade
            f = np.clip((T0 + b - t) / (b - a), 0.0, 1.0)
            K[:, 2:] *= f[:, None]
        u = u_ff - np.einsum("bi,bi->b", x, K)
        actions = np.clip(u / self.max_accel, -1.0, 1.0).astype(np.float32)[:, None]
        if single:
            return actions[0], z_new[0]
        return actions, z_new


def make_lqr(config, **kwargs) -> LQRPolicy:
    """LQRPolicy for an environment: `config` an EnvConfig, an env, or a configs/envs name or YAML path."""
    if hasattr(config, "unwrapped") and isinstance(getattr(config.unwrapped, "config", None), EnvConfig):
        config = config.unwrapped.config
    elif isinstance(config, (str, Path)):
        config = load_env_config(config)
    return LQRPolicy(config, **kwargs)
