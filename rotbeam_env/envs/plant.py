"""The controlled plant: B beams on kinematically driven hubs, advanced one zero-order-hold interval at a time.

The hub acceleration is held over each control interval, so psi and psi' stay continuous and
are advanced exactly here, while the beam (Eq. 28) is integrated by the batched exponential
Stepper with the `hold` law (its time origin reset to 0 every interval: Eq. 28 depends on time
only through the law). Samples are episodes: each has its own springs, clamping angle and, when
section or payload keys are random, its own section and tip payload (the model is then built per sample).
"""

from __future__ import annotations

import numpy as np

from rotbeam_env.config import Config, section_properties
from rotbeam_env.envs.config import EnvConfig
from rotbeam_env.fem import assembly, element
from rotbeam_env.fem.model import BeamModel
from rotbeam_env.laws import ConstantAcceleration
from rotbeam_env.simulate import DT_AUTO, model_from_config
from rotbeam_env.solver.arrays import matvec
from rotbeam_env.solver.stepper import Stepper, modal_system

#: Probe names, in the order of the Stepper's probe axis.
SIGNALS = ("tip_v", "tip_v_dot", "root_strain")


def _step(cfg: EnvConfig) -> float:
    """Integrator step [s]: the plant's (integrator.dt, or auto), shortened to divide the control interval."""
    h = DT_AUTO if cfg.plant.integrator.dt == "auto" else float(cfg.plant.integrator.dt)
    dt = cfg.control.dt
    return dt / np.ceil(dt / h - 1e-9)


def fibre_distance(config: Config) -> float:
    """Distance [m] of the root strain's fibre from the neutral axis: half the box width, or for a
    direct section (no geometry) the radius of gyration sqrt(EI / EA)."""
    if config.section.type == "box":
        return 0.5 * config.section.width
    sec = section_properties(config)
    return float(np.sqrt(sec.EI / sec.EA))


def root_strain_row(model: BeamModel, config: Config) -> np.ndarray:
    """Row (S, n) giving the bending strain at the root's outer fibre, c theta'(0) [-] (c: fibre_distance)."""
    c = fibre_distance(config)
    EI = model.constants.EI[:, 0]
    GAs = np.where(model.constants.GA[:, 0] > 0, model.constants.GA[:, 0], np.inf)
    beta = element.shear_parameter(EI, GAs, model.Le)
    sf = element.shape_functions(np.array([0.0]), beta, model.Le)
    row = np.zeros((model.S, model.n))
    g = assembly.element_dofs(model.n_elem)[0]
    for j in range(6):  # the six dofs of the root element
        hit = np.flatnonzero(model.free == g[j])
        if hit.size:
            row[:, hit[0]] += c * sf.dNt[:, 0, j]
    return row


