"""A rigid tip body (payload) in configs, per-sample models, runs (compiled, numpy, Radau) and environments.

Every expectation is another path through the program (numpy against compiled, a batch against single
runs, the modal stepper against scipy Radau, a vector environment against single ones) or a check of
validation; the physics of the body is tested in test_payload.py.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import PAPER, both
from rotbeam_env import simulate
from rotbeam_env.config import ConfigError, load_config
from rotbeam_env.envs import randomize
from rotbeam_env.envs.config import Dispersion, load_env_config
from rotbeam_env.envs.plant import Plant
from rotbeam_env.fem.modal import modal_system
from rotbeam_env.fem.model import build_model
from rotbeam_env.laws import make_law


def rel_max(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# ------------------------------------------------------------------------------ per sample, config, runs
def test_per_sample_payloads_equal_a_loop_of_single_models():
    m, J = np.array([0.0, 0.3, 1.1]), np.array([0.02, 0.0, 0.005])
    batch = build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=4, payload_mass=m, payload_inertia=J)
    assert batch.S == 3
    for i in range(3):
        one = build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=4, payload_mass=m[i], payload_inertia=J[i])
        sub = batch.take([i])
        for name in ("M", "G", "K0", "strain_map"):
            np.testing.assert_array_equal(getattr(sub, name), getattr(one, name), err_msg=name)
        for a, b in zip(sub.loads, one.loads):
            np.testing.assert_array_equal(a, b)
    # per-sample sections and payloads together; a mismatch of the sample counts is refused
    secs = [PAPER, dataclasses.replace(PAPER, EA=2 * PAPER.EA), PAPER]
    both = build_model(sections=secs, length=1.0, hub_radius=0.2, n_elem=4, payload_mass=m)
    assert both.M[1, -3, -3] == pytest.approx(batch.M[1, -3, -3])  # the tip's u: the section's mass + m_p
    with pytest.raises(ValueError, match="payload"):
        build_model(sections=secs[:2], length=1.0, hub_radius=0.2, n_elem=4, payload_mass=m)


@pytest.mark.parametrize(
    "kw, word",
    [
        ({"payload_mass": -0.1}, "payload.mass = -0.1"),
        ({"payload_inertia": math.nan}, "payload.inertia = nan"),
        ({"payload_mass": np.array([0.1, -2.0])}, "sample 1"),
        ({"payload_mass": [0.1, 0.2], "payload_inertia": [1.0, 2.0, 3.0]}, "agree"),
        ({"payload_mass": "heavy"}, "payload.mass"),
    ],
)
def test_bad_payloads_are_refused_by_name(kw, word):
    with pytest.raises(ValueError, match=word.replace(".", r"\.")):
        build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=3, **kw)


@pytest.mark.parametrize(
    "item, word",
    [
        ("payload.mass=-1", "payload.mass = -1"),
        ("payload.inertia=inf", "payload.inertia"),
        ("payload.size=1", "payload.size"),
    ],
)
def test_payload_config_is_validated(item, word):
    with pytest.raises(ConfigError, match=word.replace(".", r"\.")):
        load_config(overrides=[item])


def test_config_payload_reaches_the_model():
    config = load_config(overrides=["beam.elements=4", "payload.mass=0.25", "payload.inertia=0.001"])
    assert (config.payload.mass, config.payload.inertia) == (0.25, 0.001)
    model = simulate.model_from_config(config)
    bare = simulate.model_from_config(load_config(overrides=["beam.elements=4"]))
    dM = model.M[0] - bare.M[0]
    tip = [model.tip_u, model.tip_v, model.index(4, 2)]
    np.testing.assert_allclose(np.diag(dM)[tip], [0.25, 0.25, 0.001], rtol=1e-12)
    dM[np.ix_(tip, tip)] -= np.diag([0.25, 0.25, 0.001])
    assert np.abs(dM).max() < 1e-15


PAYLOAD_RUN = ["beam.elements=6", "payload.mass=0.1", "payload.inertia=2e-4"]


def test_compiled_equals_numpy_with_a_payload(monkeypatch):
    """The compiled step takes fA, fT, Ghat, Phi of the modal system: one payload and per-sample payloads."""
    pytest.importorskip("numba")
    config = load_config(overrides=PAYLOAD_RUN)
    law = make_law("eq39", psi0=0.6, T0=0.2)
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 0.3, 1e-3))
    assert rel_max(new.tip_v, ref.tip_v) < 1e-10 and rel_max(new.tip_u, ref.tip_u) < 1e-10
    model = build_model(
        sections=PAPER,
        length=1.0,
        hub_radius=0.2,
        n_elem=6,
        payload_mass=np.array([0.0, 0.1, 0.25]),
        payload_inertia=np.array([0.0, 2e-4, 1e-3]),
    )
    law3 = make_law("eq39", psi0=np.full(3, 0.6), T0=np.full(3, 0.2))
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law3, 0.3, 1e-3, model=model))
    assert rel_max(new.tip_v, ref.tip_v) < 1e-10
    assert rel_max(ref.tip_v[:, 1], simulate.simulate(config, law, 0.3, 1e-3).tip_v[:, 0]) < 1e-10


def test_per_sample_payload_run_equals_single_runs(monkeypatch):
    monkeypatch.setenv("ROTBEAM_KERNEL", "numpy")
    m, J = np.array([0.0, 0.1, 0.25]), np.array([0.0, 2e-4, 1e-3])
    config = load_config(overrides=["beam.elements=6"])
    model = build_model(sections=PAPER, length=1.0, hub_radius=0.2, n_elem=6, payload_mass=m, payload_inertia=J)
    law = make_law("eq39", psi0=np.array([0.6, 0.5, 0.7]), T0=np.array([0.2, 0.17, 0.23]))
    batch = simulate.simulate(config, law, 0.3, 1e-3, model=model)
    peaks = np.abs(batch.tip_v).max(0)
    shared = simulate.simulate(config, law, 0.3, 1e-3, model=model, workers=2)  # each thread its samples' model
    assert rel_max(shared.tip_v, batch.tip_v) < 1e-12
    for i in range(3):
        one = simulate.simulate(apply(config, m[i], J[i]), make_law("eq39", psi0=law.psi0[i], T0=law.T0[i]), 0.3, 1e-3)
        assert rel_max(batch.tip_v[:, i], one.tip_v[:, 0]) < 1e-10
    assert np.unique(np.round(peaks, 8)).size == 3


def apply(config, mass, inertia):
    return dataclasses.replace(
        config, payload=dataclasses.replace(config.payload, mass=float(mass), inertia=float(inertia))
    )


def test_against_radau_with_a_payload():
    """The modal stepper against scipy Radau on Eq. 28 with the body in M, G, f_A and f_T (rtol 1e-9): 1e-6
    of the peak measured with 1 ms steps (as without a body), the body's effect 2.4 times the bare peak."""
    from rotbeam_env import reference

    config = load_config(overrides=[*PAYLOAD_RUN, "integrator.dt=1e-3"])
    law = make_law("eq38", A=5.0)
    sim = simulate.simulate(config, law, 0.2, 1e-3)
    ref = reference.radau(config, law, 0.2, sim.t, rtol=1e-9)
    assert rel_max(sim.tip_v[:, 0], ref["tip_v"]) < 1e-4
    bare = simulate.simulate(load_config(overrides=["beam.elements=6", "integrator.dt=1e-3"]), law, 0.2, 1e-3)
    assert rel_max(sim.tip_v[:, 0], bare.tip_v[:, 0]) > 0.1  # the body matters here


