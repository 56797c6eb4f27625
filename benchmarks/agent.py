"""The learned policy against the baselines on held-out episodes: SlewFlexible-v0 (default) or SlewPayload-v1.

    python benchmarks/agent.py [--policy agents/trained_policies/slew_flexible_ppo] [--episodes 400] [--out results/agent]
    python benchmarks/agent.py --env rotbeam_env/SlewPayload-v1 [--also RUN ...] [--cache results/agent_cache]

SlewFlexible-v0: prints Markdown tables (docs/agents.md): every metric per policy with 95 % intervals,
the residual RMS ratio to the best of Eq. 39, cycloidal and ZVD, and the same on an environment
whose random parameters have twice their dispersions (out of the training distribution).

SlewPayload-v1: the policy against the payload-blind baselines (zvd,
zvdd, ei, si, lqr, mpc) and the privileged mpc-oracle, with settling times, success and constraint
violations, paired differences against the best blind baseline and the oracle, the goal check, and
an out-of-distribution table (payloads of 0.4-0.6 kg, beyond the training range).

Both write a plot of the tip response bands, learned against the best baseline.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from rotbeam_env.envs.config import load_env_config  # noqa: E402
from rotbeam_env.evaluate import evaluate  # noqa: E402

ENV = "rotbeam_env/SlewFlexible-v0"
PAYLOAD_ENV = "rotbeam_env/SlewPayload-v1"
BASELINES = ("eq39", "cycloidal", "zvd")  # the comparison set of docs/agents.md
EXTRA = ("zv", "lqr")


def widened(cfg, factor: float):
    """The env config with every random parameter's dispersion multiplied by `factor` (capped below 1/sqrt(3))."""
    disp = tuple(dataclasses.replace(d, delta=min(d.delta * factor, 0.57)) for d in cfg.randomize)
    return dataclasses.replace(cfg, randomize=disp)


def row(name, res, ref=None):
    s = res.summary()
    c = s["counts"]
    m = lambda k, f=1e3: f"{s[k]['mean'] * f:.3g} [{s[k]['ci_low'] * f:.3g}, {s[k]['ci_high'] * f:.3g}]"  # noqa: E731
    ratio = f"{s['residual_rms']['mean'] / ref:.2f}" if ref else ""
    return (
        f"| {name} | {c['success']}/{c['episodes']} | {m('residual_rms')} | {ratio} | {m('residual_peak')} | "
        f"{m('peak_tip_deflection')} | {m('peak_root_strain', 1e6)} | {m('final_angle_error')} | {m('final_rate_error')} | {c['diverged']} |"
    )


