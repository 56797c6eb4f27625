"""The compiled co-rotational energy (solver.compiled.corotational) against fem.corotational, piece by
piece and in whole runs.

Two independent implementations of the same arithmetic: the numpy one in batched element arrays,
the compiled one element by element inside the step kernel. Each comparison fails if either drifts.
Pieces: the internal force, the consistent tangent and the small-strain record at slopes of 0.5 rad,
per-sample sections, a rigid and an elastic hub. Runs: Kane's spin-up (Newton on the stiff axial
coupling), SlewPayload-v1 episodes with a per-sample payload (fixed point, Newton, rebased modes, resets), a
batch shared out over threads, and the validity record.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from conftest import both
from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.fem import corotational as cr
from rotbeam_env.fem.model import build_model
from rotbeam_env.laws import make_law
from rotbeam_env.section.constants import direct_section
from rotbeam_env.solver.compiled import corotational as kernels
from rotbeam_env.solver.compiled import sharing
from rotbeam_env.solver.compiled.jit import AVAILABLE

pytestmark = pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")
KANE = Path(__file__).resolve().parents[2] / "configs" / "kane.yaml"
PAYLOAD = "rotbeam_env/SlewPayload-v1"  # (rebased modes: the rebases of a vector env with resets, on both paths)


def rel_max(x, ref) -> float:
    return float(np.nanmax(np.abs(np.asarray(x) - ref)) / np.nanmax(np.abs(ref)))


def _models():
    """Two sections per sample (Timoshenko, distinct moduli) on an elastic hub, and one Euler-Bernoulli
    section on a rigid hub: the shear parameter and the constrained dofs both take their branches."""
    timoshenko = [direct_section(EA=2.0e6 * f, EI=40.0 * f, GAs=5.0e5 * f, rhoA=1.2, rhoI=1e-4) for f in (1.0, 1.7)]
    eb = direct_section(EA=3.0e7, EI=1.0e4, GAs=np.inf, rhoA=2.0, rhoI=0.0)
    return {
        "timoshenko_per_sample": build_model(
            sections=timoshenko, length=3.0, hub_radius=0.2, n_elem=5, strain="corotational"
        ),
        "euler_bernoulli_rigid_hub": build_model(
            sections=eb, length=10.0, hub_radius=0.0, n_elem=4, rigid_hub=True, strain="corotational"
        ),
    }


def _large_states(model, B, seed):
    """States with slopes up to about 0.5 rad (whole-element rotations far past the moderate range)."""
    rng = np.random.default_rng(seed)
    x = np.linspace(0.0, model.length, model.n_elem + 1)
    full = np.zeros((B, 3 * (model.n_elem + 1)))
    amp = rng.uniform(0.1, 0.5, (B, 1))
    full[:, 1::3] = amp * x**2 / model.length + rng.normal(0.0, 1e-3, (B, x.size))  # v
    full[:, 2::3] = 2.0 * amp * x / model.length + rng.normal(0.0, 0.05, (B, x.size))  # theta
    full[:, 0::3] = -0.5 * amp**2 * x + rng.normal(0.0, 1e-4, (B, x.size))  # u (nearly inextensible)
    return full[:, model.free]


# ------------------------------------------------------------------------------------------ pieces
@pytest.mark.parametrize("name", ["timoshenko_per_sample", "euler_bernoulli_rigid_hub"])
def test_force_tangent_and_validity_equal_fem_corotational(name):
    model = _models()[name]
    B = 2
    q = _large_states(model, B, seed=len(name))
    group = kernels.group(model)
    assert group[0]
    f_ref = cr.internal_force(model, q)
    K_ref = cr.tangent(model, q)
    strain_ref, rot_ref = cr.validity(model, q)
    assert np.abs(f_ref).max() > 1e-3 * np.abs(cr.linear_force(model, q)).max()  # the non-linear part is large
    for b in range(B):
        sec = b if model.S > 1 else 0
        f = np.empty(model.n)
        kernels.force(q[b], group, sec, f)
        np.testing.assert_allclose(f, f_ref[b], rtol=0, atol=1e-12 * np.abs(f_ref[b]).max())
        K = kernels.tangent(q[b], group, sec, model.n)
        np.testing.assert_allclose(K, K_ref[b], rtol=0, atol=1e-12 * np.abs(K_ref[b]).max())
        strain, rot = kernels.validity(q[b], group)
        assert strain == pytest.approx(strain_ref[b], rel=1e-12) and rot == pytest.approx(rot_ref[b], rel=1e-12)


def test_moderate_models_carry_an_empty_group():
    """The moderate energies keep their own kernels: the group's flag is off, with arrays of the same
    types (one compilation of the step for every model)."""
    paper = simulate.model_from_config(load_config(overrides=["beam.elements=4", "model.strain=full"]))
    off, on = kernels.group(paper), kernels.group(_models()["timoshenko_per_sample"])
    assert not off[0] and on[0]
    assert [np.asarray(a).dtype for a in off[1:]] == [np.asarray(a).dtype for a in on[1:]]
    assert [np.ndim(a) for a in off[1:]] == [np.ndim(a) for a in on[1:]]


def test_band_holds_every_non_zero():
    model = _models()["timoshenko_per_sample"]
    bnd = kernels.band(model.K0)
    cols = np.arange(model.n)
    outside = (cols[None, :] < bnd[:, :1]) | (cols[None, :] >= bnd[:, 1:])
    assert np.all(model.K0[:, outside] == 0.0)
    assert np.all(bnd[:, 1] - bnd[:, 0] <= 9)  # a node couples to its neighbours' three dofs


# -------------------------------------------------------------------------------------------- runs
def test_kane_spin_up_equals_numpy(monkeypatch):
    """Kane's spin-up at 10 elements for 4 s (tip lag to about 2 % of L): Newton on the stiff axial
    coupling most steps; the validity record (largest strain and chord-relative rotation) too."""
    config = load_config(KANE, ["beam.elements=10"])
    law = make_law("spinup", omega_s=6.0, t_s=15.0)
    ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 4.0, 0.01))
    assert not ref.failed.any() and np.abs(ref.tip_v).max() > 0.01 * config.beam.length
    assert ref.meta["newton_sample_steps"] > 0  # the Newton branch is exercised
    assert new.meta["newton_sample_steps"] == ref.meta["newton_sample_steps"]
    for probe in ("tip_v", "tip_u", "tip_v_dot"):
        assert rel_max(getattr(new, probe), getattr(ref, probe)) < 1e-9, probe
    for record in ("max_strain", "max_local_rotation", "max_slope", "max_rotation", "q_norm2_integral"):
        got, want = getattr(new, record), getattr(ref, record)
        assert want[0] > 0, record
        np.testing.assert_allclose(got, want, rtol=1e-9, err_msg=record)


def _payload_episodes(num_envs, steps, seed):
    """A SlewPayload-v1 batch (a payload drawn per sample, so a per-sample model), stepped under
    random actions with its resets; the observations, the final dofs and the episodes' metrics."""
    envs = gym.make_vec(PAYLOAD, num_envs=num_envs, vectorization_mode="vector_entry_point")
    obs, _ = envs.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, (steps, num_envs, 1)).astype(np.float32)
    out = [obs]
    for a in actions:
        out.append(envs.step(a)[0])
    plant = envs.unwrapped.core.plant
    assert plant.per_sample
    stats = plant.stepper.stats
    records = {k: getattr(stats, k).copy() for k in ("max_strain", "max_local_rotation")}
    records["newton_samples"] = stats.newton_samples
    records["rebases"] = plant.stepper.rebasing.count
    q, metrics, compiled = plant.q(), envs.unwrapped.metrics(), plant.stepper.compiled
    envs.close()
    return np.array(out), q, metrics, compiled, records


