"""Rule and classical baseline policies (no learning): the paper's laws and input-shaped bang-bang.

Every policy follows a reference hub profile psi_ref(t) built from the task part of the
observation and has the Stable-Baselines3 signature
``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, state)``:
one observation (obs_size,) gives an action (1,), a batch (N, obs_size) gives (N, 1); float32
in [-1, 1]. Policies: see POLICIES and `make_policy`.

Decoding the observation (rotbeam_env.envs.core.MEASURED). Sensor noise is only ever added to the
measured signals, never to time_left (index 2), the target (6) or T0 (7), so a rule policy
recovers the task and the time exactly (up to float32 rounding):
``T0 = obs[7] T_s``, ``psi* = obs[6] psi_s``, ``t = T0 - obs[2] T_s`` (snapped to the control grid),
with the scales of the environment's Core, which depend on the config only:
eq38: psi_s = 4 mean(A), T_s = 4 s; slew: psi_s = mean(psi0), T_s = mean(T0).

Zero-order hold. The action is the hub acceleration divided by control.max_accel, held over
one control interval dt. Holding the *interval-mean* acceleration of the reference,

    a_k = (psi_ref'(t_k + dt) - psi_ref'(t_k)) / dt,

makes the hub rate exact at every interval boundary, psi'(t_k) = psi_ref'(t_k) (by induction
from rest), whatever the shape of psi_ref'' inside the interval (a switch of a bang-bang in
mid-interval, a smooth Eq. 39 acceleration). Sampling psi_ref'' at t_k instead would let the
rate drift. The hub angle then advances by dt (psi'(t_k) + psi'(t_k+1)) / 2, the trapezoidal
rule of the reference rate: exact where psi_ref' is linear over the interval (Eq. 38 on its
grid), otherwise within O(dt^2) of psi_ref. The action is clipped to [-1, 1]: if a reference
needs more than max_accel the rate is no longer exact.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rotbeam_env.envs.core import FULL_MODES, MEASURED
from rotbeam_env.envs.config import EnvConfig, load_env_config
from rotbeam_env.laws import Law, make_law

from .shaping import UNSHAPED, make_shaper, nominal_first_mode, shaped_bangbang

#: Policy names accepted by make_policy (lqr: the feedback baseline of agents/lqr.py).
POLICIES = ("eq38", "eq39", "cycloidal", "bangbang", "zv", "zvd", "lqr")

_TIME_LEFT, _TARGET, _T0 = MEASURED.index("time_left"), MEASURED.index("target"), MEASURED.index("T0")


def task_scales(cfg: EnvConfig) -> tuple[float, float]:
    """(psi_s [rad], T_s [s]) of the observation, as rotbeam_env.envs.core.Core._scales computes them."""
    if cfg.task.kind == "eq38":
        return 4.0 * cfg.mean("task.A"), 4.0
    return cfg.mean("task.psi0"), cfg.mean("task.T0")


def observation_size(cfg: EnvConfig) -> int:
    """Length of the environment's observation vector (measured, or measured + modal state in 'full')."""
    if cfg.observation != "full":
        return len(MEASURED)
    from rotbeam_env.simulate import model_from_config

    return len(MEASURED) + 2 * min(FULL_MODES, model_from_config(cfg.plant).n)


class RulePolicy:
    """Follows a reference profile built from the observed task; subclasses give `reference`."""

    name = "rule"
    task_kind = "slew"

    def __init__(self, config: EnvConfig):
        if not isinstance(config, EnvConfig):
            raise TypeError(f"config must be an EnvConfig, got {type(config).__name__}")
        if config.task.kind != self.task_kind:
            raise ValueError(f"policy {self.name!r} is for the {self.task_kind!r} task, but this environment's task is "
                             f"{config.task.kind!r} (eq38 task: policy 'eq38'; slew task: "
                             f"{', '.join(p for p in POLICIES if p != 'eq38')})")
        self.config = config
        self.psi_s, self.T_s = task_scales(config)
        self.dt = config.control.dt
        self.max_accel = config.control.max_accel
        self.obs_size = observation_size(config)

    # -- the profile -----------------------------------------------------------------------------
    def reference(self, target: np.ndarray, T0: np.ndarray) -> Law:
        """The reference law (batched) for targets psi* [rad] and manoeuvre times T0 [s], each (N,)."""
        raise NotImplementedError

    def decode(self, observation) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """(t, psi*, T0) [s, rad, s], each (N,), from an observation (obs_size,) or (N, obs_size); and
        whether the input was a single observation."""
        obs = np.asarray(observation, dtype=float)
        single = obs.ndim == 1
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.obs_size:
            raise ValueError(f"observation has shape {obs.shape}: expected ({self.obs_size},) or (N, {self.obs_size}) "
                             f"(the {self.config.observation} observation of rotbeam_env.envs.core.MEASURED)")
        obs = obs.reshape(-1, self.obs_size)
        if obs.shape[0] == 0:
            raise ValueError("observation batch is empty: expected (N, obs_size) with N >= 1")
        task = obs[:, [_TIME_LEFT, _TARGET, _T0]]
        if not np.all(np.isfinite(task)):
            raise ValueError(f"observation has non-finite task entries (time_left, target, T0): {task.tolist()}")
        T0 = obs[:, _T0] * self.T_s
        target = obs[:, _TARGET] * self.psi_s
        if np.any(target <= 0) or np.any(T0 <= 0):
            raise ValueError(f"observation decodes to target {target.tolist()} rad, T0 {T0.tolist()} s: both must be > 0 "
                             "(is it an observation of this environment?)")
        if self.task_kind == "eq38":
            T0 = np.full_like(T0, 4.0)  # Eq. 38 always ends at 4 s
        t = T0 - obs[:, _TIME_LEFT] * self.T_s
        k = np.round(t / self.dt)
        t = np.where(np.abs(t - k * self.dt) < 1e-3 * self.dt, k * self.dt, t)  # the env steps on the grid k dt
        return t, target, T0, single

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        """Interval-mean reference acceleration / max_accel (module docstring), clipped to [-1, 1]."""
        t, target, T0, single = self.decode(observation)
        law = self.reference(target, T0)
        _, rate0, _ = law.evaluate(t)
        _, rate1, _ = law.evaluate(t + self.dt)
        a = (rate1 - rate0) / self.dt / self.max_accel
        actions = np.clip(a, -1.0, 1.0).astype(np.float32)[:, None]
        return (actions[0] if single else actions), state

    def __repr__(self) -> str:
        return f"{type(self).__name__}(name={self.name!r})"