def table(cfg, policies, episodes, seed, best=None):
    results = {p: evaluate(cfg, p, episodes, seed, progress=False) for p in policies}
    best = best or min(BASELINES, key=lambda p: results[p].summary()["residual_rms"]["mean"])
    ref = results[best].summary()["residual_rms"]["mean"]
    lines = [
        f"| policy | success | residual RMS [mm] | / {best} (best of eq39, cycloidal, zvd) | residual peak [mm] | peak tip [mm] | "
        "peak root strain [1e-6] | final angle error [mrad] | final rate error [mrad/s] | diverged |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for p, r in results.items():
        lines.append(row(Path(p).name if "/" in p else p, r, ref))
    learned = [p for p in policies if "/" in p]
    if learned and "lqr" in results:  # paired: the same plants, tasks and disturbances episode by episode
        from rotbeam_env.evaluate import mean_ci

        d = mean_ci(results[learned[0]].metrics["residual_rms"] - results["lqr"].metrics["residual_rms"])
        lines.append(
            f"\nPaired difference learned - lqr in residual RMS: {d['mean'] * 1e3:.4f} mm "
            f"[{d['ci_low'] * 1e3:.4f}, {d['ci_high'] * 1e3:.4f}] (95 %)."
        )
    return "\n".join(lines), results, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--env", default=ENV, choices=[ENV, PAYLOAD_ENV], help=f"the environment (default {ENV})")
    ap.add_argument("--policy", default=None, help="the learned policy: a run folder (default: the shipped one)")
    ap.add_argument("--also", nargs="*", default=[], metavar="RUN", help="more learned run folders (rows)")
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument(
        "--seed", type=int, default=2_000_000, help="held-out seeds (training: small; its evaluation: 1e6+)"
    )
    ap.add_argument("--out", default=str(ROOT / "results" / "agent"))
    ap.add_argument("--cache", default=None, metavar="DIR", help="reuse evaluations saved there (SlewPayload-v1)")
    args = ap.parse_args(argv)
    if args.env == PAYLOAD_ENV:
        return run_payload(args)
    args.policy = args.policy or str(ROOT / "agents" / "trained_policies" / "slew_flexible_ppo")
    cfg = load_env_config("slew_flexible")
    policies = list(BASELINES) + list(EXTRA) + [args.policy]
    text, results, best = table(cfg, policies, args.episodes, args.seed)
    print(f"## {ENV}, {args.episodes} held-out episodes (seeds {args.seed}+), disturbances on\n\n{text}\n")
    text2, results2, _ = table(widened(cfg, 2.0), [best, "lqr", args.policy], args.episodes, args.seed, best=best)
    print(f"## twice the dispersions (out of the training distribution)\n\n{text2}\n")
    bands(
        results,
        [(best, "tab:gray"), ("lqr", "tab:green")],
        args.policy,
        Path(args.out),
        f"{ENV.split('/')[1]}",
        args.episodes,
    )
    return 0


# -- SlewPayload-v1 ------------------------------------------------------------------------------------
BLIND = ("zvd", "zvdd", "ei", "si", "lqr", "mpc")  # payload-blind baselines
ORACLE = "mpc-oracle"  # privileged: the drawn plant of each episode (an upper bound, not a competitor)
GOAL = 0.7  # the learned residual RMS at most GOAL x the best blind baseline's


def payload_ood(low: float = 0.4, high: float = 0.6):
    """SlewPayload-v1 with payloads m_p ~ U[low, high] kg (the training range is U[0, 0.4])."""
    import yaml

    from rotbeam_env.envs.config import ENV_CONFIG_DIR

    data = yaml.safe_load((ENV_CONFIG_DIR / "slew_payload.yaml").read_text(encoding="utf-8"))
    mean = 0.5 * (low + high)
    sets = [x for x in data["plant"]["set"] if not str(x).startswith("payload.mass")] + [f"payload.mass={mean}"]
    delta = (high - mean) / (mean * np.sqrt(3.0))  # uniform: mean (1 +- sqrt(3) delta)
    return load_env_config(
        "slew_payload", {"plant": {"set": sets}, "randomize": {"payload.mass": {"law": "uniform", "delta": delta}}}
    )


def cached_evaluate(cfg, policy: str, episodes: int, seed: int, cache: Path | None):
    """evaluate(), reusing a result pickled in `cache` for the same config, policy (and model file) and seeds."""
    import hashlib
    import pickle

    key = [repr(cfg.to_dict()), policy, episodes, seed]
    if Path(policy).is_dir():
        key.append(hashlib.sha1((Path(policy) / "model.zip").read_bytes()).hexdigest())
    f = cache / f"{Path(policy).name}_{hashlib.sha1(repr(key).encode()).hexdigest()[:12]}.pkl" if cache else None
    if f is not None and f.exists():
        return pickle.loads(f.read_bytes())
    res = evaluate(cfg, policy, episodes, seed, progress=False)
    res.policy = Path(policy).name if "/" in policy else policy
    if f is not None:
        from rotbeam_env.atomic import atomic_write

        cache.mkdir(parents=True, exist_ok=True)
        atomic_write(f, lambda fh: fh.write(pickle.dumps(res)))
    return res


def payload_row(name, res, ref):
    s, c = res.summary(), res.counts()
    m = lambda k, f=1e3, g=".3g": f"{s[k]['mean'] * f:{g}} [{s[k]['ci_low'] * f:{g}}, {s[k]['ci_high'] * f:{g}}]"  # noqa: E731
    v = res.metrics["constraint_violations"][~res.diverged]
    return (
        f"| {name} | {c['success']}/{c['episodes']} | {m('residual_rms')} | {s['residual_rms']['mean'] / ref:.2f} | "
        f"{m('settling_time', 1)} ({c['episodes'] - c['diverged'] - c['never_settled']}) | "
        f"{m('constraint_violations', 1)} ({int((v > 0).sum())}) | {m('peak_root_strain', 1e6)} | "
        f"{m('final_angle_error')} | {c['diverged']} |"
    )


def paired(a, b, key="residual_rms", scale=1e3):
    """Mean and 95 % interval of a - b episode by episode (the same seeds), over episodes neither diverged."""
    from rotbeam_env.evaluate import mean_ci

    ok = ~a.diverged & ~b.diverged
    d = mean_ci((a.metrics[key] - b.metrics[key])[ok])
    return f"{d['mean'] * scale:.3g} [{d['ci_low'] * scale:.3g}, {d['ci_high'] * scale:.3g}] ({int(ok.sum())} episodes)"


def payload_table(cfg, learned, episodes, seed, cache, blind=BLIND, best=None):
    """The Markdown table, the results by label, the best blind baseline's label."""
    results, refused = {}, []
    for p in list(blind) + [ORACLE] + list(learned):
        try:
            results[Path(p).name if "/" in p else p] = cached_evaluate(cfg, p, episodes, seed, cache)
        except ValueError as err:  # a baseline that does not apply to this env (a shaper longer than T0)
            refused.append(f"* {p}: not applicable ({err})")
    blind = [p for p in blind if p in results]
    best = best or min(blind, key=lambda p: results[p].summary()["residual_rms"]["mean"])
    ref = results[best].summary()["residual_rms"]["mean"]
    lines = [
        f"| policy | success | residual RMS [mm] | / {best} | settling time [s] (settled) | "
        "constraint violations [intervals] (episodes with any) | peak root strain [1e-6] | "
        "final angle error [mrad] | diverged |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    lines += [payload_row(name, r, ref) for name, r in results.items()]
    lines += [""] + refused
    for p in learned:
        name = Path(p).name
        for other in (best, ORACLE):
            lines.append(
                f"* paired {name} - {other}: residual RMS {paired(results[name], results[other])} mm, "
                f"constraint violations {paired(results[name], results[other], 'constraint_violations', 1)}"
            )
    return "\n".join(lines), results, best


def goal_check(results, learned: str, best: str) -> str:
    a, b = results[learned], results[best]
    ratio = a.summary()["residual_rms"]["mean"] / b.summary()["residual_rms"]["mean"]
    va, vb = (float(np.mean(r.metrics["constraint_violations"][~r.diverged])) for r in (a, b))
    checks = {
        f"residual RMS ratio {ratio:.2f} <= {GOAL}": ratio <= GOAL,
        f"success {a.counts()['success']} >= {b.counts()['success']}": a.counts()["success"] >= b.counts()["success"],
        f"mean constraint violations {va:.3g} <= {vb:.3g}": va <= vb,
    }
    verdict = "reached" if all(checks.values()) else "NOT reached"
    return (
        f"Goal against {best}: {verdict} (" + "; ".join(f"{k}: {'yes' if v else 'no'}" for k, v in checks.items()) + ")"
    )


def run_payload(args) -> int:
    policy = args.policy or str(ROOT / "agents" / "trained_policies" / "slew_payload_recurrentppo")
    learned = [policy] + [p for p in args.also if p != policy]
    cache = Path(args.cache) if args.cache else None
    cfg = load_env_config("slew_payload")
    text, results, best = payload_table(cfg, learned, args.episodes, args.seed, cache)
    name = Path(policy).name
    print(f"## {PAYLOAD_ENV}, {args.episodes} held-out episodes (seeds {args.seed}+), m_p ~ U[0, 0.4] kg\n\n{text}\n")
    print(goal_check(results, name, best) + "\n")
    ood, ood_results, _ = payload_table(
        payload_ood(), [policy], args.episodes, args.seed, cache, blind=tuple(dict.fromkeys((best, "lqr"))), best=best
    )
    print(f"## out of distribution: m_p ~ U[0.4, 0.6] kg (same seeds)\n\n{ood}\n")
    bands(
        results,
        [(best, "tab:gray"), (ORACLE, "tab:green")],
        name,
        Path(args.out),
        PAYLOAD_ENV.split("/")[1],
        args.episodes,
        ylim=10.0,
    )
    return 0


def bands(results, references, learned, out: Path, title: str, episodes: int, ylim: float = 3.0) -> Path:
    """Tip deflection mean and 5-95 % bands of the reference policies and the learned one (PNG in `out`)."""
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    first = results[references[0][0]]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [1.2, 1]})
    for ax, zoom in zip(axes, (False, True)):
        for name, color in [*references, (learned, "tab:red")]:
            res = results[name]
            v = res.tip_v * 1e3
            lo, hi = np.nanpercentile(v, [5, 95], axis=1)
            ax.fill_between(res.t, lo, hi, color=color, alpha=0.25, lw=0)
            label = "learned" if name == learned else name
            ax.plot(res.t, np.nanmean(v, axis=1), color=color, lw=1.2, label=f"{label}: mean, 5-95 %")
        ax.axvline(float(np.mean(first.T0)), color="k", ls=":", lw=1, label="mean T0")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("tip deflection v(L) [mm]")
        if zoom:  # the settling window, where the residual vibration is
            ax.set_xlim(float(np.mean(first.T0)), float(first.t[-1]))
            ax.set_ylim(-ylim, ylim)
            ax.set_title("after the manoeuvre (zoom)")
        else:
            ax.set_title(f"{title}: {episodes} held-out episodes")
            ax.legend(fontsize=8)
    fig.tight_layout()
    from rotbeam_env.atomic import atomic_write

    path = out / "tip_bands_learned_vs_baselines.png"
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=120))
    print(f"wrote {path}")
    return path


if __name__ == "__main__":
    raise SystemExit(main())