class Plant:
    """B independent beams; `reset(idx, params)` replaces some, `advance(accel)` moves all one interval."""

    def __init__(self, cfg: EnvConfig, batch: int, params: dict[str, np.ndarray]):
        self.cfg, self.B = cfg, int(batch)
        self.nominal = model_from_config(cfg.plant)
        self.per_sample = bool(cfg.model_keys)
        self.h = _step(cfg)
        model = self._models(params) if self.per_sample else self.nominal
        self.model = model
        row = root_strain_row(model, cfg.plant)
        tip = np.zeros(model.n)
        tip[model.tip_v] = 1.0
        probes = {
            "tip_v": (tip, "disp"),
            "tip_v_dot": (tip, "vel"),
            "root_strain": (row if self.per_sample else row[0], "disp"),
        }
        zero = np.zeros(self.B)
        self.stepper = Stepper(
            model=model,
            system=self._system(model, params),
            law=self.hold(zero, zero, zero),
            h=self.h,
            rtol=cfg.plant.integrator.rtol,
            max_fixed_point=cfg.plant.integrator.max_iter,
            probes=probes,
            rebase_angle=cfg.plant.integrator.rebase,
        )
        self.psi = np.zeros(self.B)  # hub angle [rad]
        self.omega = np.zeros(self.B)  # hub rate [rad/s]
        self.accel = np.zeros(self.B)  # held hub acceleration [rad/s^2]
        #: The recording instants of an interval from its start [s], (m,)
        self.offsets = cfg.control.record_dt * np.arange(1, cfg.control.substeps + 1)

    # -- construction per sample --------------------------------------------------------------
    def _models(self, params: dict[str, np.ndarray]) -> BeamModel:
        """Model with one section and payload per sample (the random section and payload keys applied)."""
        # all samples' sections at once (section.box_section broadcasts over the batch; one config
        # and one section per sample took 0.36 ms each, 23 of a 64-env reset's 58 ms)
        sections = section_properties(self.cfg.plant, {k: params[k] for k in self.cfg.section_keys})
        p = self.cfg.plant
        return model_from_config(
            p,
            sections,
            payload_mass=params.get("payload.mass", p.payload.mass),
            payload_inertia=params.get("payload.inertia", p.payload.inertia),
        )

    def _system(self, model: BeamModel, params: dict[str, np.ndarray]):
        return modal_system(
            model,
            params["hub.k_v"],
            params["hub.k_theta"],
            params["beam.clamp_angle"],
            tuple(self.cfg.plant.damping.zeta),
        )

    @staticmethod
    def hold(psi, omega, accel):
        """The zero-order-hold law of one interval from psi, psi' with psi'' = accel, each (B,)."""
        # parameters are finite (B,) arrays by construction: skip the law's validation (hot path)
        return ConstantAcceleration.trusted(psi0=psi, omega0=omega, accel=accel, t0=np.zeros_like(psi))

    def reset(self, idx, params: dict[str, np.ndarray]) -> None:
        """Samples idx start again at rest with the plants of `params` (each (len(idx),))."""
        idx = np.asarray(idx, int)
        if idx.size == 0:
            return
        model = self._models(params) if self.per_sample else self.nominal
        st = self.stepper
        st.reset_samples(idx, self._system(model, params), model if self.per_sample else None)
        if self.per_sample:
            row = root_strain_row(model, self.cfg.plant)
            st.probes["root_strain"][0][idx] = row
            st.refresh_probes(idx)
        self.psi[idx] = self.omega[idx] = self.accel[idx] = 0.0

    # -- one control interval -------------------------------------------------------------------
    def advance(self, accel: np.ndarray) -> np.ndarray:
        """Hold hub accelerations `accel` (B,) [rad/s^2] over one interval; probes at the recording
        instants of the interval, (m, B, 3) for SIGNALS (the last row is the interval's end)."""
        st = self.stepper
        st.t = 0.0
        self.accel = np.asarray(accel, float).copy()
        # psi' is continuous across the interval boundary, only psi'' jumps
        st.set_law(self.hold(np.zeros(self.B), self.omega.copy(), self.accel), continuous=True)
        out = st.advance(self.cfg.control.dt, self.offsets)
        dt = self.cfg.control.dt
        self.psi = self.psi + self.omega * dt + 0.5 * self.accel * dt**2
        self.omega = self.omega + self.accel * dt
        return out

    def probe_now(self) -> np.ndarray:
        """SIGNALS of the current state, (B, 3)."""
        return self.stepper.probe_now()

    def impulse(self, idx, J: np.ndarray) -> None:
        """A lateral tip impulse J [N s] on samples idx: q' jumps by M^-1 e_tip J, so eta' by Phi^T e_tip J."""
        idx = np.asarray(idx, int)
        st = self.stepper
        tip = self.model.tip_v
        st.deta[idx] = st.deta[idx] + st.system.Phi[idx, tip, :] * np.asarray(J, float)[:, None]
        st.invalidate_jacobians(idx)

    def q(self) -> np.ndarray:
        """Free dofs (B, n) [m, rad] of the current state."""
        return matvec(self.stepper.system.Phi, self.stepper.eta)

    @property
    def failed(self) -> np.ndarray:
        return self.stepper.failed

    @property
    def omega1(self) -> np.ndarray:
        """First non-rotating bending frequency of each sample [rad/s], (B,)."""
        return self.stepper.system.omega[:, 0]