# ---------------------------------------------------------------------------------------- environments
def _payload_env(delta=0.2):
    cfg = load_env_config("slew_flexible")
    plant = apply(cfg.plant, 0.05, 1e-4)
    rnd = (
        *cfg.randomize,
        Dispersion(key="payload.mass", law="gamma", delta=delta),
        Dispersion(key="payload.inertia", law="uniform", delta=0.1),
    )
    return dataclasses.replace(cfg, plant=plant, randomize=rnd)


def test_env_randomises_the_payload_per_episode_and_resets_carry_it():
    cfg = _payload_env()
    assert cfg.payload_keys == ("payload.mass", "payload.inertia")
    names = randomize.parameter_names(cfg)
    assert "payload.mass" in names and "payload.inertia" in names
    plan = randomize.laws(cfg, 1.0)
    rng = np.random.default_rng(5)
    params = randomize.draw(cfg, 1.0e9, 4, rng, plan)
    assert np.unique(params["payload.mass"]).size == 4
    lo, hi = Dispersion(key="payload.inertia", law="uniform", delta=0.1).bounds(1e-4)
    assert np.all((params["payload.inertia"] >= lo) & (params["payload.inertia"] <= hi))
    plant = Plant(cfg, 4, params)
    st = plant.stepper
    assert st.model.S == 4

    def alone(p, i, **payload):  # sample i of draws p, built on its own (its payload replaced by `payload`)
        one = {k: np.atleast_1d(v[i]) for k, v in p.items()} | {k: np.atleast_1d(v) for k, v in payload.items()}
        model = plant._models(one)
        system = modal_system(
            model, one["hub.k_v"], one["hub.k_theta"], one["beam.clamp_angle"], tuple(cfg.plant.damping.zeta)
        )
        return model, system

    new = randomize.draw(cfg, 1.0e9, 2, rng, plan)
    plant.reset([1, 3], new)
    tip = st.model.tip_v
    for i, (p, k) in {0: (params, 0), 1: (new, 0), 2: (params, 2), 3: (new, 1)}.items():
        model, system = alone(p, k)
        np.testing.assert_array_equal(st.model.M[i], model.M[0])
        np.testing.assert_array_equal(st.model.G[i], model.G[0])
        np.testing.assert_allclose(st.system.omega[i], system.omega[0], rtol=1e-12)
        np.testing.assert_allclose(np.abs(st.system.fT[i]), np.abs(system.fT[0]), rtol=1e-9, atol=1e-12)
        empty, _ = alone(p, k, **{"payload.mass": 0.0, "payload.inertia": 0.0})
        assert st.model.M[i, tip, tip] - empty.M[0, tip, tip] == pytest.approx(p["payload.mass"][k], rel=1e-12)


