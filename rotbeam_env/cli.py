"""`rotbeam` command line: modes, simulate, campbell, study, sensitivity, report, evaluate (and the
commands of installed plugins, entry-point group rotbeam_env.commands: `train` from agents).

Every command takes --help. modes, simulate and campbell take an optional beam CONFIG file and
--set KEY=VALUE ... overrides; study and sensitivity take a study name or file; evaluate an env id.
"""
from __future__ import annotations

import argparse
import json
import sys
import warnings
from importlib import metadata
from pathlib import Path

import numpy as np

from rotbeam_env.atomic import atomic_write
from rotbeam_env.cli_args import UsageError, beam_arguments, beam_config, law_params
from rotbeam_env.config import ConfigError, load_config

#: Entry-point group of plugin subcommands: each a callable(subparsers) adding its parser (agents: train).
COMMANDS_GROUP = "rotbeam_env.commands"


DEFAULT_LAW_PARAMS = {"eq38": {"A": 5.0}, "eq39": {"psi0": 2.0, "T0": 2.0}, "cycloidal": {"psi0": 2.0, "T0": 2.0},
                      "spinup": {"omega_s": 6.0, "t_s": 15.0}, "constant": {"omega": 1.0}}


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
    spec = rotating_frequencies(model, args.omega, kv, kt, cfg.beam.clamp_angle, count=count, gyroscopic=args.gyroscopic)
    f, kinds = spec.frequencies_hz[0], spec.kinds[0]
    if args.json:
        print(json.dumps({"omega_rad_s": args.omega, "gyroscopic": args.gyroscopic,
                          "frequencies_hz": [float(x) for x in f], "kinds": [str(k) for k in kinds]}))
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
    summary.update({"law": args.law, "law_params": {k: v for k, v in params.items()}, "t_end": args.t_end,
                    "dt_out": args.dt_out, "failed_at": [float(x) for x in sim.t_fail[np.isfinite(sim.t_fail)]]})
    if args.out:
        out = Path(args.out)
        meta = json.dumps({"config": cfg.to_dict(), **summary}, default=float)
        atomic_write(out, lambda f: np.savez(f, t=sim.t, tip_v=sim.tip_v[:, 0], tip_u=sim.tip_u[:, 0],
                                                 psi=sim.psi[:, 0], psi_dot=sim.psi_dot[:, 0], psi_ddot=sim.psi_ddot[:, 0],
                                                 meta=np.array(meta)))
    if args.plot:
        from rotbeam_env.plots import tip_history

        atomic_write(args.plot, lambda f: tip_history(sim, title=f"{args.law} {params}").savefig(f, dpi=120, format="png"))
    if args.json:
        print(json.dumps(summary, default=float))
    else:
        print(f"simulated {args.t_end:g} s of law {args.law} in {sim.wall_s:.3f} s ({summary['steps']} steps of {sim.dt * 1e3:g} ms)")
        print(f"tip_v in [{summary['tip_v_min']:.6e}, {summary['tip_v_max']:.6e}] m; largest slope {summary['max_slope']:.3g} rad")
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
    rows = [rotating_frequencies(model, w, kv, kt, cfg.beam.clamp_angle, count=count, gyroscopic=args.gyroscopic) for w in speeds]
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


def cmd_study(args) -> int:
    from rotbeam_env.uq.study import list_studies, load_study, run_study

    if args.list:
        for name, desc in list_studies():
            print(f"{name}  {desc}")
        return 0
    if not args.study:
        raise UsageError("study: give a study name or file (see rotbeam study --list)")
    spec = load_study(args.study)
    if args.samples is not None and args.samples < 2:
        raise UsageError(f"--samples = {args.samples} is not admissible: must be an integer >= 2")
    out = args.out or f"results/{spec.name}"
    bar = None
    if sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=args.samples or spec.samples, unit="sample", desc=spec.name, leave=False)
    progress = (lambda done, total: bar.update(done - bar.n)) if bar else None
    meta = run_study(spec, samples=args.samples, seed=args.seed, out_dir=out, overwrite=args.overwrite, progress=progress,
                     scheduler=args.scheduler)
    if bar:
        bar.close()
    print(f"study {spec.name}: {meta['samples']} samples (seed {meta['seed']}) in {meta['wall_s']:.1f} s, "
          f"{meta['failures']} failed; Eq. 37 conv(N) = {meta['convergence_final']:.4e} "
          f"(change over the last half of the samples {100 * meta['convergence_change_last_half']:.2f} %)")
    print(f"wrote {out}/data.npz, metadata.json, bands.png, convergence.png")
    return 0


