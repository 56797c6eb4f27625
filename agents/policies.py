"""Rule and classical baseline policies (no learning): the paper's laws and input-shaped bang-bang.

Every policy follows a reference hub profile psi_ref(t) built from the task part of the
observation and has the Stable-Baselines3 signature
``predict(observation, state=None, episode_start=None, deterministic=True) -> (actions, state)``:
one observation (obs_size,) gives an action (1,), a batch (N, obs_size) gives (N, 1); float32
in [-1, 1]. Policies: see POLICIES and `make_policy`.

The observation decoding and the zero-order hold of the reference are those of the base class,
`agents.rule.RulePolicy`.
"""

from __future__ import annotations

from pathlib import Path

from rotbeam_env.envs.config import EnvConfig, load_env_config
from rotbeam_env.laws import make_law

from .lqr import LQRPolicy
from .rule import RulePolicy, observation_size, task_scales
from .shaping import UNSHAPED, make_shaper, nominal_first_mode, shaped_bangbang

__all__ = ["POLICIES", "RulePolicy", "make_policy", "observation_size", "task_scales"]

#: Policy names accepted by make_policy (lqr: the feedback baseline of agents/lqr.py).
POLICIES = ("eq38", "eq39", "cycloidal", "bangbang", "zv", "zvd", "lqr")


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
            raise ValueError(
                f"policy {self.name!r}: the shortest manoeuvre time T0 = {lo:.4g} s of this environment is not "
                f"longer than the {self.shaper_name} shaper ({self.shaper.duration:.4g} s at the nominal "
                f"first frequency {self.omega1:.4g} rad/s)"
            )

    def reference(self, target, T0):
        return shaped_bangbang(target, T0, self.shaper)


class BangBangPolicy(ShapedPolicy):
    """Minimum-time bang-bang rest-to-rest in T0 (+a for T0/2, -a for T0/2, a = 4 psi*/T0^2), unshaped."""

    name, shaper_name = "bangbang", "none"


class ZVPolicy(ShapedPolicy):
    """Bang-bang rest-to-rest in T0, ZV-shaped on the nominal first mode (two impulses, half a period apart)."""

    name, shaper_name = "zv", "zv"


class ZVDPolicy(ShapedPolicy):
    """Bang-bang rest-to-rest in T0, ZVD-shaped on the nominal first mode (three impulses over one period)."""

    name, shaper_name = "zvd", "zvd"


_CLASSES = {
    c.name: c for c in (Eq38Policy, Eq39Policy, CycloidalPolicy, BangBangPolicy, ZVPolicy, ZVDPolicy, LQRPolicy)
}
assert tuple(_CLASSES) == POLICIES


def make_policy(name: str, config) -> RulePolicy:
    """The policy `name` (one of POLICIES) for an environment: `config` an EnvConfig, an env (its
    `unwrapped.config`), or a configs/envs name or YAML path."""
    if name not in POLICIES:
        raise ValueError(f"unknown policy {name!r}: valid policies are {', '.join(POLICIES)}")
    if hasattr(config, "unwrapped") and isinstance(getattr(config.unwrapped, "config", None), EnvConfig):
        config = config.unwrapped.config
    elif isinstance(config, (str, Path)):
        config = load_env_config(config)
    return _CLASSES[name](config)
