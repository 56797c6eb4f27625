"""One call from a config and a hub law to tip histories: build, integrate, report validity.

Batch: k_v, k_theta, alpha (B,) and a law of batch size B; scalars broadcast.
"""

from __future__ import annotations

import sys
import time
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from threadpoolctl import threadpool_limits

from rotbeam_env.config import Config, section_properties
from rotbeam_env.fem.model import BeamModel, build_model
from rotbeam_env.laws import make_law
from rotbeam_env.solver import backend
from rotbeam_env.solver.stepper import Stepper, modal_system

#: Largest section rotation / slope [rad] inside the validated range. Near 1 % tip deflection
#: the moderate-rotation kinematics agree with a geometrically exact code (docs/model.md); a
#: cantilever under distributed inertial load then has a tip slope of about 4/3 of that.
VALID_SLOPE = 0.015

#: The co-rotational model's range (its local element is the small-strain linear one): the largest
#: axial strain [-] and end rotation relative to an element's chord [rad] (docs/large_motion.md).
VALID_STRAIN, VALID_LOCAL_ROTATION = 0.01, 0.3

#: Largest integrator step [s] chosen by `integrator.dt: auto`. benchmarks/convergence.py: with
#: the re-linearised low modes, 2e-5 of the peak on the Eq. 38 case against Radau (rtol 1e-8);
#: 20 ms is as accurate there but let Newton fail on the coarse (6-element) Kane spin-up.
DT_AUTO = 1e-2


class ValidityWarning(UserWarning):
    """The motion left the range where the moderate-rotation model is accurate."""


def model_from_config(config: Config, sections=None, payload_mass=None, payload_inertia=None) -> BeamModel:
    """The assembled model of a config (`sections`: override with S section properties; `payload_mass`
    [kg], `payload_inertia` [kg m^2]: override config.payload, a number or one per sample)."""
    hub = config.hub
    rigid = hub.k_v == "rigid" or hub.k_theta == "rigid"
    if rigid and not (hub.k_v == "rigid" and hub.k_theta == "rigid"):
        from rotbeam_env.config import ConfigError

        raise ConfigError(
            "hub.k_v and hub.k_theta must both be 'rigid' or neither (a rigid hub removes v(0) and theta(0))"
        )
    return build_model(
        sections=section_properties(config) if sections is None else sections,
        length=config.beam.length,
        hub_radius=config.beam.hub_radius,
        n_elem=config.beam.elements,
        rigid_hub=rigid,
        nonlinear=config.model.nonlinear,
        strain=config.model.strain,
        membrane=config.model.membrane,
        payload_mass=config.payload.mass if payload_mass is None else payload_mass,
        payload_inertia=config.payload.inertia if payload_inertia is None else payload_inertia,
    )


def springs(config: Config, model: BeamModel) -> tuple[float, float]:
    """Mean hub springs k_v [N/m], k_theta [N m/rad] (`auto`: 10^2 max K_ii, docs/model.md)."""
    pick = lambda v: 0.0 if v == "rigid" else (model.k_auto if v == "auto" else float(v))  # noqa: E731
    return pick(config.hub.k_v), pick(config.hub.k_theta)


def step_size(config: Config, dt_out: float) -> float:
    """Integrator step commensurate with the output interval, so dense outputs reuse propagators."""
    h = DT_AUTO if config.integrator.dt == "auto" else float(config.integrator.dt)
    if dt_out <= h:
        return dt_out * np.floor(h / dt_out + 1e-9)
    return dt_out / np.ceil(dt_out / h - 1e-9)


def probes(model: BeamModel) -> dict:
    """The measured signals: tip displacements (beam frame) and tip lateral velocity."""

    def row(i):
        r = np.zeros(model.n)
        r[i] = 1.0
        return r

    return {
        "tip_v": (row(model.tip_v), "disp"),
        "tip_u": (row(model.tip_u), "disp"),
        "tip_v_dot": (row(model.tip_v), "vel"),
    }


