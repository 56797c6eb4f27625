"""Policies by name through the entry-point group rotbeam_env.policies, the env versions, and the
warning when a trained policy is evaluated on another env id than its training's."""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from rotbeam_env.cli import main
from rotbeam_env.envs.config import load_env_config
from rotbeam_env.envs.registration import ENVS
from rotbeam_env.policy_registry import (
    GROUP,
    PolicyEnvWarning,
    PolicyError,
    check_trained_on,
    list_policies,
    make_policy,
    policy_names,
)

ROOT = Path(__file__).resolve().parent.parent
SHIPPED = ROOT / "agents" / "trained_policies"
V0, V1 = "rotbeam_env/SlewFlexible-v0", "rotbeam_env/SlewFlexible-v1"


def test_every_agents_policy_and_shipped_run_is_registered():
    from agents.policies import POLICIES

    names = set(policy_names())
    assert set(POLICIES) <= names, set(POLICIES) - names
    folders = [p.name for p in SHIPPED.iterdir() if (p / "model.zip").exists()]
    assert folders, "no shipped policy found"
    for folder in folders:
        assert folder.replace("_", "-") in names, folder


def test_registered_factory_is_the_agents_class():
    """The entry point of each name builds the same class as agents.policies.make_policy (a typo in
    pyproject.toml's table would map a name to another policy)."""
    from agents.policies import POLICIES
    from agents.policies import make_policy as agents_make_policy

    cfg = load_env_config(ENVS[V1])
    for name in POLICIES:
        if name == "eq38":
            continue  # an eq38-task policy: its own env below
        assert type(make_policy(name, cfg)) is type(agents_make_policy(name, cfg)), name
    eq38 = load_env_config(ENVS["rotbeam_env/Eq38-v0"])
    assert type(make_policy("eq38", eq38)).__name__ == "Eq38Policy"


