#!/usr/bin/env bash
# Wheel smoke test: build the sdist and, from it, the wheel; install the wheel with the rl extra in a
# fresh virtual environment; from an empty folder (so that nothing is imported from the repository),
# make and step every registered environment (gym.make and gym.make_vec), run a tiny study, list the
# policies and evaluate the shipped learned policy by name. Exits non-zero on the first failure.
#
# ROTBEAM_KERNEL=numpy: the numpy reference path, so that the numba kernels are not compiled (minutes
# on two cores); the compiled path is the test suite's. Usage: scripts/wheel_smoke.sh [PYTHON]
# (default: .venv/bin/python when it exists, else python3; it needs the `build` package).
set -euo pipefail

repo="$(cd "$(dirname "$0")/.." && pwd)"
python="${1:-}"
if [ -z "$python" ]; then
    if [ -x "$repo/.venv/bin/python" ]; then python="$repo/.venv/bin/python"; else python=python3; fi
fi
tmp="$(mktemp -d "${TMPDIR:-/tmp}/rotbeam-wheel.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
start=$SECONDS
step() { printf '\n== wheel smoke [%3d s]: %s\n' "$((SECONDS - start))" "$*"; }
quiet() { "$@" > "$tmp/step.log" 2>&1 || { cat "$tmp/step.log"; exit 1; }; }  # output only on failure

step "build (sdist, then the wheel from the sdist)"
quiet "$python" -m build --outdir "$tmp/dist" "$repo"
wheel="$(ls "$tmp"/dist/*.whl)"
echo "$(basename "$wheel")"
"$python" - "$wheel" <<'EOF'
import sys, zipfile
names = set(zipfile.ZipFile(sys.argv[1]).namelist())
need = ["rotbeam_env/configs/paper.yaml", "rotbeam_env/configs/envs/slew_flexible.yaml",
        "rotbeam_env/configs/envs/slew_flexible_v0.yaml", "rotbeam_env/configs/studies/fig4.yaml",
        "rotbeam_env/configs/agents/ppo.yml", "agents/__init__.py", "agents/trained.py",
        "agents/trained_policies/slew_flexible_ppo/model.zip", "agents/trained_policies/slew_flexible_ppo/run.yaml",
        "agents/trained_policies/slew_flexible_ppo/vecnormalize.pkl"]
missing = [n for n in need if n not in names]
assert not missing, f"the wheel lacks {missing}"
entry = next(n for n in names if n.endswith(".dist-info/entry_points.txt"))
text = zipfile.ZipFile(sys.argv[1]).read(entry).decode()
for group in ("[rotbeam_env.policies]", "[rotbeam_env.policy_loaders]", "[rotbeam_env.commands]", "[console_scripts]"):
    assert group in text, f"entry points lack {group}"
print(f"{len(names)} files; configs, agents and the shipped policy inside; entry points present")
EOF

step "fresh virtual environment: torch (CPU) first, then the wheel with the rl extra"
"$python" -m venv "$tmp/venv"
pip="$tmp/venv/bin/python -m pip install --no-compile"  # no .pyc up front: imported modules compile as they load
quiet $pip "torch==2.13.0"  # the CPU build: a bare torch requirement resolved by stable-baselines3 can pull CUDA
quiet $pip "$wheel[rl]"
bin="$tmp/venv/bin"

mkdir "$tmp/empty"
cd "$tmp/empty"
export ROTBEAM_KERNEL=numpy MPLBACKEND=Agg

step "every registered environment makes and steps (gym.make, gym.make_vec)"
"$bin/python" - <<'EOF'
import importlib.util
from pathlib import Path

import gymnasium as gym
import numpy as np

import rotbeam_env
from rotbeam_env.envs.registration import ENVS

for mod in ("rotbeam_env", "agents"):  # from the installed wheel, not from a source tree
    origin = Path(importlib.util.find_spec(mod).origin)
    assert "site-packages" in origin.parts, f"{mod} imported from {origin}"
for env_id in ENVS:
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs), env_id
    for _ in range(3):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(reward) and not terminated, env_id
    env.close()
    envs = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=1)
    assert obs.shape == (3,) + env.observation_space.shape, env_id
    obs, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
    assert reward.shape == (3,) and np.all(np.isfinite(reward)), env_id
    envs.close()
    print(f"{env_id}: make and make_vec step")
EOF

step "rotbeam study --list, and a tiny study"
"$bin/rotbeam" study --list | grep -q "^fig4 "
"$bin/rotbeam" study fig4 --samples 4 --seed 1 --out "$tmp/study"
for f in data.npz metadata.json bands.png convergence.png; do test -s "$tmp/study/$f"; done

step "rotbeam modes, and the plugin command train"
"$bin/rotbeam" modes --count 2 --json > /dev/null
"$bin/rotbeam" train --help | grep -q -- "--algo"

step "rotbeam evaluate --list-policies"
"$bin/rotbeam" evaluate --list-policies | tee "$tmp/policies.txt"
for name in eq38 eq39 cycloidal bangbang zv zvd lqr slew-flexible-ppo; do
    grep -q "^$name " "$tmp/policies.txt" || { echo "policy $name is not listed"; exit 1; }
done

step "rotbeam evaluate the shipped learned policy by name, on the env id it was trained on"
"$bin/rotbeam" evaluate --env rotbeam_env/SlewFlexible-v0 --policy slew-flexible-ppo --episodes 4 --seed 3000000 \
    --batch 4 --out "$tmp/eval" --json 2> "$tmp/eval.err" > "$tmp/eval.json" || { cat "$tmp/eval.err"; exit 1; }
if grep -q "rotbeam: warning" "$tmp/eval.err"; then cat "$tmp/eval.err"; echo "unexpected warning"; exit 1; fi
"$bin/python" - "$tmp/eval.json" <<'EOF'
import json, sys
data = json.load(open(sys.argv[1]))
c = data["counts"]
assert data["policy"] == "slew-flexible-ppo" and c["episodes"] == 4, data
assert c["diverged"] == 0 and c["success"] == 4, c  # it reaches the target at rest (tests/agents/test_shipped_policy.py)
print(f"{c['episodes']} episodes, {c['success']} succeeded; residual RMS {data['residual_rms']['mean']:.3e} m")
EOF
test -s "$tmp/eval/metrics.json"

step "passed"