@dataclass
class Simulation:
    """Histories at the output instants (K,) for B samples: arrays (K, B); per-sample scalars (B,)."""

    t: np.ndarray
    tip_v: np.ndarray
    tip_u: np.ndarray
    tip_v_dot: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    psi_ddot: np.ndarray
    failed: np.ndarray
    diverged: np.ndarray
    t_fail: np.ndarray
    max_slope: np.ndarray
    max_rotation: np.ndarray
    q_norm2_integral: np.ndarray
    wall_s: float
    steps: int
    dt: float
    meta: dict = field(default_factory=dict)
    max_strain: np.ndarray | None = None  # (B,) the co-rotational model's largest element strain [-]
    max_local_rotation: np.ndarray | None = None  # (B,) and chord-relative rotation [rad]
    strain: str = "full"  # model.strain

    @property
    def valid(self) -> np.ndarray:
        """Samples that stayed inside the validated range and did not fail, (B,): the moderate-rotation
        range of slope and rotation (VALID_SLOPE), or for the co-rotational model its small-strain
        range (VALID_STRAIN, VALID_LOCAL_ROTATION)."""
        if self.strain == "corotational":
            inside = (self.max_strain <= VALID_STRAIN) & (self.max_local_rotation <= VALID_LOCAL_ROTATION)
        else:
            inside = (self.max_slope <= VALID_SLOPE) & (self.max_rotation <= VALID_SLOPE)
        return ~self.failed & inside

    def summary(self) -> dict:
        v = self.tip_v[:, ~self.failed] if (~self.failed).any() else self.tip_v
        return {
            "tip_v_min": float(np.nanmin(v)) if v.size else float("nan"),
            "tip_v_max": float(np.nanmax(v)) if v.size else float("nan"),
            "wall_s": self.wall_s,
            "steps": self.steps,
            "dt": self.dt,
            "samples": int(self.failed.size),
            "failed": int(self.failed.sum()),
            "max_slope": float(self.max_slope.max()),
            "max_rotation": float(self.max_rotation.max()),
            **(
                {"max_strain": float(self.max_strain.max()), "max_local_rotation": float(self.max_local_rotation.max())}
                if self.strain == "corotational"
                else {}
            ),
            "valid": bool(self.valid.all()),
        }


def _load_kernels(config: Config, model: BeamModel, k_v, k_theta, alpha) -> float:
    """Load (on a first run: compile) the compiled step before the timed integration, by one step
    of one sample at rest; the wall time it took [s] (0 when already loaded in this process).
    The load is a one-time cost of the process, not integration time (`Simulation.wall_s`)."""
    if not backend.compiled_enabled() or backend.compiled_loaded():
        return 0.0
    t0 = time.perf_counter()
    system = modal_system(model, k_v, k_theta, alpha, tuple(config.damping.zeta))
    h = step_size(config, 1e-3)
    stepper = Stepper(model=model, system=system, law=make_law("constant", omega=0.0), h=h, probes=probes(model))
    stepper.advance(h, [h])
    return time.perf_counter() - t0