def test_vector_env_with_random_payloads_equals_single_envs():
    """The batched env (one per-sample model, resets replacing samples) equals independent single envs."""
    import gymnasium as gym
    from gymnasium.vector import SyncVectorEnv

    import rotbeam_env  # noqa: F401  (registers the environments)

    cfg, n = _payload_env(), 3
    flex = "rotbeam_env/SlewFlexible-v0"
    native = gym.make_vec(flex, num_envs=n, vectorization_mode="vector_entry_point", max_episode_steps=4, config=cfg)
    sync = SyncVectorEnv([lambda: gym.make(flex, max_episode_steps=4, config=cfg) for _ in range(n)])
    o1, i1 = native.reset(seed=7)
    o2, i2 = sync.reset(seed=7)
    np.testing.assert_array_equal(o1, o2)
    masses = [np.asarray(i1["payload.mass"]).copy()]
    rng = np.random.default_rng(0)
    for _ in range(10):  # two resets of every sample
        a = rng.uniform(-1, 1, size=(n, 1)).astype(np.float32)
        r1, r2 = native.step(a), sync.step(a)
        np.testing.assert_allclose(r1[4]["tip_v"], r2[4]["tip_v"], rtol=1e-9, atol=1e-15)
        np.testing.assert_array_equal(r1[4]["payload.mass"], r2[4]["payload.mass"])
        masses.append(np.asarray(r1[4]["payload.mass"]).copy())
    assert np.unique(np.concatenate(masses)).size > n  # new payloads were drawn at the resets
    native.close()
    sync.close()
