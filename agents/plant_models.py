"""Reduced modal models of an environment's plants, one per episode (the MPC oracle's models).

agents.lqr.reduced_model builds the NOMINAL plant's model (the means of the random parameters).
Here the same model is built for given episode parameters (those a reset drew, or gave through
reset(options={"params": ...})) by the environment's own Plant, so that every parameter the
environment randomises (springs, clamping angle, section constants, a tip payload) is taken
into account, with the modes, the tangential load and the root-strain row the integrator uses.

Modal truncation and the root strain. Of the m modes only the first k are kept. A held hub
acceleration u sets each left-out mode oscillating about its quasi-static deflection
eta_i = -fT_i u / omega_i^2 (SlewFlexible-v1: omega_3 = 231 rad/s, damping 2.4 %, faster modes more
damped), so their mean root strain is the static correction of the mode-acceleration method,

    D = -sum_{i > k} strain_i fT_i / omega_i^2     [-/(rad/s^2)],

a feedthrough of u into the strain (SlewFlexible-v1: D = -2.6e-7 against -3.8e-5 per rad/s^2 for
all modes: the 2-mode model alone misses 0.7 % of the quasi-static strain).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from rotbeam_env.envs.config import EnvConfig

from .lqr import ReducedModel, continuous_matrices, zoh


def modal_model(omega, c, fT, Phi, row, tip: int, n_modes: int, dt: float) -> tuple[ReducedModel, float]:
    """(ReducedModel, D) of one plant from its modal data (all m modes: omega, c, fT (m,), Phi (n, m)),
    its root-strain row (n,) and tip dof: the first n_modes modes kept, ZOH over dt [s]; D [-/(rad/s^2)]
    the quasi-static root strain per unit hub acceleration of the modes left out (module docstring)."""
    omega, c, fT = (np.asarray(v, float) for v in (omega, c, fT))
    k = int(n_modes)
    if not 1 <= k <= omega.size:
        raise ValueError(f"n_modes = {n_modes} is not admissible: must be in [1, {omega.size}]")
    strain = np.asarray(row, float) @ Phi
    F, G = continuous_matrices(omega[:k], c[:k], fT[:k])
    A, B = zoh(F, G, dt)
    rm = ReducedModel(
        omega=omega[:k].copy(),
        c=c[:k].copy(),
        fT=fT[:k].copy(),
        tip=Phi[tip, :k].copy(),
        strain=strain[:k].copy(),
        dt=dt,
        F=F,
        G=G,
        A=A,
        B=B,
    )
    return rm, float(-np.sum(strain[k:] * fT[k:] / omega[k:] ** 2))


def episode_models(config: EnvConfig, params: Mapping, n_modes: int = 2) -> list[tuple[ReducedModel, float]]:
    """modal_model of each episode of `params` ({parameter: number or (B,) array}, the keys of
    rotbeam_env.envs.randomize.parameter_names; missing ones at their mean), built by the environment's
    own Plant, so that every plant parameter the environment randomises is taken into account."""
    from rotbeam_env.envs import randomize
    from rotbeam_env.envs.plant import Plant
    from rotbeam_env.simulate import model_from_config

    if not isinstance(params, Mapping):
        raise TypeError(f"plant must be a mapping of parameter -> value, got {type(params).__name__}")
    sizes = {int(np.size(v)) for v in params.values()} - {1}
    if len(sizes) > 1:
        raise ValueError(
            f"plant parameters have lengths {sorted(sizes)}: give numbers or arrays of one length "
            "(one entry per environment of the batch)"
        )
    n = sizes.pop() if sizes else 1
    p = randomize.check_params(
        config,
        model_from_config(config.plant).k_auto,
        {k: np.reshape(v, (n,)) if np.size(v) == n else v for k, v in params.items()},
        n,
    )
    plant = Plant(config, n, p)
    s = plant.stepper.system
    row = np.broadcast_to(plant.stepper.probes["root_strain"][0], (n, plant.model.n))
    return [
        modal_model(s.omega[b], s.c[b], s.fT[b], s.Phi[b], row[b], plant.model.tip_v, n_modes, config.control.dt)
        for b in range(n)
    ]
