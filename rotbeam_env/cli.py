"""`rotbeam` command line: modes, simulate, campbell (every command: --help, --set KEY=VALUE, CONFIG)."""
from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path

import numpy as np

from rotbeam_env.atomic import atomic_write
from rotbeam_env.config import ConfigError, load_config


class UsageError(ValueError):
    """A bad command-line value; reported without a traceback."""


def _common(p: argparse.ArgumentParser) -> None:
    p.add_argument("config", nargs="?", default=None, help="YAML config file (default: the paper's beam, configs/paper.yaml)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config key, e.g. --set beam.elements=40 (repeatable)")


def _params(items: list[str]) -> dict[str, float]:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise UsageError(f"--law-param {item!r} is not of the form K=V")
        try:
            out[key.strip()] = float(value)
        except ValueError:
            raise UsageError(f"--law-param {key} = {value!r} is not a number") from None
    return out


DEFAULT_LAW_PARAMS = {"eq38": {"A": 5.0}, "eq39": {"psi0": 2.0, "T0": 2.0}, "cycloidal": {"psi0": 2.0, "T0": 2.0},
                      "spinup": {"omega_s": 6.0, "t_s": 15.0}, "constant": {"omega": 1.0}}


def cmd_modes(args) -> int:
    from rotbeam_env.fem.modal import rotating_frequencies
    from rotbeam_env.simulate import model_from_config, springs

    cfg = load_config(args.config, args.overrides)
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

    cfg = load_config(args.config, args.overrides)
    if args.law not in LAWS:
        raise UsageError(f"--law {args.law!r} is unknown; known laws: {', '.join(sorted(LAWS))}")
    params = {**DEFAULT_LAW_PARAMS.get(args.law, {}), **_params(args.law_param)}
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

    cfg = load_config(args.config, args.overrides)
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
    from rotbeam_env.evaluate import evaluate, resolve_env, resolve_policy
    from rotbeam_env.envs.registration import ENVS

    if args.env not in ENVS:
        raise UsageError(f"--env {args.env!r} is unknown; registered ids: {', '.join(ENVS)}")
    if args.episodes < 1:
        raise UsageError(f"--episodes = {args.episodes} is not admissible: must be an integer >= 1")
    if args.batch < 1:
        raise UsageError(f"--batch = {args.batch} is not admissible: must be an integer >= 1")
    if args.seed < 0:
        raise UsageError(f"--seed = {args.seed} is not admissible: must be an integer >= 0")
    _, cfg = resolve_env(args.env)
    label, policy = resolve_policy(args.policy, cfg)  # a bad name or path fails here, before any episode
    res = evaluate(cfg, policy, args.episodes, args.seed, batch=args.batch, progress=None)
    res.env, res.policy = args.env, label
    written = res.save(args.out) if args.out else []
    if args.json:
        print(json.dumps(res.to_json()))
        return 0
    print(res.table())
    print(f"{res.episodes} episodes in {res.wall_s:.1f} s (batches of {min(args.batch, args.episodes)})")
    for path in written:
        print(f"wrote {path}")
    return 0


