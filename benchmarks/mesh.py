"""Mesh convergence of SlewFlexible-v0: its metrics against the number of elements.

The linear model of the arm converges fast (first frequency to 1e-5 at 8 elements); its
geometrically non-linear response does not: at about 1 % tip deflection the moderate-rotation
energy couples the stiff axial field to the bending slope, and the element's linear axial
interpolation cannot follow the foreshortening (membrane locking, docs/model.md), so a coarse
mesh of the pointwise energy is too stiff; the element-mean membrane strain (model.membrane =
average, rotbeam_env/membrane.py, the env's plant) removes it. For each energy and mesh this
prints the env's evaluation metrics under the Eq. 39 law and ZVD shaping (the same --episodes
episodes, seeded), their deviation from the finest pointwise mesh, the number of modes and the
wall time of one batched step of 64 envs. Run:
    python benchmarks/mesh.py [--episodes 32] [--elements 8 12 16 24 32] [--membrane point|average|both]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np
import yaml

from rotbeam_env.envs.config import ENV_CONFIG_DIR, load_env_config
from rotbeam_env.envs.registration import ENVS
from rotbeam_env.envs.vector_env import RotbeamVectorEnv
from rotbeam_env.evaluate import evaluate

ENV = "rotbeam_env/SlewFlexible-v0"
METRICS = ("peak_tip_deflection", "residual_rms", "residual_peak", "peak_root_strain")


def config_with(elements: int, membrane: str = "point"):
    """The SlewFlexible-v0 config with beam.elements (and model.membrane) replaced."""
    preset = ENVS[ENV]
    items = yaml.safe_load((ENV_CONFIG_DIR / f"{preset}.yaml").read_text())["plant"]["set"]
    items = [s for s in items if not s.startswith("beam.elements")] + [
        f"beam.elements={elements}",
        f"model.membrane={membrane}",
    ]
    return load_env_config(preset, {"plant": {"set": items}})


def step_wall(cfg, batch: int = 64, steps: int = 60) -> tuple[float, int, float]:
    """Median wall time [s] of a batched step under random actions, the modes n, f1 [Hz]."""
    envs = RotbeamVectorEnv(batch, config=cfg)
    envs.reset(seed=0)
    rng = np.random.default_rng(0)
    walls = []
    for a in 0.3 * rng.uniform(-1.0, 1.0, (steps, batch, 1)).astype(np.float32):
        t0 = time.perf_counter()
        envs.step(a)
        walls.append(time.perf_counter() - t0)
    st = envs.core.plant.stepper
    return float(np.median(walls)), st.n, float(np.median(st.system.omega[:, 0]) / (2 * np.pi))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=32)
    ap.add_argument("--elements", type=int, nargs="+", default=[8, 12, 16, 24, 32])
    ap.add_argument(
        "--membrane",
        choices=["point", "average", "both"],
        default="both",
        help="model.membrane of the meshes (average: the numpy path, slower); the reference "
        "is the finest pointwise mesh",
    )
    args = ap.parse_args()
    kinds = ["point", "average"] if args.membrane == "both" else [args.membrane]
    rows = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # (the validity warnings of the coarse meshes' peaks)
        for kind in kinds:
            for ne in args.elements:
                cfg = config_with(ne, kind)
                wall, n, f1 = step_wall(cfg)
                res = {p: evaluate(cfg, p, args.episodes, 0, batch=args.episodes).summary() for p in ("eq39", "zvd")}
                rows[kind, ne] = (n, f1, wall, {p: {k: float(m[k]["mean"]) for k in METRICS} for p, m in res.items()})
    ref = (kinds[0], max(args.elements))
    fine = rows[ref][3]
    print(
        f"{ENV}: metrics [mm] against the mesh ({args.episodes} episodes, seed 0; deviation from "
        f"{ref[1]} elements, membrane {ref[0]}, in brackets)"
    )
    head = "".join(f"  {p + ' ' + k:>32}" for p in ("eq39", "zvd") for k in METRICS)
    print(f"{'membrane':>8} {'elements':>8} {'modes':>5} {'f1 [Hz]':>9} {'step [ms]':>9}{head}")
    for (kind, ne), (n, f1, wall, m) in rows.items():
        cells = "".join(
            f"  {1e3 * m[p][k]:>22.3f} ({m[p][k] / fine[p][k] - 1:+6.1%})" for p in ("eq39", "zvd") for k in METRICS
        )
        print(f"{kind:>8} {ne:>8} {n:>5} {f1:>9.5f} {1e3 * wall:>9.2f}{cells}")


if __name__ == "__main__":
    main()