def simulate(
    config: Config,
    law,
    t_end: float,
    dt_out: float = 1e-3,
    *,
    k_v=None,
    k_theta=None,
    alpha=None,
    sections=None,
    progress: bool | None = None,
    model: BeamModel | None = None,
    workers: int | None = None,
) -> Simulation:
    """Integrate Eq. 28 from rest for B = law.batch_size samples over [0, t_end] [s].

    k_v, k_theta [N/m, N m/rad] and alpha [rad] default to the config's means; each may be (B,).
    Outputs every dt_out [s] (t = 0 included) from the integrator's dense output. `workers`
    threads share a large batch (default: for B >= 64 the solver's thread count, ROTBEAM_THREADS
    or the cores this process may use; else 1); results do not depend on it.
    """
    if not (np.isfinite(t_end) and t_end > 0):
        raise ValueError(f"t_end = {t_end} is not admissible: must be a finite number > 0")
    if not (np.isfinite(dt_out) and 0 < dt_out <= t_end):
        raise ValueError(f"dt_out = {dt_out} is not admissible: must be a finite number in (0, t_end = {t_end}]")
    model = model or model_from_config(config, sections)
    kv0, kt0 = springs(config, model)
    B = law.batch_size
    k_v = np.broadcast_to(np.asarray(kv0 if k_v is None else k_v, float), (B,))
    k_theta = np.broadcast_to(np.asarray(kt0 if k_theta is None else k_theta, float), (B,))
    alpha = np.broadcast_to(np.asarray(config.beam.clamp_angle if alpha is None else alpha, float), (B,))
    for name, val in (("k_v", k_v), ("k_theta", k_theta)):
        if not model.rigid_hub and not (np.all(np.isfinite(val)) and np.all(val > 0)):
            raise ValueError(
                f"hub.{name} = {val[~(np.isfinite(val) & (val > 0))][0]} is not admissible: must be a finite number > 0"
            )
    h = step_size(config, dt_out)
    t_out = dt_out * np.arange(int(np.floor(t_end / dt_out + 1e-9)) + 1)
    n_steps = int(np.ceil(t_end / h - 1e-6))
    if progress is None:
        progress = sys.stderr.isatty() and n_steps * B > 20000
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_steps * B, unit="sample-step", desc="simulate", leave=False, unit_scale=True)
    load_s = _load_kernels(config, model, k_v[0], k_theta[0], alpha[0])
    start = time.perf_counter()

    def run(idx: np.ndarray):
        part = model.take(idx)  # (a per-sample model: the chunk's samples)
        system = modal_system(part, k_v[idx], k_theta[idx], alpha[idx], tuple(config.damping.zeta))
        stepper = Stepper(
            model=part,
            system=system,
            law=law.take(idx),
            h=h,
            rtol=config.integrator.rtol,
            max_fixed_point=config.integrator.max_iter,
            probes=probes(model),
            rebase_angle=config.integrator.rebase,
        )
        first = stepper.probe_now()
        out = stepper.advance(t_end, t_out[1:], callback=(lambda s: bar.update(idx.size)) if bar else None)
        return np.concatenate([first[None], out], axis=0), stepper

    # Samples are independent: a large batch runs as chunks on threads (numpy releases the
    # GIL in its kernels), one per core, each chunk a batch of its own.
    if workers is None:
        workers = backend.threads() if B >= 64 else 1
    chunks = np.array_split(np.arange(B), max(1, min(workers, B)))
    # The matrices are small (n ~ 60): BLAS threads only contend with each other and with
    # the chunk threads (measured: a batched eigh 100x slower on a busy 2-core machine).
    with threadpool_limits(limits=1, user_api="blas"):
        if len(chunks) > 1:
            with ThreadPoolExecutor(len(chunks)) as pool:
                parts = list(pool.map(run, chunks))
        else:
            parts = [run(chunks[0])]
    if bar:
        bar.close()
    wall = time.perf_counter() - start
    out = np.concatenate([p[0] for p in parts], axis=1)  # (K, B, n_p)
    steppers = [p[1] for p in parts]
    cat = lambda f: np.concatenate([f(s) for s in steppers])  # noqa: E731
    failed, diverged, t_fail = cat(lambda s: s.failed), cat(lambda s: s.diverged), cat(lambda s: s.t_fail)
    out[t_out[:, None] > t_fail[None, :]] = np.nan  # a failed sample's state is frozen: no output
    psi, psi_dot, psi_ddot = law.evaluate(t_out[:, None], side="right")
    stat = lambda name: np.concatenate([getattr(s.stats, name) for s in steppers])  # noqa: E731
    total = lambda name: int(sum(getattr(s.stats, name) for s in steppers))  # noqa: E731
    sim = Simulation(
        t=t_out,
        tip_v=out[..., 0],
        tip_u=out[..., 1],
        tip_v_dot=out[..., 2],
        psi=np.asarray(psi),
        psi_dot=np.asarray(psi_dot),
        psi_ddot=np.asarray(psi_ddot),
        failed=failed,
        diverged=diverged,
        t_fail=t_fail,
        max_slope=stat("max_slope"),
        max_rotation=stat("max_rotation"),
        q_norm2_integral=stat("q_norm2_integral"),
        max_strain=stat("max_strain"),
        max_local_rotation=stat("max_local_rotation"),
        strain=model.strain if model.nonlinear else "linear",
        wall_s=wall,
        steps=steppers[0].stats.steps,
        dt=h,
        meta={
            "substeps": total("substeps"),
            "evaluations": total("evaluations"),
            "kernel_load_s": load_s,
            "newton_sample_steps": total("newton_samples"),
            "jacobians": total("jacobians"),
            "retried_sample_steps": total("retries"),
            "valid_slope_limit": VALID_SLOPE,
            "workers": len(chunks),
        },
    )
    if not sim.valid[~sim.failed].all() and sim.strain == "corotational":
        warnings.warn(
            f"largest element strain {sim.max_strain.max():.3g} / chord-relative rotation "
            f"{sim.max_local_rotation.max():.3g} rad exceeds the co-rotational model's small-strain range "
            f"({VALID_STRAIN}, {VALID_LOCAL_ROTATION} rad; docs/large_motion.md)",
            ValidityWarning,
            stacklevel=2,
        )
    elif not sim.valid[~sim.failed].all():
        warnings.warn(
            f"largest slope {sim.max_slope.max():.3g} rad / rotation {sim.max_rotation.max():.3g} rad exceeds the "
            f"validated range ({VALID_SLOPE} rad, about 1 % tip deflection): the moderate-rotation model is too "
            "stiff there (docs/model.md)",
            ValidityWarning,
            stacklevel=2,
        )
    return sim