def cmd_sensitivity(args) -> int:
    from rotbeam_env.uq.sensitivity import one_at_a_time, study_sensitivity
    from rotbeam_env.uq.study import load_study

    spec = load_study(args.study)
    if args.samples < 2:
        raise UsageError(f"--samples = {args.samples} is not admissible: must be an integer >= 2 (Sobol' base samples)")
    res = study_sensitivity(spec, n_base=args.samples, seed=args.seed)
    for q in res["indices"].values():  # intervals from SALib's bootstrap half-widths
        for v in q.values():
            for k in ("S1", "ST"):
                v[f"{k}_interval"] = [v[k] - v[f"{k}_conf"], v[k] + v[f"{k}_conf"]]
    if args.oat_samples:
        res["one_at_a_time"] = one_at_a_time(spec, samples=args.oat_samples, seed=args.seed)
    if args.json:
        print(json.dumps(res, default=float))
        return 0
    print(f"study {spec.name}: Sobol' indices from {res['n_evaluations']} simulations ({res['n_failed']} failed) "
          f"in {res['wall_s']:.1f} s; +- : 95 % bootstrap half-widths")
    for q, per in res["indices"].items():
        print(f"  {q}")
        for v, d in per.items():
            print(f"    {v}: S1 {d['S1']:7.3f} +- {d['S1_conf']:.3f}   ST {d['ST']:7.3f} +- {d['ST_conf']:.3f}")
    if "one_at_a_time" in res:
        print("  one at a time (others at their means): time-mean std and band width of tip_v [m]")
        for v, d in res["one_at_a_time"].items():
            print(f"    {v}: std {d['std_mean']:.3e}   band width {d['band_width_mean']:.3e}")
    return 0


def cmd_report(args) -> int:
    from rotbeam_env.uq.study import report

    for p in report(args.dir):
        print(f"wrote {p}")
    return 0


def cmd_evaluate(args) -> int:
    from rotbeam_env.envs.registration import ENVS

    if args.list_policies:
        from rotbeam_env.policy_registry import list_policies

        for name, desc in list_policies():
            print(f"{name}  {desc}" if desc else name)
        return 0
    missing = [flag for flag, v in (("--env", args.env), ("--policy", args.policy), ("--episodes", args.episodes),
                                    ("--seed", args.seed)) if v is None]
    if missing:
        raise UsageError(f"evaluate: {', '.join(missing)} required (or --list-policies)")
    from rotbeam_env.evaluate import evaluate
    from rotbeam_env.policy_registry import PolicyEnvWarning

    if args.env not in ENVS:
        raise UsageError(f"--env {args.env!r} is unknown; registered ids: {', '.join(ENVS)}")
    if args.episodes < 1:
        raise UsageError(f"--episodes = {args.episodes} is not admissible: must be an integer >= 1")
    if args.batch < 1:
        raise UsageError(f"--batch = {args.batch} is not admissible: must be an integer >= 1")
    if args.seed < 0:
        raise UsageError(f"--seed = {args.seed} is not admissible: must be an integer >= 0")
    with warnings.catch_warnings(record=True) as caught:  # a bad policy name or path fails before any episode
        warnings.simplefilter("always", PolicyEnvWarning)
        res = evaluate(args.env, args.policy, args.episodes, args.seed, batch=args.batch, progress=None)
    for w in caught:
        if issubclass(w.category, PolicyEnvWarning):
            print(f"rotbeam: warning: {w.message}", file=sys.stderr)
        else:  # not ours: as Python shows it
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    written = res.save(args.out) if args.out else []
    if args.json:
        print(json.dumps(res.to_json()))
        return 0
    print(res.table())
    print(f"{res.episodes} episodes in {res.wall_s:.1f} s (batches of {min(args.batch, args.episodes)})")
    for path in written:
        print(f"wrote {path}")
    return 0


