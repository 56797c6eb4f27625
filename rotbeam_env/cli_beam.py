"""The beam commands of `rotbeam`: modes (natural frequencies at a hub speed), simulate (a transient
under a hub law) and campbell (frequencies against hub speed), with their parsers.

Each takes an optional beam CONFIG file and --set KEY=VALUE ... overrides (rotbeam_env.cli_args);
rotbeam_env.cli assembles them with the study commands (rotbeam_env.cli_studies) and evaluate
(rotbeam_env.cli_evaluate).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from rotbeam_env.atomic import atomic_write
from rotbeam_env.cli_args import UsageError, beam_arguments, beam_config, law_params
from rotbeam_env.config import load_config

__all__ = ["DEFAULT_LAW_PARAMS", "add_parsers", "cmd_campbell", "cmd_modes", "cmd_simulate"]


DEFAULT_LAW_PARAMS = {
    "eq38": {"A": 5.0},
    "eq39": {"psi0": 2.0, "T0": 2.0},
    "cycloidal": {"psi0": 2.0, "T0": 2.0},
    "bangbang": {"psi0": 2.0, "T": 2.0},
    "spinup": {"omega_s": 6.0, "t_s": 15.0},
    "constant": {"omega": 1.0},
}


def cmd_modes(args) -> int:
    from rotbeam_env.fem.modal import rotating_frequencies
    from rotbeam_env.simulate import model_from_config, springs

    cfg = load_config(*beam_config(args))
    if args.count < 1:
        raise UsageError(f"--count = {args.count} is not admissible: must be an integer >= 1")
    if not np.isfinite(args.omega):
        raise UsageError(f"--omega = {args.omega} is not admissible: must be a finite number")
    model = model_from_config(cfg)
    kv, kt = springs(cfg, model)
    count = min(args.count, model.n)
    spec = rotating_frequencies(
        model, args.omega, kv, kt, cfg.beam.clamp_angle, count=count, gyroscopic=args.gyroscopic
    )
    f, kinds = spec.frequencies_hz[0], spec.kinds[0]
    if args.json:
        print(
            json.dumps(
                {
                    "omega_rad_s": args.omega,
                    "gyroscopic": args.gyroscopic,
                    "frequencies_hz": [float(x) for x in f],
                    "kinds": [str(k) for k in kinds],
                }
            )
        )
    else:
        print(f"modes at hub speed {args.omega:g} rad/s{' (gyroscopic)' if args.gyroscopic else ''}:")
        for i, (x, k) in enumerate(zip(f, kinds), 1):
            print(f"  {i:3d}  {x:12.4f} Hz  {k}")
    return 0


def cmd_simulate(args) -> int:
    from rotbeam_env.laws import LAWS, make_law
    from rotbeam_env.simulate import ValidityWarning, simulate

    cfg = load_config(*beam_config(args))
    if args.law not in LAWS:
        raise UsageError(f"--law {args.law!r} is unknown; known laws: {', '.join(sorted(LAWS))}")
    params = {**DEFAULT_LAW_PARAMS.get(args.law, {}), **law_params(args.law_param)}
    if args.law == "eq39" and args.variant:
        params["variant"] = args.variant
    law = make_law(args.law, **params)
    if not (np.isfinite(args.t_end) and args.t_end > 0):
        raise UsageError(f"--t-end = {args.t_end} is not admissible: must be a finite number > 0")
    if not (np.isfinite(args.dt_out) and 0 < args.dt_out <= args.t_end):
        raise UsageError(f"--dt-out = {args.dt_out} is not admissible: must be in (0, t-end]")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ValidityWarning)
        sim = simulate(cfg, law, args.t_end, args.dt_out, progress=None)
    for w in caught:
        print(f"rotbeam: warning: {w.message}", file=sys.stderr)
    summary = sim.summary()
    summary.update(
        {
            "law": args.law,
            "law_params": {k: v for k, v in params.items()},
            "t_end": args.t_end,
            "dt_out": args.dt_out,
            "failed_at": [float(x) for x in sim.t_fail[np.isfinite(sim.t_fail)]],
        }
    )
    if args.out:
        out = Path(args.out)
        meta = json.dumps({"config": cfg.to_dict(), **summary}, default=float)
        atomic_write(
            out,
            lambda f: np.savez(
                f,
                t=sim.t,
                tip_v=sim.tip_v[:, 0],
                tip_u=sim.tip_u[:, 0],
                psi=sim.psi[:, 0],
                psi_dot=sim.psi_dot[:, 0],
                psi_ddot=sim.psi_ddot[:, 0],
                meta=np.array(meta),
            ),
        )
    if args.plot:
        from rotbeam_env.plots import tip_history

        atomic_write(
            args.plot, lambda f: tip_history(sim, title=f"{args.law} {params}").savefig(f, dpi=120, format="png")
        )
    if args.json:
        print(json.dumps(summary, default=float))
    else:
        print(
            f"simulated {args.t_end:g} s of law {args.law} in {sim.wall_s:.3f} s ({summary['steps']} steps of {sim.dt * 1e3:g} ms)"
        )
        print(
            f"tip_v in [{summary['tip_v_min']:.6e}, {summary['tip_v_max']:.6e}] m; largest slope {summary['max_slope']:.3g} rad"
        )
        for name in ("out", "plot"):
            if getattr(args, name):
                print(f"wrote {getattr(args, name)}")
    return 1 if summary["failed"] else 0


def cmd_campbell(args) -> int:
    from rotbeam_env.fem.modal import rotating_frequencies
    from rotbeam_env.simulate import model_from_config, springs

    cfg = load_config(*beam_config(args))
    if not (np.isfinite(args.omega_max) and args.omega_max > 0):
        raise UsageError(f"--omega-max = {args.omega_max} is not admissible: must be a finite number > 0")
    if args.points < 2:
        raise UsageError(f"--points = {args.points} is not admissible: must be an integer >= 2")
    model = model_from_config(cfg)
    kv, kt = springs(cfg, model)
    speeds = np.linspace(0.0, args.omega_max, args.points)
    count = min(args.count, model.n)
    rows = [
        rotating_frequencies(model, w, kv, kt, cfg.beam.clamp_angle, count=count, gyroscopic=args.gyroscopic)
        for w in speeds
    ]
    freqs = np.array([r.frequencies_hz[0] for r in rows])
    kinds = [[str(k) for k in r.kinds[0]] for r in rows]
    data = {"omega_rad_s": speeds.tolist(), "frequencies_hz": freqs.tolist(), "kinds": kinds}
    if args.data:
        atomic_write(args.data, lambda f: f.write(json.dumps(data).encode()))
    if args.out:
        from rotbeam_env.plots import campbell

        atomic_write(args.out, lambda f: campbell(speeds, freqs, kinds).savefig(f, dpi=120, format="png"))
    if args.json:
        print(json.dumps(data))
    else:
        print("omega[rad/s] " + " ".join(f"f{i + 1}[Hz]".rjust(11) for i in range(count)))
        for w, f in zip(speeds, freqs):
            print(f"{w:12.3f} " + " ".join(f"{x:11.3f}" for x in f))
        if args.out:
            print(f"wrote {args.out}")
    return 0


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the modes, simulate and campbell subcommands to the subparsers `sub`."""
    m = sub.add_parser("modes", help="natural frequencies about the pre-stressed state at a hub speed")
    beam_arguments(m)
    m.add_argument("--omega", type=float, default=0.0, help="hub speed [rad/s] (default 0)")
    m.add_argument("--count", type=int, default=6, help="number of modes (default 6)")
    m.add_argument("--gyroscopic", action="store_true", help="keep the Coriolis coupling (quadratic eigenproblem)")
    m.add_argument("--json", action="store_true", help="print JSON: frequencies_hz (ascending), kinds")
    m.set_defaults(func=cmd_modes)
    s = sub.add_parser("simulate", help="transient response from rest under a hub rotation law")
    beam_arguments(s, "--set and --law-param")
    s.add_argument("--law", required=True, help="eq38 | eq39 | cycloidal | spinup | constant")
    s.add_argument(
        "--law-param",
        nargs="+",
        action="extend",
        default=[],
        metavar="K=V",
        help="law parameters, e.g. --law-param A=5 (eq38), psi0=2 T0=2 (eq39, cycloidal), omega_s=6 t_s=15 "
        "(spinup), omega=1 (constant); the unset ones take these defaults (repeatable)",
    )
    s.add_argument("--variant", choices=["printed", "periodic2T"], default=None, help="eq39 variant (default printed)")
    s.add_argument("--t-end", type=float, required=True, help="end time [s]")
    s.add_argument("--dt-out", type=float, default=1e-3, help="output interval [s] (default 1e-3)")
    s.add_argument("--out", help="write t, tip_v, tip_u, psi, psi_dot, psi_ddot (and meta) to FILE.npz")
    s.add_argument("--plot", help="write a PNG plot of the tip displacement")
    s.add_argument(
        "--json", action="store_true", help="print a JSON summary (tip_v_min, tip_v_max, wall_s, steps, ...)"
    )
    s.set_defaults(func=cmd_simulate)
    c = sub.add_parser(
        "campbell",
        help="Campbell diagram: frequencies against hub speed",
        description="Natural frequencies about the pre-stressed state (as `rotbeam modes`) at POINTS hub "
        "speeds evenly spaced from 0 to OMEGA_MAX; prints a table (one row per speed) unless --json.",
    )
    beam_arguments(c)
    c.add_argument(
        "--omega-max",
        type=float,
        required=True,
        metavar="OMEGA_MAX",
        help="largest hub speed [rad/s], a finite number > 0",
    )
    c.add_argument("--points", type=int, default=21, help="number of hub speeds, >= 2 (default 21)")
    c.add_argument(
        "--count",
        type=int,
        default=6,
        help="number of modes, the lowest (default 6; at most the model's degrees of freedom)",
    )
    c.add_argument("--gyroscopic", action="store_true", help="keep the Coriolis coupling (quadratic eigenproblem)")
    c.add_argument("--out", metavar="FILE.png", help="write the diagram as PNG")
    c.add_argument(
        "--data", metavar="FILE.json", help="write the data as JSON: omega_rad_s (P,), frequencies_hz (P, count), kinds"
    )
    c.add_argument("--json", action="store_true", help="print that JSON instead of the table")
    c.set_defaults(func=cmd_campbell)