def cmd_train(args) -> int:
    try:  # the RL stack is an optional extra, imported only here and only inside agents/
        from agents.train import TrainingError, load_hyperparams, train
    except ImportError as err:
        raise UsageError(f"training needs the RL extra: pip install 'rotbeam-env[rl]' (torch first: pip install torch) ({err})") from None
    from rotbeam_env.envs.registration import ENVS

    if args.env not in ENVS:
        raise UsageError(f"--env {args.env!r} is unknown; registered ids: {', '.join(ENVS)}")
    try:
        load_hyperparams(args.algo, args.env, args.config)  # validate before building anything
        out = args.out or f"runs/{args.env.split('/')[-1]}_{args.algo}_s{args.seed}"
        summary = train(args.algo, args.env, timesteps=args.timesteps, seed=args.seed, out=out, config=args.config,
                        progress=sys.stderr.isatty() if args.progress is None else args.progress,
                        resume=not args.restart, n_envs=args.n_envs, eval_episodes=args.eval_episodes)
    except TrainingError as err:
        raise UsageError(str(err)) from None
    print(json.dumps({"out": str(out), **summary}))
    return 0


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rotbeam", description="Rotating non-linear thin-walled composite beam (Piovan & Sampaio): "
                                "modal analysis, transient simulation under a hub law, Campbell diagrams. SI units.")
    sub = p.add_subparsers(dest="command", required=True)
    m = sub.add_parser("modes", help="natural frequencies about the pre-stressed state at a hub speed")
    _common(m)
    m.add_argument("--omega", type=float, default=0.0, help="hub speed [rad/s] (default 0)")
    m.add_argument("--count", type=int, default=6, help="number of modes (default 6)")
    m.add_argument("--gyroscopic", action="store_true", help="keep the Coriolis coupling (quadratic eigenproblem)")
    m.add_argument("--json", action="store_true", help="print JSON: frequencies_hz (ascending), kinds")
    m.set_defaults(func=cmd_modes)
    s = sub.add_parser("simulate", help="transient response from rest under a hub rotation law")
    _common(s)
    s.add_argument("--law", required=True, help="eq38 | eq39 | cycloidal | spinup | constant")
    s.add_argument("--law-param", action="append", default=[], metavar="K=V",
                   help="law parameter, e.g. A=5 (eq38), psi0=2 T0=2 (eq39, cycloidal), omega_s=6 t_s=15 (spinup), omega=1 (constant)")
    s.add_argument("--variant", choices=["printed", "periodic2T"], default=None, help="eq39 variant (default printed)")
    s.add_argument("--t-end", type=float, required=True, help="end time [s]")
    s.add_argument("--dt-out", type=float, default=1e-3, help="output interval [s] (default 1e-3)")
    s.add_argument("--out", help="write t, tip_v, tip_u, psi, psi_dot, psi_ddot (and meta) to FILE.npz")
    s.add_argument("--plot", help="write a PNG plot of the tip displacement")
    s.add_argument("--json", action="store_true", help="print a JSON summary (tip_v_min, tip_v_max, wall_s, steps, ...)")
    s.set_defaults(func=cmd_simulate)
    c = sub.add_parser("campbell", help="Campbell diagram: frequencies against hub speed")
    _common(c)
    c.add_argument("--omega-max", type=float, required=True, help="largest hub speed [rad/s]")
    c.add_argument("--points", type=int, default=21, help="number of hub speeds (default 21)")
    c.add_argument("--count", type=int, default=6, help="number of modes (default 6)")
    c.add_argument("--gyroscopic", action="store_true", help="keep the Coriolis coupling")
    c.add_argument("--out", help="write the diagram as PNG")
    c.add_argument("--data", help="write the data as JSON")
    c.add_argument("--json", action="store_true", help="print the data as JSON")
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
    ev = sub.add_parser("evaluate", help="run a policy for many episodes of an environment: the metrics of product.md with 95 %% intervals")
    ev.add_argument("--env", required=True, metavar="ID", help="registered environment id, e.g. rotbeam_env/SlewFlexible-v0")
    ev.add_argument("--policy", required=True, metavar="NAME_OR_PATH",
                    help="rule policy (eq38, eq39, cycloidal, bangbang, zv, zvd) or the path of a saved Stable-Baselines3 model")
    ev.add_argument("--episodes", type=int, required=True, metavar="N", help="number of episodes (episode i is seeded S + i)")
    ev.add_argument("--seed", type=int, required=True, metavar="S", help="seed of episode 0")
    ev.add_argument("--batch", type=int, default=64, metavar="B", help="episodes stepped together (default 64; results do not depend on it)")
    ev.add_argument("--out", default=None, metavar="DIR", help="write metrics.json, episodes.npz and tip_bands.png into DIR")
    ev.add_argument("--json", action="store_true",
                    help="print JSON: per metric mean, ci_low, ci_high (Student t, non-diverged episodes); counts, env, policy, seed")
    ev.set_defaults(func=cmd_evaluate)

    tr = sub.add_parser("train", help="train a Stable-Baselines3 agent (PPO or SAC) on an environment (needs the rl extra)",
                        description="Train on the natively vectorised env; hyperparameters from configs/agents/ALGO.yml "
                        "(rl-zoo3 layout). Writes OUT/model.zip, vecnormalize.pkl, run.yaml, checkpoints/, tb/ "
                        "(tensorboard), eval/; an interrupted run resumes from its last checkpoint.")
    tr.add_argument("--algo", required=True, help="ppo or sac")
    tr.add_argument("--env", required=True, help="registered env id, e.g. rotbeam_env/SlewFlexible-v0")
    tr.add_argument("--config", default=None, help="hyperparameter YAML in the rl-zoo3 layout (default configs/agents/ALGO.yml)")
    tr.add_argument("--timesteps", type=int, default=None, help="total environment steps (default: n_timesteps of the config)")
    tr.add_argument("--seed", type=int, default=0, help="training seed (held-out evaluation seeds start at 1000000)")
    tr.add_argument("--out", default=None, help="run folder (default runs/ENV_ALGO_sSEED)")
    tr.add_argument("--n-envs", type=int, default=None, help="parallel environments (default: n_envs of the config)")
    tr.add_argument("--eval-episodes", type=int, default=32, help="held-out episodes per evaluation")
    tr.add_argument("--restart", action="store_true", help="ignore checkpoints in OUT and start again")
    tr.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None, help="progress bar (default: on a terminal)")
    tr.set_defaults(func=cmd_train)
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