def _plugin_commands(sub) -> None:
    """Subcommands of installed packages (entry-point group rotbeam_env.commands)."""
    seen = set()
    for ep in metadata.entry_points(group=COMMANDS_GROUP):
        if ep.name in seen:
            continue
        seen.add(ep.name)
        try:
            ep.load()(sub)
        except Exception as exc:  # a broken plugin must not take the other commands down
            print(f"rotbeam: warning: command {ep.name!r} ({ep.value}) is not available: {type(exc).__name__}: {exc}",
                  file=sys.stderr)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rotbeam", description="Rotating non-linear thin-walled composite beam (Piovan & Sampaio): "
                                "modal analysis, transient simulation under a hub law, Campbell diagrams, the paper's "
                                "uncertainty studies, and policies evaluated (and trained) on the Gymnasium environments. "
                                "SI units.")
    sub = p.add_subparsers(dest="command", required=True)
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
    s.add_argument("--law-param", nargs="+", action="extend", default=[], metavar="K=V",
                   help="law parameters, e.g. --law-param A=5 (eq38), psi0=2 T0=2 (eq39, cycloidal), omega_s=6 t_s=15 "
                   "(spinup), omega=1 (constant); the unset ones take these defaults (repeatable)")
    s.add_argument("--variant", choices=["printed", "periodic2T"], default=None, help="eq39 variant (default printed)")
    s.add_argument("--t-end", type=float, required=True, help="end time [s]")
    s.add_argument("--dt-out", type=float, default=1e-3, help="output interval [s] (default 1e-3)")
    s.add_argument("--out", help="write t, tip_v, tip_u, psi, psi_dot, psi_ddot (and meta) to FILE.npz")
    s.add_argument("--plot", help="write a PNG plot of the tip displacement")
    s.add_argument("--json", action="store_true", help="print a JSON summary (tip_v_min, tip_v_max, wall_s, steps, ...)")
    s.set_defaults(func=cmd_simulate)
    c = sub.add_parser("campbell", help="Campbell diagram: frequencies against hub speed",
                       description="Natural frequencies about the pre-stressed state (as `rotbeam modes`) at POINTS hub "
                       "speeds evenly spaced from 0 to OMEGA_MAX; prints a table (one row per speed) unless --json.")
    beam_arguments(c)
    c.add_argument("--omega-max", type=float, required=True, metavar="OMEGA_MAX",
                   help="largest hub speed [rad/s], a finite number > 0")
    c.add_argument("--points", type=int, default=21, help="number of hub speeds, >= 2 (default 21)")
    c.add_argument("--count", type=int, default=6,
                   help="number of modes, the lowest (default 6; at most the model's degrees of freedom)")
    c.add_argument("--gyroscopic", action="store_true",
                   help="keep the Coriolis coupling (quadratic eigenproblem)")
    c.add_argument("--out", metavar="FILE.png", help="write the diagram as PNG")
    c.add_argument("--data", metavar="FILE.json",
                   help="write the data as JSON: omega_rad_s (P,), frequencies_hz (P, count), kinds")
    c.add_argument("--json", action="store_true", help="print that JSON instead of the table")
    c.set_defaults(func=cmd_campbell)
    st = sub.add_parser("study", help="run one of the paper's uncertainty studies (Monte Carlo, bands, Eq. 37)")
    st.add_argument("study", nargs="?", help="study name (configs/studies/NAME.yaml) or a study file")
    st.add_argument("--list", action="store_true", help="list the studies, one a line, name first")
    st.add_argument("--samples", type=int, default=None, help="number of samples (default: the study's, 400)")
    st.add_argument("--seed", type=int, default=None, help="seed of the numpy Generator (default: the study's)")
    st.add_argument("--out", default=None, help="results folder (default results/NAME); an interrupted run resumes there")
    st.add_argument("--overwrite", action="store_true", help="replace another study's results in --out")
    st.add_argument("--scheduler", default=None, metavar="ADDRESS",
                    help="run the chunks on an existing dask.distributed cluster (pip install 'rotbeam-env[dask]')")
    st.set_defaults(func=cmd_study)
    se = sub.add_parser("sensitivity", help="first-order and total Sobol indices (SALib) of a study's variables")
    se.add_argument("study", help="study name (configs/studies/NAME.yaml) or a study file")
    se.add_argument("--samples", type=int, default=128, help="Sobol' base samples N (N (d + 2) simulations; default 128)")
    se.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    se.add_argument("--oat-samples", type=int, default=0, metavar="M",
                    help="also the one-at-a-time comparison with M samples per variable")
    se.add_argument("--json", action="store_true", help="print JSON: per quantity and variable (V1..V6) S1, ST, intervals")
    se.set_defaults(func=cmd_sensitivity)
    r = sub.add_parser("report", help="re-plot a study results folder from its saved data")
    r.add_argument("dir", help="results folder written by rotbeam study")
    r.set_defaults(func=cmd_report)
    ev = sub.add_parser("evaluate", help="run a policy for many episodes of an environment: metrics with 95 %% intervals",
                        description="Run a policy for N episodes of a registered environment (episode i seeded S + i, "
                        "stepped B at a time) and report each metric's mean with its 95 %% confidence interval "
                        "(Student t, over the non-diverged episodes). Policies: rotbeam evaluate --list-policies.")
    ev.add_argument("--list-policies", action="store_true",
                    help="list the registered policies, one a line, name first, and exit")
    ev.add_argument("--env", metavar="ID", help="registered environment id, e.g. rotbeam_env/SlewFlexible-v1")
    ev.add_argument("--policy", metavar="NAME_OR_PATH",
                    help="a registered policy (rule laws eq38, eq39, cycloidal, bangbang, zv, zvd; the baseline lqr; "
                    "shipped learned ones such as slew-flexible-ppo: see --list-policies) or the path of a saved "
                    "run folder written by rotbeam train")
    ev.add_argument("--episodes", type=int, metavar="N", help="number of episodes (episode i is seeded S + i)")
    ev.add_argument("--seed", type=int, metavar="S", help="seed of episode 0")
    ev.add_argument("--batch", type=int, default=64, metavar="B",
                    help="episodes stepped together (default 64; results do not depend on it)")
    ev.add_argument("--out", default=None, metavar="DIR", help="write metrics.json, episodes.npz and tip_bands.png into DIR")
    ev.add_argument("--json", action="store_true",
                    help="print JSON: per metric mean, ci_low, ci_high (Student t, non-diverged episodes); counts, env, policy, seed")
    ev.set_defaults(func=cmd_evaluate)
    _plugin_commands(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    try:
        return args.func(args)
    except (ConfigError, UsageError, ValueError) as err:
        print(f"rotbeam: error: {err}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into `head` and the like
        sys.stderr.close()
        return 0


if __name__ == "__main__":
    sys.exit(main())
