"""Accuracy of the exponential modal integrator at large deflection, against scipy Radau.

The slender arm of SlewPayload-v0 (3.5 m AS4/3501 box, 6 elements, co-rotational energy, no payload,
Rayleigh damping of the config) is released from rest at a static tip deflection (a dead transverse
tip load, solved by Newton under displacement control, so that every mode starts in equilibrium) and
vibrates for 4 s with the hub at rest. Prints a Markdown table of max |tip_v - ref| / max |ref| for
several tip deflections (per cent of L) and steps, against Radau (rtol 1e-8), in the undeformed modes
and with the modes rebased on the deformed state's tangent (`integrator.rebase_angle`); "fails"
where the end-of-step solve fails. Then the same for the env's hardest slew: 2 rad in 1.2 times the
minimum time with a 0.4 kg payload, at the steps of 10 ms and more. docs/integrator.md quotes both.

    ROTBEAM_KERNEL=numpy python benchmarks/large_deflection.py [--deflections 1 2 3.5 5 7.5 10]
        [--steps 2 5 10 20] [--rebase-angle 0.005]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import yaml

from rotbeam_env import simulate
from rotbeam_env.config import load_config
from rotbeam_env.envs.config import ENV_CONFIG_DIR, load_env_config
from rotbeam_env.fem.modal import modal_system
from rotbeam_env.laws import make_law
from rotbeam_env.reference import radau, static_tip_deflection
from rotbeam_env.solver.stepper import Stepper

#: The plant overrides of configs/envs/slew_payload.yaml but the integrator's and the payload's
PLANT = [
    k
    for k in yaml.safe_load((ENV_CONFIG_DIR / "slew_payload.yaml").read_text(encoding="utf-8"))["plant"]["set"]
    if not k.startswith(("integrator.", "payload."))
]
#: Its arm without a payload, the end-of-step solve to 1e-6
ARM = PLANT + ["integrator.rtol=1.0e-6"]
T_END, DT_OUT = 4.0, 0.02


def release(config, q0: np.ndarray, h: float, t: np.ndarray, rebase_angle=None) -> tuple[np.ndarray, bool]:
    """tip_v (K,) [m] of the free vibration from rest at q0 (n,) with step h [s] (numpy path), its modes
    rebased past `rebase_angle` [rad] (None: never); and whether it failed."""
    model = simulate.model_from_config(config)
    system = modal_system(model, *simulate.springs(config, model), config.beam.clamp_angle, tuple(config.damping.zeta))
    law = make_law("constant", omega=0.0)
    st = Stepper(
        model=model,
        system=system,
        law=law,
        h=h,
        probes=simulate.probes(model),
        kernel="numpy",
        rebase_angle=rebase_angle,
    )
    st.eta[:] = (q0 @ model.M[0]) @ system.Phi[0]  # Phi^T M Phi = I
    st.deta[:] = 0.0
    st.set_law(law)
    tip = st.advance(t[-1], t)[:, 0, list(st.probe_names).index("tip_v")]
    return tip, bool(st.failed.any())


def slew_table(angles, steps, payload: float = 0.4, psi0: float = 2.0, ratio: float = 1.2) -> None:
    """The bang-bang slew of SlewPayload's hardest corner: payload `payload` [kg] (J_p = m_p k^2, k the
    env's payload_gyration), `psi0` [rad] in `ratio` times the minimum time at the env's acceleration
    limit, 2 s of settling after; max |tip_v - ref| / max |ref| against Radau (rtol 1e-8), at the env's
    end-of-step tolerance (1e-4)."""
    env = load_env_config("slew_payload")
    T = ratio * 2.0 * np.sqrt(psi0 / env.control.max_accel)
    law = make_law("bangbang", psi0=psi0, T=T)
    k = env.payload_gyration
    base = PLANT + [f"payload.mass={payload}", f"payload.inertia={payload * k**2}", "integrator.rtol=1e-4"]
    t_end, dt = T + 2.0, 0.01
    t = dt * np.arange(1, round(t_end / dt) + 1)
    ref = radau(load_config(overrides=base), law, t_end, t, rtol=1e-8)["tip_v"]
    print(
        f"\nBang-bang slew of {psi0:g} rad in {T:.2f} s with a {payload:g} kg payload: "
        f"peak tip deflection {100 * np.abs(ref).max() / 3.5:.1f} % of L\n"
    )
    print("| modes | " + " | ".join(f"{h:g} ms" for h in steps) + " |")
    print("|---|" + "---|" * len(steps))
    for angle in [None, *angles]:
        cells = []
        for h in steps:
            extra = [f"integrator.dt={h / 1e3}"] + ([] if angle is None else [f"integrator.rebase_angle={angle}"])
            run = simulate.simulate(load_config(overrides=base + extra), law, t_end, dt)
            tip = run.tip_v[1:, 0]
            fine = not run.failed[0]
            cells.append(f"{np.max(np.abs(tip - ref)) / np.max(np.abs(ref)):.1e}" if fine else "fails")
        label = "undeformed" if angle is None else f"rebased past {angle:g} rad"
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--deflections", type=float, nargs="+", default=[1.0, 2.0, 3.5, 5.0, 7.5, 10.0], help="tip deflections [% of L]"
    )
    ap.add_argument("--steps", type=float, nargs="+", default=[2.0, 5.0, 10.0, 20.0], help="integrator steps [ms]")
    ap.add_argument(
        "--rebase-angle",
        type=float,
        nargs="+",
        default=[0.02, 0.005],
        help="integrator.rebase_angle values [rad] to tabulate beside the undeformed modes",
    )
    args = ap.parse_args(argv)
    config = load_config(overrides=ARM)
    model = simulate.model_from_config(config)
    t = DT_OUT * np.arange(1, round(T_END / DT_OUT) + 1)
    bases = [None, *args.rebase_angle]
    print("| tip deflection / L | modes | " + " | ".join(f"{h:g} ms" for h in args.steps) + " |")
    print("|---|---|" + "---|" * len(args.steps))
    walls = []
    for pct in args.deflections:
        q0 = static_tip_deflection(config, model, pct / 100.0 * config.beam.length)
        t0 = time.perf_counter()
        ref = radau(config, make_law("constant", omega=0.0), T_END, t, q0=q0, rtol=1e-8)["tip_v"]
        walls.append(time.perf_counter() - t0)
        for angle in bases:
            cells = []
            for h in args.steps:
                tip, failed = release(config, q0, h / 1e3, t, angle)
                cells.append("fails" if failed else f"{np.max(np.abs(tip - ref)) / np.max(np.abs(ref)):.1e}")
            label = "undeformed" if angle is None else f"rebased past {angle:g} rad"
            print(f"| {pct:g} % | {label} | " + " | ".join(cells) + " |", flush=True)
    print("\nRadau (rtol 1e-8) wall time per deflection: " + ", ".join(f"{w:.1f} s" for w in walls))
    slew_table(args.rebase_angle, [h for h in args.steps if h >= 10.0])


if __name__ == "__main__":
    main()
