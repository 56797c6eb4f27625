"""The paper's studies (Figs. 3-9) with the co-rotational energy against the moderate-rotation `full` energy.

Each study of configs/studies is run twice on the same draws (same seed and sampler), once per strain
energy, at --samples samples (the paper's 400 by default). Prints, per study, the largest difference of
the mean tip response and of the two band edges, each relative to the peak of |mean| and of the band
with `full`, the largest difference of the deterministic (mean-model) run, and the wall time of each
run and their ratio (the co-rotational model's cost). docs/model.md quotes the table.

    python benchmarks/strain_agreement.py [--samples 400] [--studies fig4 fig7]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np

from rotbeam_env.config import load_config
from rotbeam_env.laws import make_law
from rotbeam_env.simulate import model_from_config, simulate
from rotbeam_env.uq.montecarlo import RunOptions, run_monte_carlo
from rotbeam_env.uq.study import beam_config_path, list_studies, load_study, probability_model

STRAINS = ("full", "corotational")


def run(spec, strain: str, samples: int) -> dict:
    """The study's mean, band, mean-model history and wall time [s] with `strain`."""
    config = load_config(beam_config_path(spec), [f"model.strain={strain}"])
    model = model_from_config(config)
    prob = probability_model(spec, model.k_auto)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = run_monte_carlo(
            config,
            spec.law,
            spec.law_params,
            prob,
            n_samples=samples,
            seed=spec.seed,
            t_end=spec.t_end,
            dt_out=spec.dt_out,
            method=spec.method,
            options=RunOptions(chunk_size=200),
        )
        wall = time.perf_counter() - t0
        det = simulate(config, make_law(spec.law, **spec.law_params), spec.t_end, spec.dt_out, model=model)
    low, high = res.band(spec.level)
    return {"mean": res.mean(), "low": low, "high": high, "det": det.tip_v[:, 0], "wall": wall, "failed": res.n_failed}


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--samples", type=int, default=400, help="samples per study and energy (the paper's 400)")
    ap.add_argument("--studies", nargs="+", default=None, help="study names (default: all of configs/studies)")
    args = ap.parse_args(argv)
    names = args.studies or [n for n, _ in list_studies()]
    simulate(load_config(), make_law("eq38", A=5.0), 0.1, 0.01)  # (loads the compiled kernels outside the timing)
    print(
        f"| study | mean | band low | band high | mean model | failed (full / co-rot.) | wall full [s] | "
        f"wall co-rot. [s] | cost ratio |   ({args.samples} samples)"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in names:
        spec = load_study(name)
        a, b = (run(spec, s, args.samples) for s in STRAINS)
        scale = np.max(np.abs(a["mean"]))
        band = max(np.max(np.abs(a["low"])), np.max(np.abs(a["high"])))
        rel = {
            "mean": np.max(np.abs(b["mean"] - a["mean"])) / scale,
            "low": np.max(np.abs(b["low"] - a["low"])) / band,
            "high": np.max(np.abs(b["high"] - a["high"])) / band,
            "det": np.max(np.abs(b["det"] - a["det"])) / np.max(np.abs(a["det"])),
        }
        print(
            f"| {name} | {rel['mean']:.1e} | {rel['low']:.1e} | {rel['high']:.1e} | {rel['det']:.1e} | "
            f"{a['failed']} / {b['failed']} | {a['wall']:.2f} | {b['wall']:.2f} | {b['wall'] / a['wall']:.2f} |",
            flush=True,
        )


if __name__ == "__main__":
    main()