def test_slew_payload_batch_equals_numpy(monkeypatch):
    """Eight SlewPayload-v1 episodes of 150 steps (3 s: the slews' large deflections), stepped in
    shards on the threads, on both paths: observations, dofs and metrics."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = both(monkeypatch, lambda: _payload_episodes(8, 150, 3))
    (o_ref, q_ref, m_ref, c_ref, r_ref), (o_new, q_new, m_new, c_new, r_new) = ref, new
    assert not c_ref and c_new
    assert np.abs(q_ref).max() > 0
    assert rel_max(q_new, q_ref) < 1e-9
    # the observations are float32 from states equal to 1e-9: equal, or one float32 rounding apart
    # at the signal's scale (a noisy, scaled signal is rounded once more before it is stored)
    scale = np.spacing(np.abs(o_ref).max((0, 1)))
    assert np.all(np.abs(o_new - o_ref) <= scale)
    assert m_ref["peak_tip_deflection"].max() > 0
    for k in m_ref:  # every episode's metrics, relative to the metric's largest over the batch
        finite = np.isfinite(m_ref[k])  # (inf: not settled; equal where not finite)
        np.testing.assert_array_equal(m_new[k][~finite], m_ref[k][~finite], err_msg=k)
        diff = np.abs(m_new[k][finite] - m_ref[k][finite])
        assert diff.max(initial=0.0) <= 1e-9 * np.abs(m_ref[k][finite]).max(initial=0.0), k
    for k in ("max_strain", "max_local_rotation"):  # the validity record, of the episodes running at the end
        assert r_ref[k].min() > 0, k
        np.testing.assert_allclose(r_new[k], r_ref[k], rtol=1e-9, err_msg=k)
    assert r_ref["newton_samples"] > 0 and r_new["newton_samples"] == r_ref["newton_samples"]
    assert r_ref["rebases"] > 0 and r_new["rebases"] == r_ref["rebases"]


def test_slew_payload_shared_out_equals_serial_bit_for_bit(monkeypatch):
    """However the batch is shared out (OpenMP or helper threads), each sample's arithmetic is its own."""

    def run(how):
        monkeypatch.setattr(sharing, "MODE", how)
        return _payload_episodes(8, 40, 5)

    ref = run("serial")
    for mode in ("auto", "pool"):
        new = run(mode)
        np.testing.assert_array_equal(new[1], ref[1])
        np.testing.assert_array_equal(new[0], ref[0])


