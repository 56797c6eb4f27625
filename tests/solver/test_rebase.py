"""Modes rebased on the deformed state's tangent (solver.rebase; docs/integrator.md, "Large deflection").

A rebase only changes coordinates: the physical state and its acceleration stay, to rounding. In
free vibration from a static tip deflection of 5 % of L on a slender co-rotational arm, where the
undeformed modes' split breaks down, the rebased step converges to Radau at second order, keeps the
undamped energy, and the compiled path equals the numpy one. A sample that never rebases is the
same as in a run without rebasing.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from rotbeam_env import simulate
from rotbeam_env.config import ConfigError, load_config
from rotbeam_env.envs.config import ENV_CONFIG_DIR
from rotbeam_env.fem.model import nonlinear_energy, stiffness
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau, static_tip_deflection
from rotbeam_env.solver.compiled.jit import AVAILABLE
from rotbeam_env.solver.stepper import Stepper, modal_system

#: The slender arm of SlewPayload-v1 without its payload (3.5 m, 6 elements, co-rotational energy):
#: its preset's plant overrides but the integrator's and the payload's
ARM = [
    k
    for k in yaml.safe_load((ENV_CONFIG_DIR / "slew_payload.yaml").read_text(encoding="utf-8"))["plant"]["set"]
    if not k.startswith(("integrator.", "payload."))
]
ANGLE = 0.005  # [rad]


def _arm(*extra):
    config = load_config(overrides=ARM + list(extra))
    return config, simulate.model_from_config(config)


def _released(config, model, q0, h, angle, kernel="numpy", rtol=1e-6, law=None):
    """A Stepper at rest in the static deflection q0 (n,) (several: (B, n)), hub law `law` (at rest)."""
    q0 = np.atleast_2d(q0)
    B = q0.shape[0]
    system = modal_system(
        model,
        *simulate.springs(config, model),
        np.full(B, config.beam.clamp_angle),
        tuple(config.damping.zeta),
    )
    law = law or make_law("constant", omega=0.0)
    st = Stepper(
        model=model,
        system=system,
        law=law,
        h=h,
        rtol=rtol,
        probes=simulate.probes(model),
        kernel=kernel,
        rebase_angle=angle,
    )
    st.eta[:] = np.einsum("bi,ij,bjk->bk", q0, model.M[0], system.Phi)  # Phi^T M Phi = I
    st.set_law(law)
    return st


def _tip(st, t):
    return st.advance(t[-1], t)[:, :, list(st.probe_names).index("tip_v")]


def test_rebasing_keeps_the_state_and_its_acceleration():
    """At a deformed, moving state on a spinning hub (Coriolis, centrifugal and damping terms all
    present), q, q' and q'' = Phi (rho - c eta' - omega^2 eta) are the same before and after the rebase."""
    config, model = _arm()
    q0 = static_tip_deflection(config, model, 0.05 * config.beam.length)
    st = _released(config, model, q0, 0.01, ANGLE, law=make_law("constant", omega=2.0))
    rng = np.random.default_rng(7)
    st.deta[:] = 0.3 * rng.standard_normal(st.deta.shape) * np.abs(st.eta).max()

    def physical():
        s = st.system
        r, _ = st.rho(st._hub(st.t, "right"), st.eta, st.deta)
        acc = r - s.c * st.deta - s.omega**2 * st.eta
        return [np.einsum("bij,bj->bi", s.Phi, x) for x in (st.eta, st.deta, acc)]

    before = physical()
    st.rebase()
    assert st.rebasing.on.all()
    after = physical()
    for x, y in zip(before, after):
        assert np.abs(x - y).max() <= 1e-9 * np.abs(x).max()
    # the new modes are mass-normalised and diagonalise the tangent
    assert np.allclose(st.system.Phi[0].T @ model.M[0] @ st.system.Phi[0], np.eye(model.n), atol=1e-10)


@pytest.fixture(scope="module")
def five_percent():
    """The 5 % release: config, model, q0, output instants and the Radau history (rtol 1e-8)."""
    config, model = _arm()
    q0 = static_tip_deflection(config, model, 0.05 * config.beam.length)
    t = 0.02 * np.arange(1, 51)
    ref = radau(config, make_law("constant", omega=0.0), t[-1], t, q0=q0, rtol=1e-8)["tip_v"]
    return config, model, q0, t, ref


def test_rebased_step_converges_at_large_deflection(five_percent):
    """Against Radau over 1 s: small errors at 5 and 2.5 ms, falling at an observed order above 1.5."""
    config, model, q0, t, ref = five_percent
    err = {}
    for h in (0.005, 0.0025):
        st = _released(config, model, q0, h, ANGLE)
        tip = _tip(st, t)[:, 0]
        assert not st.failed.any() and st.rebasing.count > 0
        err[h] = np.abs(tip - ref).max() / np.abs(ref).max()
    assert err[0.0025] < 2e-3
    assert np.log2(err[0.005] / err[0.0025]) > 1.5


def test_rebased_step_keeps_the_undamped_energy():
    """Undamped free vibration from 5 % of L for 1 s at 5 ms steps: kinetic + strain energy constant
    to 5e-3, where the undeformed modes' step diverges."""
    config, model = _arm("damping.zeta=[0, 0]")
    q0 = static_tip_deflection(config, model, 0.05 * config.beam.length)
    K = stiffness(model, *simulate.springs(config, model))[0]
    drift = {}
    for angle in (ANGLE, None):
        st = _released(config, model, q0, 0.005, angle)

        def energy(st=st):
            q = st.eta @ st.system.Phi[0].T  # (mass-normalised modes: the kinetic energy is |eta'|^2 / 2)
            return 0.5 * (st.deta**2).sum() + 0.5 * q[0] @ K @ q[0] + nonlinear_energy(model, q)[0]

        E0 = energy()
        E = [E0]
        for k in range(1, 201):
            st.advance(0.005 * k)
            E.append(energy())
        drift[angle] = np.nanmax(np.abs(np.array(E) - E0)) / E0 if not st.failed.any() else np.inf
    assert drift[ANGLE] <= 5e-3
    assert drift[None] > 1.0


