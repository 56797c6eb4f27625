"""The uncertainty-study commands of `rotbeam`: study (a Monte Carlo study with bands and Eq. 37),
sensitivity (Sobol' indices of a study's variables) and report (re-plot a results folder), with
their parsers.

They run rotbeam_env.uq.study and rotbeam_env.uq.sensitivity; rotbeam_env.cli assembles them with the
beam commands (rotbeam_env.cli_beam) and evaluate (rotbeam_env.cli_evaluate).
"""

from __future__ import annotations

import argparse
import json
import sys

from rotbeam_env.cli_args import UsageError

__all__ = ["add_parsers", "cmd_report", "cmd_sensitivity", "cmd_study"]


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
    meta = run_study(
        spec,
        samples=args.samples,
        seed=args.seed,
        out_dir=out,
        overwrite=args.overwrite,
        progress=progress,
        scheduler=args.scheduler,
    )
    if bar:
        bar.close()
    print(
        f"study {spec.name}: {meta['samples']} samples (seed {meta['seed']}) in {meta['wall_s']:.1f} s, "
        f"{meta['failures']} failed; Eq. 37 conv(N) = {meta['convergence_final']:.4e} "
        f"(change over the last half of the samples {100 * meta['convergence_change_last_half']:.2f} %)"
    )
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
    print(
        f"study {spec.name}: Sobol' indices from {res['n_evaluations']} simulations ({res['n_failed']} failed) "
        f"in {res['wall_s']:.1f} s; +- : 95 % bootstrap half-widths"
    )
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


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Add the study, sensitivity and report subcommands to the subparsers `sub`."""
    st = sub.add_parser("study", help="run one of the paper's uncertainty studies (Monte Carlo, bands, Eq. 37)")
    st.add_argument("study", nargs="?", help="study name (configs/studies/NAME.yaml) or a study file")
    st.add_argument("--list", action="store_true", help="list the studies, one a line, name first")
    st.add_argument("--samples", type=int, default=None, help="number of samples (default: the study's, 400)")
    st.add_argument("--seed", type=int, default=None, help="seed of the numpy Generator (default: the study's)")
    st.add_argument(
        "--out", default=None, help="results folder (default results/NAME); an interrupted run resumes there"
    )
    st.add_argument("--overwrite", action="store_true", help="replace another study's results in --out")
    st.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="run the chunks on an existing dask.distributed cluster (pip install 'rotbeam-env[dask]')",
    )
    st.set_defaults(func=cmd_study)
    se = sub.add_parser("sensitivity", help="first-order and total Sobol indices (SALib) of a study's variables")
    se.add_argument("study", help="study name (configs/studies/NAME.yaml) or a study file")
    se.add_argument(
        "--samples", type=int, default=128, help="Sobol' base samples N (N (d + 2) simulations; default 128)"
    )
    se.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    se.add_argument(
        "--oat-samples",
        type=int,
        default=0,
        metavar="M",
        help="also the one-at-a-time comparison with M samples per variable",
    )
    se.add_argument(
        "--json", action="store_true", help="print JSON: per quantity and variable (V1..V6) S1, ST, intervals"
    )
    se.set_defaults(func=cmd_sensitivity)
    r = sub.add_parser("report", help="re-plot a study results folder from its saved data")
    r.add_argument("dir", help="results folder written by rotbeam study")
    r.set_defaults(func=cmd_report)