# ----------------------------------------------------------------------- rotary inertia: no softening
def _payload_beam(J_p):
    """A 1 m Euler-Bernoulli arm (f1 about 1.2 Hz) on a rigid hub with a tip disc of inertia J_p [kg m^2]
    per sample, co-rotational: at 4 rad/s the rotary part of M (J_p, J22rho) is 3 % of f1."""
    sec = direct_section(EA=1e5, EI=10.0, GAs=np.inf, rhoA=1.0, rhoI=1e-3)
    return build_model(
        sections=sec,
        length=1.0,
        hub_radius=0.1,
        n_elem=6,
        rigid_hub=True,
        strain="corotational",
        payload_mass=np.full(len(J_p), 0.2),
        payload_inertia=np.asarray(J_p, float),
    )


def _frequency(t, v):
    """The mean frequency [Hz] of the oscillation v(t) about 0 from its first and last zero crossings."""
    s = np.flatnonzero(np.sign(v[:-1]) * np.sign(v[1:]) < 0)
    tz = t[s] - v[s] * (t[s + 1] - t[s]) / (v[s + 1] - v[s])
    return 0.5 * (tz.size - 1) / (tz[-1] - tz[0])


def test_rotary_inertia_does_not_soften_the_stepper(monkeypatch):
    """Small vibration about the steady state at constant hub speed: the Stepper's frequency is fem.modal's
    rotating frequency with the spin-softening mass M_c = M - R and the Coriolis coupling (measured
    4e-7 apart); softening with the whole M, as the paper's energies do, gives 3 % less. Both paths."""
    import dataclasses

    from rotbeam_env.fem.modal import modal_system, modes, rotating_frequencies, steady_state
    from rotbeam_env.fem.model import spin_mass, stiffness, tangent
    from rotbeam_env.solver.stepper import Stepper

    Omega, J_p = 4.0, [0.05, 0.02]
    model = _payload_beam(J_p)
    f_rot = rotating_frequencies(model, Omega, 0.0, 0.0, 0.0, count=1, gyroscopic=True).frequencies_hz[:, 0]
    f_full = rotating_frequencies(
        dataclasses.replace(model, rotary_mass=None), Omega, 0.0, 0.0, 0.0, count=1, gyroscopic=True
    ).frequencies_hz[:, 0]
    assert np.all(f_rot / f_full - 1.0 > 1e-2)  # the rotary part matters here
    q_s = steady_state(model, Omega, 0.0, 0.0, 0.0)
    first = modes(model.M, stiffness(model, 0.0, 0.0) - Omega**2 * spin_mass(model) + tangent(model, q_s)).Phi[..., 0]
    amp = 1e-4  # [m] at the tip: linear
    q0 = q_s + amp * first / np.abs(first[:, model.tip_v])[:, None]
    system = modal_system(model, 0.0, 0.0, 0.0, (0.0, 0.0))
    t = 1e-3 * np.arange(1, 25001)  # 25 s: 30 periods

    def run():
        st = Stepper(
            model=model,
            system=system,
            law=make_law("constant", omega=[Omega, Omega]),
            h=0.01,
            probes=simulate.probes(model),
        )
        st.eta[:] = np.einsum("bij,bjk,bk->bi", np.swapaxes(system.Phi, -1, -2), model.M, q0)  # Phi^T M q0
        st.set_law(st.law)
        return st.advance(t[-1], t)[..., 0] - q_s[:, model.tip_v], st.compiled

    (v_ref, c_ref), (v_new, c_new) = both(monkeypatch, run)
    assert not c_ref and c_new
    assert rel_max(v_new, v_ref) < 1e-9
    for b in range(2):
        assert np.abs(v_ref[:, b]).max() <= 1.001 * amp  # it rings about the steady state (the same M_c)
        assert _frequency(t, v_ref[:, b]) == pytest.approx(f_rot[b], rel=1e-5)


def test_spin_up_with_a_heavy_tip_disc_against_radau(monkeypatch):
    """Kane's spin-up (6 elements, 8 s) carrying a 1 kg tip body of J_p = 20 kg m^2: the Stepper (5 ms)
    within 1.5e-3 of the peak of scipy Radau, which softens with M_c (measured 5.1e-4; softening with the
    whole M was 0.10 off); the compiled path equals the numpy one."""
    from rotbeam_env.reference import radau

    config = load_config(KANE, ["beam.elements=6", "payload.mass=1", "payload.inertia=20", "integrator.dt=0.005"])
    law = make_law("spinup", omega_s=6.0, t_s=15.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ref, new = both(monkeypatch, lambda: simulate.simulate(config, law, 8.0, 0.01))
    assert rel_max(new.tip_v, ref.tip_v) < 1e-9
    exact = radau(config, law, 8.0, ref.t, rtol=1e-8, atol_q=1e-11, atol_v=1e-9)["tip_v"]
    assert np.abs(ref.tip_v[:, 0] - exact).max() < 1.5e-3 * np.abs(exact).max()
