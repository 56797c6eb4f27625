"""The integrator's observed order of accuracy on a slender arm with Rayleigh damping."""

from __future__ import annotations

import dataclasses

import numpy as np

from rotbeam_env.laws import make_law


def test_second_order_on_a_slender_beam_with_rayleigh_damping():
    """The SlewFlexible arm (L/r ~ 700): the stiffness-proportional damping of the quasi-static axial
    modes acts on the foreshortening of the bending, with a lag c r'/omega^4 that a linear
    interpolation of rho gets only to first order (measured before the quadratic term: 2.6e-2,
    1.3e-2, 6.5e-3 at 20, 10, 5 ms against Radau). The observed order must be about 2."""
    import warnings

    from rotbeam_env.envs.config import load_env_config
    from rotbeam_env.simulate import simulate

    base = load_env_config("slew_flexible").plant
    law = make_law("eq39", psi0=np.array([0.3]), T0=np.array([1.5]))

    def run(h):
        c = dataclasses.replace(base, integrator=dataclasses.replace(base.integrator, dt=h, rtol=1e-10))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return simulate(c, law, 2.0, 0.02).tip_v[:, 0]

    ref = run(0.00125)
    err = [np.abs(run(h) - ref).max() / np.abs(ref).max() for h in (0.02, 0.01, 0.005)]
    orders = np.log2(np.array(err[:-1]) / np.array(err[1:]))
    assert err[0] < 1e-2 and np.all(orders > 1.6), (err, orders)
