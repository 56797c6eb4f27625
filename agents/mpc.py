"""Linear MPC on the reduced modal model: input and root-strain constraints, one OSQP problem per environment.

Model and estimate
------------------
The prediction model is the discrete reduced model of agents.lqr (hub double integrator and the
first n_modes bending modes driven by the tangential load, zero-order hold over control.dt),
state z = (psi, psi', eta, eta'), and the state comes from the same steady-state Kalman filter
(LQRPolicy's gain, noise model, and the applied action as the known input). The cost uses the
LQR's Bryson weights and its Riccati cost-to-go as the terminal weight; the QP, its constraints
(|u| <= max_accel, |root strain| <= allowable, soft) and the solver are in agents.mpc_qp.

Reference
---------
tracking="reference" (default): r_k = z_ref(t + k dt), k = 0..N, the cycloidal rest-to-rest law
of the observed task with its quasi-static modal state eta_qs = -fT psi_ref'' / omega^2 (as
agents.lqr), and u_ff,k the interval-mean reference acceleration. tracking="regulation":
r_k = (psi*, 0, 0, 0), u_ff = 0. Measured on SlewFlexible-v1 (64 held-out episodes, no strain
limit, N = 24): the reference gives a residual RMS of 0.29 mm, regulation 1.52 mm, with peaks of
34.5 mm (tip) and 5.3e-5 (root strain) against 22.5 mm and 3.5e-5. The regulator turns the hub as
fast as its weights allow, which excites the beam and arrives early; the reference spreads the
move over T0 and its quasi-static modal state asks for the bending that the acceleration needs.

Horizon
-------
N = ceil(T_1 / dt), one period of the nominal first mode (24 intervals on SlewFlexible-v1). With
the Riccati cost-to-go as terminal weight the horizon need only span the time over which the
constraints can bind and the reference changes; measured residual RMS (64 episodes):
no strain limit 0.33 mm (N = 6), 0.30 (12), 0.29 (24), 0.30 (48); strain limit 3e-5: 0.93 mm
(N = 12), 0.62 (24), 0.63 (36), at 18 s, 44 s and 81 s per 64-episode evaluation.
The remaining manoeuvre plus settling (up to 190 intervals) would cost far more per solve for no gain.

Strain back-off
---------------
The estimate carries the sensor noise, so the strain limit is tightened by `backoff` standard
deviations of the filter's strain estimate (posterior covariance (I - L C) P_pred; 6.1e-7 on
SlewFlexible-v1). On its nominal plant with the configured sensor noise and no tip impulse
(64 episodes, allowable 3e-5): without the back-off the peak root strain reached 3.13e-5, with
2 sigma 2.99e-5. Constraining only the interval ends (strain_instants="ends", 40 % faster) let it
reach 3.007e-5 between them, so the default constrains every recording instant of the
environment (control.record_dt, the instants of its peak_root_strain metric).

Measured (benchmarks/mpc.py, SlewFlexible-v1, 64 held-out episodes, every disturbance on)
----------------------------------------------------------------------------------------
Residual RMS [mm], peak root strain (mean / max) [1e-6], time of a 64-episode evaluation [s]:

    lqr                           0.367   34.9 / 51.3    2
    zvd                           0.668   46.2 / 74.9    2
    mpc, no strain limit          0.293   34.7 / 51.9    8
    mpc, strain <= 3e-5           0.618   29.3 / 37.0   31
    mpc-oracle, strain <= 3e-5    0.586   29.3 / 37.0   25

All 64 succeed for each. The limit is exceeded through the tip impulses (an impulse's root strain
is spread about evenly over the modes, most of them above the model's: some 5e-6 per mode for the
largest one) and the random plant: without the impulses the nominal MPC peaks at 3.04e-5 over 32
random plants, the oracle at 2.99e-5. Per env-step (64 environments in a
batch, median): 0.32 ms without the strain limit, 0.47 ms with it (1.1 ms with cold starts; the
OSQP iterations per solve, mean 91 warm against 120 cold, up to 2600 while the limit binds); one
environment alone 0.56 ms. So a 400-episode evaluation takes about 3 minutes with the limit and
1 without (times on a shared 2-core host; a busier run took 40 % longer).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
import scipy.linalg

from rotbeam_env.envs.config import EnvConfig, load_env_config
from rotbeam_env.laws import make_law

from .lqr import LQRPolicy, ReducedModel, dlqr, lqr_weights
from .mpc_qp import WARM, CondensedQP
from .plant_models import episode_models
from .rule import RulePolicy

TRACKING = ("reference", "regulation")


# -- the policy ---------------------------------------------------------------------------------------
class MPCPolicy(RulePolicy):
    """Linear MPC (module docstring) on the nominal plant, or on each episode's true plant (the oracle).

    Oracle: `plant` is None (the nominal model for every environment) or a mapping
    {parameter: number or (B,) array} of the episodes' parameters, keyed as
    rotbeam_env.envs.randomize.parameter_names(config) (e.g. "hub.k_v", "beam.clamp_angle",
    "section.material.E1", "payload.mass"; missing keys take their mean). These are the values a
    reset drew: its `info` carries them, and `MPCPolicy.plant_parameters(config, info)` picks them
    out. Row b of every observation batch is then environment b, controlled with the model of its
    own plant (agents.plant_models.episode_models: built by the environment's Plant, so every
    randomised parameter counts, with its own filter gain, weights and strain back-off).
    `set_plant(params, rows)` replaces the plants of some rows after their reset (a vector env's
    autoreset). OracleMPCPolicy ("mpc-oracle") refuses to act before it has its plants.

    Parameters: `horizon` N [control intervals] (None: one first-mode period); `tracking`
    "reference" or "regulation"; `strain_limit` the allowable |root strain| [-] ("env": the
    environment's limits.strain_allowable, the bound of its constraint_violations metric; None: no
    strain constraint); `backoff` its tightening [filter standard deviations]; `strain_instants`
    "records" (the environment's recording instants) or "ends" (interval ends); `penalty` of the
    slacks; OSQP's `tol`, `max_iter`, `warm` ("previous" or "cold"); `n_modes`, `s_psi`, `s_rate`,
    `s_v`, `s_u`, `fade`, `noise_floor`, `process_modal`, `process_hub` as agents.lqr.LQRPolicy
    (the same estimator and weights; `fade` scales the modal part of the error state fed to the QP
    as LQRPolicy fades its modal gains). After predict: `u` the QP's inputs [rad/s^2] (before the
    clipping of the action), `iterations` and `slack` (the largest s) per row.

    Policy state (SB3 recurrent convention): the filter estimate z, (nz,) or (N, nz), as
    LQRPolicy; each row's OSQP problem (and its warm start) lives in the policy, and restarts
    cold with the row's episode (`episode_start`), so an episode's actions do not depend on the
    batch it runs in.
    """

    name = "mpc"
    oracle = False

    def __init__(
        self,
        config: EnvConfig,
        plant: Mapping | None = None,
        horizon: int | None = None,
        tracking: str = "reference",
        strain_limit: float | str | None = "env",
        n_modes: int = 2,
        s_psi: float = 5e-4,
        s_rate: float = 1e-2,
        s_v: float = 1e-4,
        s_u: float = 1.0,
        fade: tuple[float, float] | None = (1.0, 1.5),
        penalty: float = 1e4,
        tol: float = 1e-5,
        max_iter: int = 4000,
        warm: str = "previous",
        strain_instants: str = "records",
        backoff: float = 2.0,
        noise_floor: float = 2e-3,
        process_modal: float = 2e-3,
        process_hub: float = 1e-4,
    ):
        super().__init__(config)
        # the estimator, the weights and the nominal model are the LQR baseline's (agents.lqr)
        self.lqr = LQRPolicy(config, n_modes, s_psi, s_rate, s_v, s_u, noise_floor, process_modal, process_hub, fade)
        self.fade, self.n_modes, self._weights = self.lqr.fade, int(n_modes), (s_psi, s_rate, s_v, s_u)
        if tracking not in TRACKING:
            raise ValueError(f"tracking = {tracking!r} is not admissible: must be one of {TRACKING}")
        if warm not in WARM:
            raise ValueError(f"warm = {warm!r} is not admissible: must be one of {WARM}")
        if horizon is None:
            horizon = int(np.ceil(HORIZON_PERIODS * 2.0 * np.pi / self.lqr.model.omega[0] / self.dt))
        if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)) or horizon < 1:
            raise ValueError(f"horizon = {horizon!r} is not admissible: must be an integer >= 1 (control intervals)")
        if isinstance(strain_limit, str) and strain_limit == "env":  # the environment's allowable, if it has one
            strain_limit = getattr(config.limits, "strain_allowable", None)
        if strain_limit is not None and not (
            isinstance(strain_limit, (int, float)) and np.isfinite(strain_limit) and strain_limit > 0
        ):
            raise ValueError(
                f"strain_limit = {strain_limit!r} is not admissible: must be 'env', None or a finite number > 0 [-]"
            )
        for key, v in (("penalty", penalty), ("tol", tol)):
            if not (np.isfinite(v) and v > 0):
                raise ValueError(f"{key} = {v!r} is not admissible: must be a finite number > 0")
        if not (np.isfinite(backoff) and backoff >= 0):
            raise ValueError(
                f"backoff = {backoff!r} is not admissible: must be a finite number >= 0 (filter standard deviations)"
            )
        self.backoff = float(backoff)
        self.horizon, self.tracking, self.strain_limit, self.penalty, self.warm = (
            int(horizon),
            tracking,
            strain_limit,
            float(penalty),
            warm,
        )
        self.settings = dict(
            eps_abs=tol,
            eps_rel=tol,
            max_iter=int(max_iter),
            rho=0.1,
            polishing=False,
            verbose=False,
            warm_starting=True,
            check_termination=5,
            adaptive_rho_interval=25,
        )
        if strain_instants not in ("records", "ends"):
            raise ValueError(f"strain_instants = {strain_instants!r} is not admissible: must be 'records' or 'ends'")
        self.offsets = config.control.record_dt * np.arange(
            1, config.control.substeps + 1
        )  # the env's recording instants
        if strain_instants == "ends":
            self.offsets = self.offsets[-1:]
        self.plant = None
        nominal = self.lqr.model
        self._models = [
            self._bank_entry(
                nominal,
                episode_models(config, {}, n_modes)[0][1],
                self.lqr.Q,
                self.lqr.K,
                self.lqr.P,
                self.lqr.P_filter,
                self.lqr.L,
            )
        ]
        self._which = np.zeros(0, int)  # model of each row
        self._qp: list[CondensedQP] = []
        if plant is not None:
            self.set_plant(plant)

    # -- models per row -----------------------------------------------------------------------------
    def _bank_entry(self, rm, D, Q, K, P, Pp, L) -> dict:
        e = rm.measurement_matrix()[4]  # the root strain row
        C = rm.measurement_matrix()[self.lqr.rows]  # the observed signals
        # std of the filter's root-strain estimate (posterior covariance (I - L C) Pp): the back-off
        sigma = float(np.sqrt(e @ (np.eye(rm.nz) - L @ C) @ Pp @ e))
        return dict(rm=rm, D=D, Q=Q, K=K, P=P, L=L, A=rm.A, B=rm.B[:, 0], C=C, g=-rm.fT / rm.omega**2, sigma=sigma)

    def _entry_for(self, rm: ReducedModel, D: float) -> dict:
        """The weights, cost-to-go and Kalman gain of another plant, as LQRPolicy builds them."""
        Q, R = lqr_weights(rm, *self._weights)
        K, P = dlqr(rm.A, rm.B, Q, R)
        C = rm.measurement_matrix()[self.lqr.rows]
        Pp = scipy.linalg.solve_discrete_are(rm.A.T, C.T, self.lqr.Qw, self.lqr.Rv)
        return self._bank_entry(rm, D, Q, K, P, Pp, Pp @ C.T @ np.linalg.inv(C @ Pp @ C.T + self.lqr.Rv))

    def _new_qp(self, e: dict) -> CondensedQP:
        limit = None
        if self.strain_limit is not None:
            limit = self.strain_limit - self.backoff * e["sigma"]
            if limit <= 0:
                raise ValueError(
                    f"strain_limit = {self.strain_limit:.4g} is not admissible with backoff = {self.backoff}: it must "
                    f"exceed the back-off {self.backoff * e['sigma']:.4g} (backoff x the filter's strain std)"
                )
        return CondensedQP(
            e["rm"],
            e["D"],
            e["Q"],
            float(self.lqr.R[0, 0]),
            e["P"],
            e["K"],
            self.horizon,
            self.offsets,
            self.max_accel,
            limit,
            self.penalty,
            self.settings,
            self.warm,
        )

    def set_plant(self, params: Mapping, rows=None) -> None:
        """Oracle: the true plants of the environments `rows` (default: all of params' B rows), from
        their episode parameters (episode_models); call it after those environments' reset."""
        entries = [self._entry_for(rm, D) for rm, D in episode_models(self.config, params, self.n_modes)]
        if rows is None:
            if self.plant is None:
                self._models = self._models[:1]
            self.plant = len(entries)
            self._models[1:] = entries
            self._which = 1 + np.arange(len(entries))
            self._qp = [self._new_qp(e) for e in entries]
            return
        rows = np.atleast_1d(np.asarray(rows, int))
        if self.plant is None or rows.size != len(entries) or np.any((rows < 0) | (rows >= self.plant)):
            raise ValueError(
                f"set_plant rows {rows.tolist()}: need one parameter set per row, rows in [0, "
                f"{self.plant}) of a policy already given its plants (set_plant(params) first)"
            )
        for i, e in zip(rows, entries):
            self._models[1 + i] = e
            self._qp[i] = self._new_qp(e)

    def _rows(self, n: int) -> np.ndarray:
        if self.plant is not None:
            if n != self.plant:
                raise ValueError(f"observation batch has {n} rows but the oracle was given {self.plant} plants")
            return self._which
        while len(self._qp) < n:  # the nominal plant: one problem per environment, set up on first use
            self._qp.append(self._new_qp(self._models[0]))
        return np.zeros(n, int)

    # -- the reference over the horizon ---------------------------------------------------------------
    def references(self, target, T0, t, g) -> tuple[np.ndarray, np.ndarray]:
        """(r (n, N+1, nz), u_ff (n, N)): reference states at t + k dt, k = 0..N, and the interval-mean
        reference accelerations [rad/s^2]; g (n, k) the quasi-static modal deflection per unit acceleration."""
        n, N, k = target.size, self.horizon, g.shape[1]
        r = np.zeros((n, N + 1, 2 + 2 * k))
        if self.tracking == "regulation":
            r[:, :, 0] = target[:, None]
            return r, np.zeros((n, N))
        tk = (t[:, None] + self.dt * np.arange(N + 1)).ravel()
        law = make_law("cycloidal", psi0=np.repeat(target, N + 1), T0=np.repeat(T0, N + 1))
        psi, rate, acc = (v.reshape(n, N + 1) for v in law.evaluate(tk))
        h = 1e-4 * self.dt
        lo = np.maximum(tk - h, 0.0)
        jerk = ((law.evaluate(tk + h)[2] - law.evaluate(lo)[2]) / (tk + h - lo)).reshape(n, N + 1)
        r[:, :, 0], r[:, :, 1] = psi, rate
        r[:, :, 2 : 2 + k] = acc[..., None] * g[:, None, :]
        r[:, :, 2 + k :] = jerk[..., None] * g[:, None, :]
        return r, np.diff(rate, axis=1) / self.dt

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Action (1,) or (N, 1) float32 in [-1, 1], and the filter state (nz,) or (N, nz) (agents.lqr)."""
        if self.oracle and self.plant is None:
            raise ValueError(
                f"policy {self.name!r} needs the episodes' plant parameters: call set_plant(params) after "
                "each reset (MPCPolicy.plant_parameters(config, info) picks them from the reset's info)"
            )
        t, target, T0, single = self.decode(observation)
        obs = np.asarray(observation, dtype=float).reshape(-1, self.obs_size)
        n, nz = obs.shape[0], self.lqr.model.nz
        which = self._rows(n)
        if state is None:
            z, start = np.zeros((n, nz)), np.ones(n, bool)
        else:
            z = np.array(state, dtype=float).reshape(-1, nz)
            if z.shape[0] != n:
                raise ValueError(f"state has {z.shape[0]} rows for {n} observations")
            start = (
                np.zeros(n, bool)
                if episode_start is None
                else np.broadcast_to(np.asarray(episode_start, bool).reshape(-1), (n,))
            )
        ent = [self._models[w] for w in which]
        stack = lambda key: np.stack([e[key] for e in ent]) if self.plant is not None else self._models[0][key][None]  # noqa: E731
        A, B, C, L, g = stack("A"), stack("B"), stack("C"), stack("L"), stack("g")
        # the Kalman filter of agents.lqr: predict with the applied action, then update
        u_prev = obs[:, self.columns["last_action"]] * self.max_accel
        z_pred = np.einsum("nij,nj->ni", np.broadcast_to(A, (n, nz, nz)), z) + u_prev[:, None] * B
        z_pred = np.where(start[:, None], 0.0, z_pred)
        y = self.lqr.measurements(obs, target)
        innov = y - np.einsum("nij,nj->ni", np.broadcast_to(C, (n,) + C.shape[1:]), z_pred)
        z_new = z_pred + np.einsum("nij,nj->ni", np.broadcast_to(L, (n,) + L.shape[1:]), innov)
        r, u_ff = self.references(target, T0, t, np.broadcast_to(g, (n, g.shape[-1])))
        z0 = z_new.copy()
        if self.fade is not None:  # as agents.lqr: the vibration feedback fades out over [T0 + a, T0 + b]
            a, b = self.fade
            f = np.clip((T0 + b - t) / (b - a), 0.0, 1.0)
            z0[:, 2:] = r[:, 0, 2:] + f[:, None] * (z_new[:, 2:] - r[:, 0, 2:])
        u = np.empty(n)  # the QP's inputs [rad/s^2] (kept with the iterations and slacks for diagnostics)
        self.u, self.iterations, self.slack = u, np.zeros(n, int), np.zeros(n)
        for i in range(n):
            qp = self._qp[i]
            if start[i]:
                qp.reset()
            u[i] = qp.solve(z0[i], r[i], u_ff[i])
            self.iterations[i], self.slack[i] = qp.iterations, qp.slack
        actions = np.clip(u / self.max_accel, -1.0, 1.0).astype(np.float32)[:, None]
        return (actions[0], z_new[0]) if single else (actions, z_new)

    @staticmethod
    def plant_parameters(config: EnvConfig, info: Mapping) -> dict[str, np.ndarray]:
        """The episode parameters of a reset's `info` (the keys of randomize.parameter_names), for set_plant."""
        from rotbeam_env.envs import randomize

        return {k: np.asarray(info[k], float) for k in randomize.parameter_names(config) if k in info}


class OracleMPCPolicy(MPCPolicy):
    """MPCPolicy that must be given each episode's true plant (set_plant) before it acts."""

    name = "mpc-oracle"
    oracle = True


HORIZON_PERIODS = 1.0  # default horizon, in first-mode periods (module docstring)


def make_mpc(config, **kwargs) -> MPCPolicy:
    """MPCPolicy for an environment: `config` an EnvConfig, an env, or a configs/envs name or YAML path."""
    if hasattr(config, "unwrapped") and isinstance(getattr(config.unwrapped, "config", None), EnvConfig):
        config = config.unwrapped.config
    elif isinstance(config, (str, Path)):
        config = load_env_config(config)
    return MPCPolicy(config, **kwargs)