def test_a_sample_that_never_rebases_is_unchanged(five_percent):
    """In a batch with a 5 % sample that rebases, a 0.05 % sample (rotations below the angle) follows
    the history it has in a run without rebasing."""
    config, model, q0, t, _ = five_percent
    small = static_tip_deflection(config, model, 0.0005 * config.beam.length)
    batch = _released(config, model, np.stack([q0, small]), 0.01, ANGLE)
    tips = _tip(batch, t)
    alone = _tip(_released(config, model, small, 0.01, None), t)[:, 0]
    assert batch.rebasing.on.tolist() == [True, False]
    assert np.abs(tips[:, 1] - alone).max() <= 1e-12 * np.abs(alone).max()


@pytest.mark.skipif(not AVAILABLE, reason="numba is not importable")
def test_compiled_equals_numpy_with_rebasing(five_percent):
    """The compiled step (rho's N term and its Jacobian in the kernel) against the numpy one, rebasing
    every step (rtol 1e-11: the solves' tolerance is not what is compared)."""
    config, model, q0, t, _ = five_percent
    runs = [_released(config, model, q0, 0.01, 1e-6, kernel=k, rtol=1e-11) for k in ("numpy", "numba")]
    assert not runs[0].compiled and runs[1].compiled
    a, b = (_tip(st, t)[:, 0] for st in runs)
    assert runs[0].rebasing.count == runs[1].rebasing.count == round(t[-1] / 0.01)  # every step
    assert np.abs(a - b).max() <= 1e-9 * np.abs(a).max()


@pytest.mark.parametrize("value", [0.0, -0.01, 1.5, "often"])
def test_rebase_angle_is_checked(value):
    with pytest.raises(ConfigError, match="integrator.rebase_angle"):
        load_config(overrides=[f"integrator.rebase_angle={value}"])
