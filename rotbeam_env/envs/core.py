"""B positioning episodes in one batch: reset, step, observation, reward, termination, metrics.

The single environment is this with B = 1 and the vector environment with B = num_envs: the
physics is written once. Every array is batch first. Randomness comes only from the generator
passed in (the env's np_random). The running metrics' arithmetic is rotbeam_env.envs.metrics'
(METRICS re-exported here), the compiled observation and bookkeeping rotbeam_env.envs.kernels'.
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.envs import kernels as kernels_env
from rotbeam_env.envs import metrics, randomize, rewards
from rotbeam_env.envs.config import MEASURED, EnvConfig
from rotbeam_env.envs.metrics import METRICS, finite
from rotbeam_env.envs.noise import NoiseBlocks
from rotbeam_env.envs.plant import Plant, fibre_distance
from rotbeam_env.fem import corotational

__all__ = ["Core", "FULL_MODES", "MEASURED", "METRICS"]  # (MEASURED: the measured observation's entries)

#: Modes whose tip contributions (displacement, velocity) the "full" mode adds.
FULL_MODES = 4


class Core:
    """B episodes of the positioning task on the plant of `cfg`."""

    def __init__(self, cfg: EnvConfig, batch: int, noise_blocks: bool = False):
        """`noise_blocks`: draw the sensor noise in blocks (noise.NoiseBlocks: the same numbers),
        for generators that nothing else draws from between resets (a vector env's own)."""
        self.cfg, self.B = cfg, int(batch)
        from rotbeam_env.simulate import model_from_config

        self.k_auto = model_from_config(cfg.plant).k_auto
        self.mean = randomize.means(cfg, self.k_auto)
        self._laws = randomize.laws(cfg, self.k_auto)  # what every reset draws from
        self.params = {k: np.full(self.B, v) for k, v in self.mean.items()}
        self.plant = Plant(cfg, self.B, self.params)
        self._scales()
        self.t = np.zeros(self.B)  # time since reset [s]
        self.target = np.zeros(self.B)  # psi* [rad]
        self.T0 = np.zeros(self.B)  # manoeuvre end [s]
        self.last_action = np.zeros(self.B)
        self._obs_task = np.zeros((self.B, 2))  # the task's observation entries, set at reset
        self.signals = np.zeros((self.B, 3))  # tip_v [m], tip_v_dot [m/s], root_strain [-] at the interval end
        self.tip_accel = np.zeros(self.B)  # [m/s^2] the backward difference of tip_v_dot at the interval end
        self.impulse_t = np.full(self.B, np.inf)  # when the tip impulse comes [s]
        self.impulse_J = np.zeros(self.B)  # its size [N s]
        self.diverged = np.zeros(self.B, bool)
        self.started = np.zeros(self.B, bool)
        # running metric accumulators, (B,) each; "settled": since when the tip and the hub have stayed
        # inside the settling tolerances [s] (inf: not now); the co-rotational validity record
        self.m = {
            k: np.zeros(self.B)
            for k in (
                "peak_tip",
                "peak_strain",
                "res_sq",
                "res_time",
                "res_peak",
                "max_abs",
                "settled",
                "violations",
                "max_axial",
                "max_chord_rotation",
            )
        }
        self._corotational = cfg.plant.model.strain == "corotational" and cfg.plant.model.nonlinear
        self._noise = None  # NoiseBlocks, made with the noise columns (_scales' caller)
        self._no_noise = np.zeros((0, 0))  # (kernels_env.observe's stand-ins for no noise, no modal entries)
        self._no_modes = np.zeros((self.B, 0))
        self._noise_blocks = bool(noise_blocks)

    # -- scales: order-one observations -----------------------------------------------------------
    def _scales(self) -> None:
        cfg, p = self.cfg, self.cfg.plant
        if cfg.task.kind == "eq38":
            self.psi_s, self.T_s = 4.0 * self.mean["task.A"], 4.0
        else:
            self.psi_s, self.T_s = self.mean["task.psi0"], self.mean["task.T0"]
        self.rate_s = 2.0 * self.psi_s / self.T_s  # peak rate of the triangular (bang-bang) profile
        L = p.beam.length
        self.v_s = 0.01 * L  # 1 % of the length: the edge of the validated range
        self.w1 = float(self.plant.omega1[0])  # nominal first frequency [rad/s]
        self.vdot_s = self.v_s * self.w1
        # root strain c theta'(0) of a tip-loaded cantilever deflected by v_s: theta'(0) = 3 v_s / L^2
        self.eps_s = 3.0 * self.v_s / L**2 * fibre_distance(p)
        Phi = self.plant.stepper.system.Phi[0]
        k = min(FULL_MODES, Phi.shape[-1])
        self.mode_tip = np.abs(Phi[self.plant.model.tip_v, :k])  # nominal tip amplitude per unit eta
        self.mode_w = self.plant.stepper.system.omega[0, :k]
        self._signal_scales = np.array([self.v_s, self.vdot_s, self.eps_s])
        self.adot_s = self.v_s * self.w1**2  # tip acceleration scale [m/s^2]
        # the row both observation paths build: MEASURED, the accelerometer if selected, the modal
        # entries of the "full" mode; the observation is the selected signals' columns of it
        self._accel = "tip_accel" in cfg.signals
        row = MEASURED + (("tip_accel",) if self._accel else ())
        self._row_size = len(row) + (2 * self.mode_tip.size if cfg.observation == "full" else 0)
        cols = [row.index(name) for name in cfg.signals] + list(range(len(row), self._row_size))
        self._cols = None if cols == list(range(self._row_size)) else np.array(cols, int)
        # noisy entries in the order of the config's noise table (the order of the draws); an entry
        # left out of the observation is drawn all the same, so that the draws do not depend on it
        noisy = [(row.index(name), std) for name, std in cfg.disturbance.noise.items() if std > 0]
        self._noise_cols = np.array([c for c, _ in noisy], int)
        self._noise_std = np.array([std for _, std in noisy], float)
        m = int(np.ceil(cfg.control.dt / cfg.control.record_dt - 1e-9)) + 1
        self._rec_offsets = cfg.control.record_dt * np.arange(1, m + 1)[:, None]  # recording instants in an interval
        self._t_last = cfg.max_episode_steps * cfg.control.dt - 1e-9  # the last interval ends here [s]
        self._max_v = cfg.limits.max_deflection * p.beam.length  # tip deflection that ends an episode [m]
        lim = cfg.limits
        self._settle_tol = (lim.settle_tip * L, lim.settle_angle, lim.strain_allowable)  # [m, rad, -]

    @property
    def obs_size(self) -> int:
        return self._row_size if self._cols is None else self._cols.size

    # -- reset ----------------------------------------------------------------------------------------
    def reset(self, idx, rngs, params: dict | None = None) -> None:
        """Episodes idx start from rest with drawn (or the given, validated) parameters.

        `rngs[i]` is episode i's generator (a vector env keeps one per sub-environment, so that
        its draws equal those of separately seeded single environments)."""
        idx = np.asarray(idx, int)
        n = idx.size
        if n == 0:
            return
        if self._noise is not None:  # the generators as one-by-one noise draws would have left them
            for i in idx:
                self._noise.sync(i)
        if params is not None:
            p = randomize.check_params(self.cfg, self.k_auto, params, n)
        else:
            p = randomize.draw_each(self.cfg, self.k_auto, [rngs[i] for i in idx], self._laws)
            p.update(randomize.derive(self.cfg, p))
        for k, v in p.items():
            self.params[k][idx] = v
        self.plant.reset(idx, p)
        if self.cfg.task.kind == "eq38":
            self.target[idx], self.T0[idx] = 4.0 * p["task.A"], 4.0
        else:
            self.target[idx], self.T0[idx] = p["task.psi0"], p["task.T0"]
        self._obs_task[idx] = np.stack([self.target[idx] / self.psi_s, self.T0[idx] / self.T_s], -1)
        self.t[idx] = 0.0
        self.last_action[idx] = 0.0
        self.signals[idx] = 0.0
        self.tip_accel[idx] = 0.0
        self.diverged[idx] = False
        self.started[idx] = True
        d = self.cfg.disturbance
        for i in idx:  # one tip impulse with probability p, at a uniform time of the manoeuvre
            self.impulse_t[i], self.impulse_J[i] = np.inf, 0.0
            if d.impulse_probability > 0 and d.impulse > 0 and rngs[i].random() < d.impulse_probability:
                self.impulse_t[i] = rngs[i].uniform(0.0, self.T0[i])
                self.impulse_J[i] = rngs[i].uniform(-d.impulse, d.impulse)
        self._zero_metrics(idx)

    def _zero_metrics(self, idx) -> None:
        for v in self.m.values():
            v[idx] = 0.0
        # at rest at psi = 0: inside the tolerances from the start only if the target is
        self.m["settled"][idx] = np.where(np.abs(self.target[idx]) <= self._settle_tol[1], 0.0, np.inf)

    # -- step ------------------------------------------------------------------------------------------
    def step(self, action: np.ndarray):
        """Advance every episode one control interval under `action` (B,) in [-1, 1].

        Returns (reward (B,), terminated (B,)); observations come from `observe`."""
        cfg = self.cfg
        dt = cfg.control.dt
        due = self.impulse_t < self.t + dt  # an impulse at this interval's start (inf: none)
        if due.any():
            i = np.flatnonzero(due)
            self.plant.impulse(i, self.impulse_J[i])
            self.impulse_t[i] = np.inf
        before = self.plant.failed.copy()
        hub0 = (self.plant.psi, self.plant.omega)  # the interval's start (advance rebinds, never writes, them)
        vdot0 = self.signals[:, 1].copy() if self._accel else None  # (_interval_end writes the signals)
        rec = self.plant.advance(cfg.control.max_accel * action)  # (m, B, 3)
        newly = self._interval_end(rec, before, hub0)
        if self._accel:  # tip acceleration: backward difference over the last recording step
            vdot0 = rec[-2, :, 1] if rec.shape[0] > 1 else vdot0
            a = finite((rec[-1, :, 1] - vdot0) / cfg.control.record_dt)
            self.tip_accel = np.where(self.diverged, self.tip_accel, a)  # (kept once diverged, as the signals)
        if self._corotational:  # the element strains of the interval's end state (fem.corotational)
            strain, rotation = corotational.validity(self.plant.model, self.plant.q())
            self.m["max_axial"] = np.maximum(self.m["max_axial"], finite(strain))
            self.m["max_chord_rotation"] = np.maximum(self.m["max_chord_rotation"], finite(rotation))
        self.t = self.t + dt
        self.last_action = action.copy()
        r = rewards.reward(
            cfg.reward,
            dt / self.T_s,
            tip_v=self.signals[:, 0] / self.v_s,
            angle_error=(self.target - self.plant.psi) / self.psi_s,
            rate_=self.plant.omega / self.rate_s,
            action=action,
            after=self.t > self.T0 + 1e-9,
            diverged=newly,
            last=self.t >= self._t_last,
        )
        if cfg.reward.termination == "bound" and newly.any():
            i = np.flatnonzero(newly)
            steps_left = np.rint((self._t_last + 1e-9 - self.t[i]) / dt).astype(int)
            a = cfg.control.max_accel
            r[i] -= rewards.termination_bound(
                cfg.reward,
                dt / self.T_s,
                dt=dt,
                steps_left=steps_left,
                t=self.t[i],
                T0=self.T0[i],
                angle_error=(self.target[i] - self.plant.psi[i]) / self.psi_s,
                rate_=self.plant.omega[i] / self.rate_s,
                accel=(a / self.psi_s, a / self.rate_s),
                vibration_max=(self._max_v / self.v_s) ** 2,
            )
        return r, newly

    def _interval_end(self, rec: np.ndarray, failed_before: np.ndarray, hub0) -> np.ndarray:
        """The bookkeeping of an interval that started at self.t, from its recorded instants rec
        (m, B, 3) and the hub's (psi, psi') (B,) each at its start (psi'' = plant.accel over it):
        divergence (a failed solve, a non-finite record, a tip beyond limits.max_deflection), the
        signals at its end (kept at their last values once diverged: finite by construction), and the
        running metrics, settling and strain violations included. Returns the episodes that diverged
        in it, (B,). `metrics.interval_end`, or compiled where the integrator's kernels are
        (`kernels_env.interval_end`, the same arithmetic per episode)."""
        m = self.m
        tol_v, tol_e, allow = self._settle_tol
        psi0, w0 = hub0
        a = self.plant.accel
        if self.plant.stepper.compiled:  # the bookkeeping follows the integrator's path
            newly = np.empty(self.B, bool)
            kernels_env.interval_end(
                rec,
                self.t,
                self._rec_offsets[: rec.shape[0], 0],
                self.T0,
                float(self.cfg.settle),
                self._max_v,
                self.plant.failed,
                failed_before,
                self.diverged,
                self.signals,
                m["peak_tip"],
                m["peak_strain"],
                m["res_sq"],
                m["res_time"],
                m["res_peak"],
                m["max_abs"],
                newly,
                self.target,
                psi0,
                w0,
                a,
                tol_v,
                tol_e,
                allow,
                m["settled"],
                m["violations"],
            )
            return newly
        newly, self.signals = metrics.interval_end(
            rec,
            self.t,
            self._rec_offsets[: rec.shape[0]],
            self.T0,
            self.cfg.settle,
            self._max_v,
            self.plant.failed,
            failed_before,
            self.diverged,
            self.signals,
            m,
            self.target,
            psi0,
            w0,
            a,
            self._settle_tol,
        )
        return newly

    # -- outputs ---------------------------------------------------------------------------------------
    def observe(self, rngs, idx=None) -> np.ndarray:
        """Observations (B, obs_size) (or of the episodes idx: sorted, distinct), float32, scaled to
        order one, with the configured sensor noise drawn from each episode's generator."""
        idx = np.arange(self.B) if idx is None else np.asarray(idx, int)
        noise = None
        if self._noise_cols.size and idx.size:
            # one draw per noisy entry from each episode's generator, in MEASURED order
            k = self._noise_cols.size
            if self._noise_blocks:
                if self._noise is None:
                    self._noise = NoiseBlocks(self.B, k, min(self.cfg.max_episode_steps + 2, 512))
                noise = self._noise.draw(rngs, idx)
            else:
                noise = (
                    np.array([rngs[i].standard_normal(k) for i in idx])
                    if idx.size > 1
                    else rngs[idx[0]].standard_normal((1, k))
                )
        extra = self._extra_entries()
        b = self.cfg.limits.observation_bound
        if self.plant.stepper.compiled:  # one compiled call, the same arithmetic (kernels_env.observe)
            out = np.empty((idx.size, self._row_size), np.float32)
            kernels_env.observe(
                idx,
                self.target,
                self.plant.psi,
                self.plant.omega,
                self.T0,
                self.t,
                self.signals,
                self._signal_scales,
                self._obs_task,
                self.last_action,
                self.psi_s,
                self.rate_s,
                self.T_s,
                self._noise_cols,
                self._noise_std,
                self._no_noise if noise is None else noise,
                self._no_modes if extra is None else extra,
                float(b),
                out,
            )
            return out if self._cols is None else out[:, self._cols]
        obs = np.empty((self.B, self._row_size))
        obs[:, 0] = (self.target - self.plant.psi) / self.psi_s
        obs[:, 1] = self.plant.omega / self.rate_s
        obs[:, 2] = (self.T0 - self.t) / self.T_s
        obs[:, 3:6] = self.signals / self._signal_scales  # finite (step)
        obs[:, 6:8] = self._obs_task  # target / psi_s, T0 / T_s: fixed over an episode
        obs[:, 8] = self.last_action
        if extra is not None:
            obs[:, len(MEASURED) :] = extra
        if noise is not None:
            if idx.size == self.B:  # (every episode, in order: a slice, not a fancy-index scatter)
                obs[:, self._noise_cols] += self._noise_std * noise
            else:
                obs[idx[:, None], self._noise_cols] += self._noise_std * noise
        out = finite(obs[idx] if idx.size < self.B else obs)
        out = np.clip(out, -b, b, out=out).astype(np.float32)
        return out if self._cols is None else out[:, self._cols]

    def _extra_entries(self) -> np.ndarray | None:
        """The row's entries after MEASURED (B, e): the scaled tip acceleration if observed, then the
        "full" observation's modal tip entries (2 k); None if there are none."""
        parts = [self.tip_accel[:, None] / self.adot_s] if self._accel else []
        if self.cfg.observation == "full":
            st = self.plant.stepper
            k = self.mode_tip.size
            parts += [
                st.eta[:, :k] * self.mode_tip / self.v_s,
                st.deta[:, :k] * self.mode_tip / (self.v_s * self.mode_w),
            ]
        return np.concatenate(parts, axis=1) if parts else None

    def metrics(self) -> dict[str, np.ndarray]:
        """The reward-independent metrics (docs/agents.md) so far, each (B,) [rad, rad/s, m, m, m, -, s, -].

        settling_time: from the reset to the first recorded instant after which |tip_v| <= settle_tip L
        and |psi* - psi| <= settle_angle have held until now; inf for an episode outside them now (one
        that never settled) or diverged. constraint_violations: the control intervals with
        |root strain| > limits.strain_allowable at a recorded instant."""
        return metrics.metric_values(self.m, self.target, self.plant.psi, self.plant.omega, self.diverged)

    def info(self, copy: bool = True) -> dict[str, np.ndarray]:
        """Per-episode information, each (B,): parameters, flags, physical signals, running metrics
        (`copy=False`: views of the live arrays, for a caller that converts them at once)."""
        L = self.cfg.plant.beam.length
        out = dict(self.params)
        out.update(
            t=self.t,
            psi=self.plant.psi,
            psi_dot=self.plant.omega,
            target=self.target,
            T0=self.T0,
            tip_v=self.signals[:, 0],
            tip_v_dot=self.signals[:, 1],
            root_strain=self.signals[:, 2],
            diverged=self.diverged,
        )
        if self._accel:
            out["tip_accel"] = self.tip_accel
        if copy:
            out = {k: v.copy() for k, v in out.items()}
        lim = self.cfg.limits
        if self._corotational:  # exact for any rigid motion: what must stay small is the elements' own strain
            ok = (self.m["max_axial"] <= lim.valid_strain) & (self.m["max_chord_rotation"] <= lim.valid_rotation)
        else:  # the moderate-rotation energies: a deflection limit (docs/model.md)
            ok = self.m["max_abs"] <= lim.valid_deflection * L
        out["valid"] = ok & ~self.diverged
        out.update(self.metrics())
        return out
