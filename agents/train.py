"""Training of Stable-Baselines3 agents (PPO, SAC, sb3-contrib's RecurrentPPO) on the natively vectorised environments.

Hyperparameters come from configs/agents/ALGO.yml in the rl-zoo3 layout (one mapping per env
id), so that `python -m rl_zoo3.train --algo ppo --env ID --gym-packages rotbeam_env --conf-file
configs/agents/ppo.yml` runs the same settings through rl-zoo3. Here the env is the native
vector env through the SB3 adapter (one batched integrator call per step), observations are
normalised by VecNormalize (statistics saved with the model and frozen at evaluation), an
EvalCallback scores held-out seeds, tensorboard logs and checkpoints go to the run folder, and
a run resumes from its last checkpoint. Memory: `recurrentppo` (an LSTM policy, sb3-contrib) or
the rl-zoo3 key `frame_stack: K` (VecFrameStack over the normalised observations: the network
sees the last K of them, oldest first, a reset's history filled with zeros).

Run folder layout (OUT): model.zip (best on the held-out seeds), vecnormalize.pkl, run.yaml (the
exact algo, env id, env config, hyperparameters, seed, residual base), checkpoints/, tb/, eval/.
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from rotbeam_env.atomic import atomic_write
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.envs.registration import ENVS
from rotbeam_env.resources import config_path

ALGOS = ("ppo", "sac", "recurrentppo")
CONFIG_DIR = config_path("agents")
#: Keys of the rl-zoo3 layout that are not algorithm constructor arguments.
ZOO_KEYS = (
    "n_envs",
    "n_timesteps",
    "policy",
    "normalize",
    "env_wrapper",
    "env_kwargs",
    "policy_kwargs",
    "frame_stack",
    "callback",
    "vec_env_wrapper",
)
OWN_KEYS = ("settle_vibration",)  # keys of this project's files (below)
RESIDUAL_WRAPPER = "agents.residual.ResidualAction"
EVAL_SEED = 1_000_000  # held-out seeds start here (training seeds are small integers)


class TrainingError(ValueError):
    """Bad training input: unknown algorithm, env id or hyperparameter."""


def _algo_class(algo: str):
    if algo == "recurrentppo":  # sb3-contrib is imported only when asked for (rl extra)
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    from stable_baselines3 import PPO, SAC

    return {"ppo": PPO, "sac": SAC}[algo]


def frame_stack_of(hp: dict) -> int:
    """The rl-zoo3 key frame_stack: the number of stacked observations (1: none)."""
    k = hp.get("frame_stack") or 1
    if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k <= 64:
        raise TrainingError(f"frame_stack = {k!r} is not admissible: must be an integer in [1, 64]")
    return k


def load_hyperparams(algo: str, env_id: str, path: str | Path | None = None) -> dict[str, Any]:
    """The hyperparameters of `env_id` in configs/agents/ALGO.yml (or `path`), validated against the algorithm."""
    if algo not in ALGOS:
        raise TrainingError(f"--algo {algo!r} is unknown: choose one of {', '.join(ALGOS)}")
    if env_id not in ENVS:
        raise TrainingError(f"--env {env_id!r} is unknown; registered ids: {', '.join(ENVS)}")
    p = Path(path) if path is not None else CONFIG_DIR / f"{algo}.yml"
    try:
        data = yaml.load(p.read_text(encoding="utf-8"), Loader=yaml.UnsafeLoader)  # rl-zoo3 files use !!float tags
    except FileNotFoundError:
        raise TrainingError(f"hyperparameter file {str(p)!r} not found") from None
    if not isinstance(data, dict) or env_id not in data:
        raise TrainingError(f"{p}: no hyperparameters for {env_id!r} (keys: {list(data or {})})")
    hp = dict(data[env_id])
    import inspect

    allowed = set(inspect.signature(_algo_class(algo).__init__).parameters) - {"self", "env", "policy"}
    for k in hp:
        if k not in allowed and k not in ZOO_KEYS + OWN_KEYS:
            raise TrainingError(
                f"{p}: {env_id}: unknown hyperparameter {k!r} for {algo.upper()}; "
                f"valid: {', '.join(sorted(allowed | set(ZOO_KEYS) | set(OWN_KEYS)))}"
            )
    return hp


def _parse(value):
    """rl-zoo3 writes some values as Python expressions in strings (normalize, policy_kwargs, schedules)."""
    if isinstance(value, str) and value.startswith(("dict(", "{")):
        return eval(value, {"dict": dict, "nn": __import__("torch").nn})  # noqa: S307  (rl-zoo3 convention)
    return value


def _schedule(value):
    if isinstance(value, str) and value.startswith("lin_"):
        start = float(value[4:])
        return lambda progress: progress * start
    return value


def env_config_of(env_id: str, hp: dict):
    """The EnvConfig the agent trains on: the registered preset with the hyperparameter file's env_kwargs."""
    overrides = (hp.get("env_kwargs") or {}).get("config") or {}
    return load_env_config(ENVS[env_id], overrides)