def test_list_policies_cli_one_a_line_name_first(capsys):
    assert main(["evaluate", "--list-policies"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert [line.split()[0] for line in lines] == list(policy_names())
    assert {"lqr", "slew-flexible-ppo", "zvd"} <= {line.split()[0] for line in lines}
    described = dict(list_policies())
    assert all(described.values()), described  # every policy has a one-line description


def test_unknown_name_names_the_registered_ones():
    cfg = load_env_config(ENVS[V1])
    with pytest.raises(PolicyError, match=r"'pid' is unknown; registered policies: .*lqr.*--list-policies"):
        make_policy("pid", cfg)
    assert main(["evaluate", "--env", V1, "--policy", "pid", "--episodes", "1", "--seed", "0"]) == 2


def test_another_package_can_register_a_policy(tmp_path, monkeypatch):
    """A distribution found on sys.path with an entry point in the group is listed and loaded."""
    (tmp_path / "zero_policy_plugin.py").write_text(
        "import numpy as np\n\n"
        "class Zero:\n"
        "    '''Always zero acceleration (a test plugin).'''\n\n"
        "    def __init__(self, config):\n"
        "        self.config = config\n\n"
        "    def predict(self, observation, state=None, episode_start=None, deterministic=True):\n"
        "        obs = np.atleast_2d(observation)\n"
        "        return np.zeros((obs.shape[0], 1), np.float32), state\n"
    )
    info = tmp_path / "zero_policy_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: zero-policy-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{GROUP}]\nzero = zero_policy_plugin:Zero\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert "zero" in policy_names()
    assert dict(list_policies())["zero"] == "Always zero acceleration (a test plugin)."
    cfg = load_env_config(ENVS[V1])
    pol = make_policy("zero", cfg)
    assert pol.config is cfg
    actions, _ = pol.predict(np.zeros((3, 9), np.float32))
    assert actions.shape == (3, 1)
    sys.modules.pop("zero_policy_plugin", None)


# -- env versions --------------------------------------------------------------------------------------
def _subset_mismatches(recorded, actual, where=""):
    """The keys of `recorded` (nested dicts) whose values differ from `actual`'s."""
    if isinstance(recorded, dict):
        if not isinstance(actual, dict):
            return [where]
        return [m for k, v in recorded.items() for m in _subset_mismatches(v, actual.get(k), f"{where}.{k}")]
    if isinstance(recorded, (int, float)) and isinstance(actual, (int, float)) and not isinstance(recorded, bool):
        return [] if np.isclose(recorded, actual, rtol=1e-12, atol=0) else [where]
    return [] if recorded == actual or (isinstance(recorded, list) and list(actual or []) == recorded) else [where]


@pytest.mark.parametrize("folder", [p.name for p in SHIPPED.iterdir() if (p / "run.yaml").exists()])
def test_shipped_run_records_the_plant_of_the_id_it_names(folder):
    """Every plant, task and disturbance entry of the run's recorded env config equals the preset of
    the id the run names (the reward is the run's own, env_kwargs): the id is the training env."""
    run = yaml.safe_load((SHIPPED / folder / "run.yaml").read_text())
    env_id = run["env"]
    assert env_id in ENVS, env_id
    recorded = {k: v for k, v in run["env_config"].items() if k != "reward"}
    assert _subset_mismatches(recorded, load_env_config(ENVS[env_id]).to_dict()) == []


def test_slew_flexible_versions_differ_only_in_the_plant():
    """v1 is v0 on the converged mesh (6 elements, averaged membrane, rtol 1e-4) whose diverged
    episodes are charged the termination bound; the task, the randomisation, the reward weights, the
    control and the disturbances are the same."""
    v0, v1 = (load_env_config(ENVS[i]).to_dict() for i in (V0, V1))
    changed = {
        ("beam", "elements"): (8, 6),
        ("model", "membrane"): ("point", "average"),
        ("integrator", "rtol"): (1e-6, 1e-4),
    }
    for (part, key), (old, new) in changed.items():
        assert (v0["plant"][part].pop(key), v1["plant"][part].pop(key)) == (old, new), (part, key)
    assert (v0["reward"].pop("termination"), v1["reward"].pop("termination")) == ("none", "bound")
    assert v0 == v1


def test_both_versions_are_registered_with_gymnasium():
    import gymnasium as gym

    for env_id in (V0, V1):
        env = gym.make(env_id)
        assert env.unwrapped.config.plant.beam.elements == (8 if env_id == V0 else 6)
        env.close()


# -- the warning -------------------------------------------------------------------------------------
class _Trained:
    trained_on = V0

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        return np.zeros((np.atleast_2d(observation).shape[0], 1), np.float32), state


def test_check_trained_on_warns_only_for_another_id():
    with pytest.warns(PolicyEnvWarning, match=f"trained on {V0} but is evaluated on {V1}"):
        check_trained_on(_Trained(), "p", V1)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_trained_on(_Trained(), "p", V0)
        check_trained_on(_Trained(), "p", None)  # a custom EnvConfig: no id to compare
        check_trained_on(object(), "p", V1)  # a policy that records nothing


def test_shipped_policy_warns_on_the_other_version_not_on_its_own(capsys):
    pytest.importorskip("stable_baselines3")
    from rotbeam_env.evaluate import evaluate

    with warnings.catch_warnings():
        warnings.simplefilter("error", PolicyEnvWarning)
        res = evaluate(V0, "slew-flexible-ppo", 1, 3_000_000, progress=False)
    assert res.policy == "slew-flexible-ppo" and not res.diverged.any()
    with pytest.warns(PolicyEnvWarning, match=f"'slew-flexible-ppo' was trained on {V0} but is evaluated on {V1}"):
        evaluate(V1, "slew-flexible-ppo", 1, 3_000_000, progress=False)
    # the command line says it in one line, as a warning, and still evaluates
    assert (
        main(["evaluate", "--env", V1, "--policy", "slew-flexible-ppo", "--episodes", "1", "--seed", "0", "--json"])
        == 0
    )
    err = capsys.readouterr().err
    assert err.startswith("rotbeam: warning: policy 'slew-flexible-ppo' was trained on " + V0)


def test_a_broken_plugin_is_listed_not_fatal(tmp_path, monkeypatch):
    """A registered policy whose module does not import (a missing optional dependency) is listed with
    the reason, the others still load, and asking for it is one clear error."""
    info = tmp_path / "broken_policy_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: broken-policy-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[{GROUP}]\nbroken = no_such_module_anywhere:Policy\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    listed = dict(list_policies())
    assert listed["broken"].startswith("(not available:") and "ModuleNotFoundError" in listed["broken"]
    assert listed["lqr"] and not listed["lqr"].startswith("(not available")
    with pytest.raises(PolicyError, match="'broken' .*cannot be imported: ModuleNotFoundError"):
        make_policy("broken", load_env_config(ENVS[V1]))
