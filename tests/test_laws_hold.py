"""The zero-order-hold law (`hold`) of the environments' control intervals: its polynomial, and Eq. 38 chained
from three hold intervals in the integrator (the hub laws' formulas: test_laws.py)."""

import numpy as np

from rotbeam_env.laws import make_law


def test_hold_law_is_the_constant_acceleration_polynomial():
    law = make_law("hold", psi0=[0.5, -1.0], omega0=[2.0, 0.0], accel=[-3.0, 4.0], t0=[1.0, 2.0])
    t = np.array([1.5, 2.25])
    psi, w, a = law.evaluate(t)
    tau = t - np.array([1.0, 2.0])
    np.testing.assert_allclose(psi, [0.5 + 2.0 * tau[0] - 1.5 * tau[0] ** 2, -1.0 + 2.0 * tau[1] ** 2])
    np.testing.assert_allclose(w, [2.0 - 3.0 * tau[0], 4.0 * tau[1]])
    np.testing.assert_allclose(a, [-3.0, 4.0])
    assert law.breakpoints().shape == (2, 0)


def test_chained_hold_intervals_reproduce_eq38_in_the_integrator():
    """Eq. 38 as three zero-order-hold intervals (set_law(continuous=True) at t = 2, 4) equals the eq38 law run directly."""
    from rotbeam_env.config import load_config
    from rotbeam_env.simulate import model_from_config, probes, springs, step_size
    from rotbeam_env.solver.stepper import Stepper, modal_system

    cfg = load_config(overrides=["beam.elements=6"])
    model = model_from_config(cfg)
    kv, kt = springs(cfg, model)
    sysm = modal_system(model, kv, kt, cfg.beam.clamp_angle, cfg.damping.zeta)
    h = step_size(cfg, 1e-3)
    ref = Stepper(model=model, system=sysm, law=make_law("eq38", A=5.0), h=h, probes=probes(model))
    out_ref = ref.advance(5.0, np.arange(1, 5001) * 1e-3)
    st = Stepper(
        model=model,
        system=sysm,
        law=make_law("hold", psi0=0.0, omega0=0.0, accel=5.0, t0=0.0),
        h=h,
        probes=probes(model),
    )
    parts = [st.advance(2.0, np.arange(1, 2001) * 1e-3)]
    st.set_law(make_law("hold", psi0=10.0, omega0=10.0, accel=-5.0, t0=2.0), continuous=True)
    parts.append(st.advance(4.0, np.arange(2001, 4001) * 1e-3))
    st.set_law(make_law("hold", psi0=20.0, omega0=0.0, accel=0.0, t0=4.0), continuous=True)
    parts.append(st.advance(5.0, np.arange(4001, 5001) * 1e-3))
    out = np.concatenate(parts)
    v, v_ref = out[:, 0, 0], out_ref[:, 0, 0]
    assert np.abs(v - v_ref).max() <= 1e-9 * np.abs(v_ref).max()