def residual_spec(hp: dict) -> dict | None:
    """{base, scale} of the rl-zoo3 env_wrapper agents.residual.ResidualAction, or None."""
    wrappers = hp.get("env_wrapper") or []
    wrappers = wrappers if isinstance(wrappers, list) else [wrappers]
    for w in wrappers:
        name, kw = (w, {}) if isinstance(w, str) else next(iter(w.items()))
        if name == RESIDUAL_WRAPPER:
            return {"base": (kw or {}).get("base", "zv"), "scale": float((kw or {}).get("scale", 0.2))}
        raise TrainingError(f"env_wrapper {name!r} is not supported here: only {RESIDUAL_WRAPPER}")
    return None


def make_env(env_id: str, hp: dict, n_envs: int, seed: int, same_episodes: bool = False):
    """Adapter (native vector env) -> residual wrapper (if any) -> VecMonitor.

    same_episodes: every reset() starts the episodes of seeds seed .. seed + n_envs - 1 again (the
    evaluation env: successive evaluations score the same held-out episodes, so that they compare)."""
    from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

    from .residual import residual_vec_env
    from .sb3 import make_sb3_env

    cfg = env_config_of(env_id, hp)
    venv = make_sb3_env(env_id, n_envs, seed, config=cfg)
    res = residual_spec(hp)
    if res:
        venv = residual_vec_env(venv, res.get("base", "zv"), float(res.get("scale", 0.2)), cfg)
    w = float(hp.get("settle_vibration") or 0.0)
    if w:
        venv = settle_vibration_vec_env(venv, w, cfg)
    if same_episodes:

        class SameEpisodes(VecEnvWrapper):
            def reset(self):
                self.venv.seed(seed)
                return self.venv.reset()

            def step_wait(self):
                return self.venv.step_wait()

        venv = SameEpisodes(venv)
    return VecMonitor(venv), cfg


def settle_vibration_vec_env(venv, weight: float, config):
    """Adds to the training reward the tip vibration after the manoeuvre, weighted (hyperparameter key
    settle_vibration; the metrics and the env's own reward are unchanged):

        r += -weight (dt / T_s) (v(L) / v_s)^2   for t > T0,

    with the env's scales (v_s = 1 % of L, T_s the nominal manoeuvre time, rotbeam_env.envs.rewards). The
    env's vibration term weighs the whole episode alike, so the deflection during the slew (some 0.1 m at
    the tip) outweighs the residual vibration after it (some 5 mm) by about 100 to 1 in an episode's return
    (SlewPayload-v0, the lqr baseline: 0.11 per unit weight against 11.9 in all).
    The term reads the step's info (t, T0, tip_v): privileged, for the reward only; the policy never sees it."""
    from stable_baselines3.common.vec_env import VecEnvWrapper

    if not np.isfinite(weight) or weight < 0:
        raise TrainingError(f"settle_vibration = {weight!r} is not admissible: must be a number >= 0")
    from rotbeam_env.envs.core import Core

    core = Core(config, 1)
    scale = weight * config.control.dt / core.T_s

    class SettleVibration(VecEnvWrapper):
        def reset(self):
            return self.venv.reset()

        def step_wait(self):
            obs, r, done, infos = self.venv.step_wait()
            t, T0, v = (np.array([i[k] for i in infos], float) for k in ("t", "T0", "tip_v"))
            return obs, r - (scale * (v / core.v_s) ** 2 * (t > T0 + 1e-9)).astype(r.dtype), done, infos

    return SettleVibration(venv)


