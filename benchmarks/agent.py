"""The learned policy against the baselines on SlewFlexible-v0: held-out episodes, nominal and twice the dispersions.

    python benchmarks/agent.py [--policy agents/trained_policies/slew_flexible_ppo] [--episodes 400] [--out results/agent]

Prints Markdown tables (docs/agents.md): every metric per policy with 95 % intervals, the residual
RMS ratio to the best of Eq. 39, cycloidal and ZVD, and the same on an environment whose random
parameters have twice their dispersions (out of the training distribution). Writes a plot of the
tip response bands, learned against the best of those baselines.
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
    ap.add_argument("--policy", default=str(ROOT / "agents" / "trained_policies" / "slew_flexible_ppo"))
    ap.add_argument("--episodes", type=int, default=400)
    ap.add_argument(
        "--seed", type=int, default=2_000_000, help="held-out seeds (training: small; its evaluation: 1e6+)"
    )
    ap.add_argument("--out", default=str(ROOT / "results" / "agent"))
    args = ap.parse_args(argv)
    cfg = load_env_config("slew_flexible")
    policies = list(BASELINES) + list(EXTRA) + [args.policy]
    text, results, best = table(cfg, policies, args.episodes, args.seed)
    print(f"## {ENV}, {args.episodes} held-out episodes (seeds {args.seed}+), disturbances on\n\n{text}\n")
    text2, results2, _ = table(widened(cfg, 2.0), [best, "lqr", args.policy], args.episodes, args.seed, best=best)
    print(f"## twice the dispersions (out of the training distribution)\n\n{text2}\n")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw={"width_ratios": [1.2, 1]})
    for ax, zoom in zip(axes, (False, True)):
        for name, res, color in (
            (best, results[best], "tab:gray"),
            ("lqr", results["lqr"], "tab:green"),
            ("learned", results[args.policy], "tab:red"),
        ):
            v = res.tip_v * 1e3
            lo, hi = np.nanpercentile(v, [5, 95], axis=1)
            ax.fill_between(res.t, lo, hi, color=color, alpha=0.25, lw=0)
            ax.plot(res.t, np.nanmean(v, axis=1), color=color, lw=1.2, label=f"{name}: mean, 5-95 %")
        ax.axvline(float(np.mean(results[best].T0)), color="k", ls=":", lw=1, label="mean T0")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("tip deflection v(L) [mm]")
        if zoom:  # the settling window, where the residual vibration is
            ax.set_xlim(float(np.mean(results[best].T0)), float(results[best].t[-1]))
            ax.set_ylim(-3, 3)
            ax.set_title("after the manoeuvre (zoom)")
        else:
            ax.set_title(f"SlewFlexible-v0: {args.episodes} held-out episodes")
            ax.legend(fontsize=8)
    fig.tight_layout()
    from rotbeam_env.atomic import atomic_write

    atomic_write(out / "tip_bands_learned_vs_baselines.png", lambda f: fig.savefig(f, format="png", dpi=120))
    print(f"wrote {out / 'tip_bands_learned_vs_baselines.png'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