class Eq38Policy(RulePolicy):
    """Eq. 38: psi'' = +A on [0, 2 s), -A on [2, 4 s); A = psi* / 4. Held exactly when 2 s and 4 s are on the grid."""

    name, task_kind = "eq38", "eq38"

    def reference(self, target, T0):
        return make_law("eq38", A=target / 4.0)


class Eq39Policy(RulePolicy):
    """Eq. 39 as printed (psi0 = psi*, T0 observed): rate (psi0 pi / 2 T0)[sin(pi t/T0) - sin(2 pi t/T0)/2]."""

    name = "eq39"

    def reference(self, target, T0):
        return make_law("eq39", psi0=target, T0=T0)


class CycloidalPolicy(RulePolicy):
    """Cycloidal rest-to-rest motion psi0 [t/T0 - sin(2 pi t/T0)/(2 pi)]."""

    name = "cycloidal"

    def reference(self, target, T0):
        return make_law("cycloidal", psi0=target, T0=T0)


class ShapedPolicy(RulePolicy):
    """Rest-to-rest bang-bang in T0, input-shaped (agents.shaping) on the nominal first mode.

    `shaper`: "none" (the unshaped minimum-time profile, +a for T0/2, -a for T0/2, a = 4 psi0/T0^2),
    "zv" or "zvd" tuned on the nominal first non-rotating bending frequency and plant.damping.zeta[0]."""

    shaper_name = "none"

    def __init__(self, config: EnvConfig):
        super().__init__(config)
        if self.shaper_name == "none":
            self.omega1, self.zeta1, self.shaper = float("nan"), float("nan"), UNSHAPED
            return
        self.omega1, self.zeta1 = nominal_first_mode(config)
        self.shaper = make_shaper(self.shaper_name, self.omega1, self.zeta1)
        lo = config.support("task.T0")[0]
        if lo <= self.shaper.duration:
            raise ValueError(f"policy {self.name!r}: the shortest manoeuvre time T0 = {lo:.4g} s of this environment is not "
                             f"longer than the {self.shaper_name} shaper ({self.shaper.duration:.4g} s at the nominal "
                             f"first frequency {self.omega1:.4g} rad/s)")

    def reference(self, target, T0):
        return shaped_bangbang(target, T0, self.shaper)


class BangBangPolicy(ShapedPolicy):
    name, shaper_name = "bangbang", "none"


class ZVPolicy(ShapedPolicy):
    name, shaper_name = "zv", "zv"


class ZVDPolicy(ShapedPolicy):
    name, shaper_name = "zvd", "zvd"


_CLASSES = {c.name: c for c in (Eq38Policy, Eq39Policy, CycloidalPolicy, BangBangPolicy, ZVPolicy, ZVDPolicy)}
assert tuple(_CLASSES) == POLICIES[:-1]


def make_policy(name: str, config) -> RulePolicy:
    """The policy `name` (one of POLICIES) for an environment: `config` an EnvConfig, an env (its
    `unwrapped.config`), or a configs/envs name or YAML path."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}: valid policies are {', '.join(POLICIES)}")
    if hasattr(config, "unwrapped") and isinstance(getattr(config.unwrapped, "config", None), EnvConfig):
        config = config.unwrapped.config
    elif isinstance(config, (str, Path)):
        config = load_env_config(config)
    if name == "lqr":
        from .lqr import make_lqr

        return make_lqr(config)
    return _CLASSES[name](config)