def _last_checkpoint(out: Path) -> Path | None:
    ck = sorted(
        (out / "checkpoints").glob("rl_model_*_steps.zip"), key=lambda p: int(re.findall(r"_(\d+)_steps", p.name)[0])
    )
    return ck[-1] if ck else None


def train(
    algo: str,
    env_id: str,
    *,
    timesteps: int | None = None,
    seed: int = 0,
    out: str | Path = "runs/agent",
    config: str | Path | None = None,
    eval_episodes: int = 32,
    eval_freq: int | None = None,
    progress: bool = True,
    resume: bool = True,
    n_envs: int | None = None,
    verbose: int = 0,
    threads: int | None = None,
) -> dict:
    """Train `algo` on `env_id`; returns a summary dict (also written to OUT/train.json).

    `threads`: torch's intra-op threads (None: torch's default; 1 on a shared machine)."""
    from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback, EvalCallback
    from stable_baselines3.common.vec_env import VecFrameStack, VecNormalize

    hp = load_hyperparams(algo, env_id, config)
    stack = frame_stack_of(hp)
    if threads is not None:
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise TrainingError(f"--threads = {threads!r} is not admissible: must be an integer >= 1")
        import torch

        torch.set_num_threads(threads)
    if timesteps is not None and (not isinstance(timesteps, int) or timesteps < 1):
        raise TrainingError(f"--timesteps = {timesteps!r} is not admissible: must be an integer >= 1")
    if not isinstance(seed, int) or seed < 0:
        raise TrainingError(f"--seed = {seed!r} is not admissible: must be an integer >= 0")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    total = int(timesteps if timesteps is not None else float(hp.get("n_timesteps", 1e5)))
    n = int(n_envs or hp.get("n_envs", 8))
    norm = _parse(hp.get("normalize", {"norm_obs": True, "norm_reward": False}))
    norm = {"norm_obs": True, "norm_reward": False} if norm is True else (norm or {})
    kwargs = {k: _schedule(_parse(v)) for k, v in hp.items() if k not in ZOO_KEYS + OWN_KEYS}
    if "policy_kwargs" in hp:
        kwargs["policy_kwargs"] = _parse(hp["policy_kwargs"])
    venv, cfg = make_env(env_id, hp, n, seed)
    # the same held-out episodes at every evaluation
    eval_env, _ = make_env(env_id, hp, min(eval_episodes, 32), EVAL_SEED, same_episodes=True)

    run = {
        "algo": algo,
        "env": env_id,
        "seed": seed,
        "timesteps": total,
        "n_envs": n,
        "hyperparams": hp,
        "env_config": cfg.to_dict(),
        "residual": residual_spec(hp),
        "frame_stack": stack,
        "normalize": norm,
        "eval_seed": EVAL_SEED,
        "versions": _versions(),
    }
    _write(out / "run.yaml", yaml.safe_dump(json.loads(json.dumps(run, default=str)), sort_keys=False).encode())

    Algo = _algo_class(algo)
    last = _last_checkpoint(out) if resume else None
    if last is not None:
        steps = re.findall(r"_(\d+)_steps", last.name)[0]
        venv = VecNormalize.load(str(out / "checkpoints" / f"rl_model_vecnormalize_{steps}_steps.pkl"), venv)
        venv = VecFrameStack(venv, stack) if stack > 1 else venv
        model = Algo.load(str(last), env=venv, tensorboard_log=str(out / "tb"))
        done = model.num_timesteps
    else:
        venv = VecNormalize(venv, gamma=float(hp.get("gamma", 0.99)), **norm)
        venv = VecFrameStack(venv, stack) if stack > 1 else venv
        model = Algo(
            hp.get("policy", "MlpPolicy"), venv, seed=seed, tensorboard_log=str(out / "tb"), verbose=verbose, **kwargs
        )
        done = 0
    eval_env = VecNormalize(eval_env, training=False, norm_reward=False, norm_obs=norm.get("norm_obs", True))
    eval_env = VecFrameStack(eval_env, stack) if stack > 1 else eval_env
    freq = int(eval_freq or max(total // (10 * n), 1))
    callbacks = CallbackList(
        [
            CheckpointCallback(save_freq=freq, save_path=str(out / "checkpoints"), save_vecnormalize=True),
            EvalCallback(
                eval_env,
                n_eval_episodes=eval_episodes,
                eval_freq=freq,
                best_model_save_path=str(out / "best"),
                log_path=str(out / "eval"),
                deterministic=True,
                callback_on_new_best=_save_normalization(out / "best" / "vecnormalize.pkl"),
            ),
        ]
    )
    t0 = time.perf_counter()
    model.learn(
        total_timesteps=max(total - done, 0),
        callback=callbacks,
        progress_bar=progress,
        reset_num_timesteps=last is None,
        tb_log_name=algo,
    )
    wall = time.perf_counter() - t0
    # the final model and its (then frozen) normalisation; the best one on the held-out seeds too
    model.save(str(out / "final_model"))
    model.get_vec_normalize_env().save(str(out / "vecnormalize_final.pkl"))
    best = out / "best" / "best_model.zip"
    chosen = best if best.exists() else out / "final_model.zip"
    stats = (
        out / "best" / "vecnormalize.pkl"
        if best.exists() and (out / "best" / "vecnormalize.pkl").exists()
        else out / "vecnormalize_final.pkl"
    )
    _write(out / "model.zip", chosen.read_bytes())
    _write(out / "vecnormalize.pkl", stats.read_bytes())
    summary = {
        "wall_s": wall,
        "timesteps": int(model.num_timesteps),
        "resumed_from": str(last) if last else None,
        "model": "best on held-out seeds" if best.exists() else "final",
    }
    _write(out / "train.json", json.dumps(summary, indent=2).encode())
    venv.close()
    eval_env.close()
    return summary


def _write(path: Path, data: bytes) -> None:
    atomic_write(path, lambda f: f.write(data))


def _save_normalization(path: Path):
    """Callback for EvalCallback(callback_on_new_best=...): saves the training env's VecNormalize
    statistics beside each new best model, so that best_model.zip and its statistics match (the
    EvalCallback itself syncs them into the eval env before evaluating)."""
    from stable_baselines3.common.callbacks import BaseCallback

    class SaveNormalization(BaseCallback):
        def _on_step(self) -> bool:
            vn = self.model.get_vec_normalize_env()
            if vn is not None:
                vn.save(str(path))
            return True

    return SaveNormalization()


def _versions() -> dict:
    import platform
    import subprocess

    import gymnasium
    import stable_baselines3
    import torch

    try:
        import sb3_contrib

        contrib = sb3_contrib.__version__
    except ImportError:
        contrib = None

    try:  # the code that made the run, when it is a git checkout
        commit = (
            subprocess.run(
                ["git", "rev-parse", "HEAD"],
                cwd=Path(__file__).resolve().parent,
                capture_output=True,
                text=True,
                timeout=10,
            ).stdout.strip()
            or None
        )
    except (OSError, subprocess.SubprocessError):
        commit = None
    return {
        "python": platform.python_version(),
        "numpy": np.__version__,
        "torch": torch.__version__,
        "stable_baselines3": stable_baselines3.__version__,
        "sb3_contrib": contrib,
        "gymnasium": gymnasium.__version__,
        "git_commit": commit,
    }
