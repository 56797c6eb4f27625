"""The paper's uncertainty studies as files: load a study, run its Monte Carlo, write data, metadata, plots.

A study file (configs/studies/figN.yaml) names the beam config, the hub law, the window, the
sample count, the seed, the band level and the random variables V1..V6 with their means and
dispersions (Eqs. 33-34). `run_study` writes a results folder: data.npz, metadata.json,
bands.png and convergence.png; `report` re-plots from the saved data without simulating.
"""

from __future__ import annotations

import json
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from rotbeam_env.atomic import atomic_write
from rotbeam_env.config import ConfigError, load_config
from rotbeam_env.resources import config_path
from rotbeam_env.simulate import model_from_config, simulate, springs
from rotbeam_env.uq import statistics
from rotbeam_env.uq.montecarlo import RunOptions, run_monte_carlo
from rotbeam_env.uq.probability import ProbabilityModel, RandomVariable

STUDIES_DIR = config_path("studies")
_KEYS = {
    "name",
    "description",
    "config",
    "law",
    "law_params",
    "t_end",
    "dt_out",
    "samples",
    "seed",
    "level",
    "method",
    "variables",
    "detail",
}


@dataclass(frozen=True)
class StudySpec:
    """A study: beam config file, law and window, Monte Carlo size and seed, band level, variables."""

    name: str
    description: str
    config: str  # path of the beam config (relative to the study file)
    law: str
    law_params: dict
    t_end: float  # [s]
    dt_out: float  # [s]
    samples: int
    seed: int
    level: float
    method: str
    variables: dict  # V -> {"mean": float | "auto", "delta": float}
    source: str = ""  # the study file
    detail: list | None = None  # [t0, t1] [s]: also a zoomed band plot of that window (Fig. 8(b))


def list_studies() -> list[tuple[str, str]]:
    """(name, description) of every study file shipped in configs/studies."""
    if not STUDIES_DIR.is_dir():
        return []
    out = []
    for path in sorted(STUDIES_DIR.glob("*.yaml")):
        spec = load_study(path)
        out.append((spec.name, spec.description))
    return out


def load_study(name_or_file: str | Path) -> StudySpec:
    """A study by name (configs/studies/NAME.yaml) or by file path; ConfigError on a bad file."""
    path = Path(name_or_file)
    if not path.suffix:
        path = STUDIES_DIR / f"{name_or_file}.yaml"
        if not path.exists():
            known = ", ".join(n for n, _ in list_studies())
            raise ConfigError(f"study {name_or_file!r} is unknown; known studies: {known}")
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise ConfigError(f"study file {path}: {err}") from None
    if not isinstance(raw, dict):
        raise ConfigError(f"study file {path}: expected a mapping of keys")
    unknown = set(raw) - _KEYS
    if unknown:
        raise ConfigError(f"study file {path}: unknown key(s) {sorted(unknown)}; valid keys: {sorted(_KEYS)}")
    try:
        spec = StudySpec(
            name=str(raw.get("name", path.stem)),
            description=str(raw.get("description", "")),
            config=str(raw.get("config", "../paper.yaml")),
            law=str(raw["law"]),
            law_params=dict(raw.get("law_params") or {}),
            t_end=float(raw["t_end"]),
            dt_out=float(raw.get("dt_out", 1e-3)),
            samples=int(raw.get("samples", 400)),
            seed=int(raw.get("seed", 0)),
            level=float(raw.get("level", 0.98)),
            method=str(raw.get("method", "mc")),
            variables=dict(raw.get("variables") or {}),
            source=str(path),
            detail=[float(x) for x in raw["detail"]] if raw.get("detail") is not None else None,
        )
    except KeyError as err:
        raise ConfigError(f"study file {path}: missing key {err.args[0]!r}") from None
    except (TypeError, ValueError) as err:
        raise ConfigError(f"study file {path}: {err}") from None
    if not 0.0 < spec.level < 1.0:
        raise ConfigError(f"study file {path}: level = {spec.level} is not admissible: must be in (0, 1)")
    if spec.detail is not None and not (len(spec.detail) == 2 and 0 <= spec.detail[0] < spec.detail[1] <= spec.t_end):
        raise ConfigError(
            f"study file {path}: detail = {spec.detail} is not admissible: must be [t0, t1] with 0 <= t0 < t1 <= t_end"
        )
    return spec


def beam_config_path(spec: StudySpec) -> Path:
    """The study's beam config file (`config`, relative to the study file unless absolute)."""
    p = Path(spec.config)
    return p if p.is_absolute() else (Path(spec.source).parent / p)


def probability_model(spec: StudySpec, k_auto: float) -> ProbabilityModel:
    """The study's variables as a ProbabilityModel; a mean of 'auto' (springs) is 10^2 max K_ii."""
    rvs = []
    for name, entry in spec.variables.items():
        if not isinstance(entry, dict) or set(entry) - {"mean", "delta"} or "delta" not in entry:
            raise ConfigError(f"study {spec.name}: variables.{name} must be a mapping with 'mean' and 'delta'")
        mean = entry.get("mean", "auto")
        mean = k_auto if mean == "auto" else float(mean)
        rvs.append(RandomVariable(name=str(name), mean=mean, delta=float(entry["delta"])))
    if not rvs:
        raise ConfigError(f"study {spec.name}: no random variables")
    return ProbabilityModel(random=tuple(rvs))


def run_study(
    spec: StudySpec,
    *,
    samples: int | None = None,
    seed: int | None = None,
    out_dir: str | Path,
    overwrite: bool = False,
    progress=None,
    scheduler=None,
) -> dict:
    """Run the study and write its results folder; returns the metadata written.

    `scheduler`: address of a dask.distributed scheduler to run the chunks on (identical results)."""
    out = Path(out_dir)
    meta_path = out / "metadata.json"
    n = spec.samples if samples is None else int(samples)
    s = spec.seed if seed is None else int(seed)
    identity = {"study": spec.name, "samples": n, "seed": s, "spec": asdict(spec)}
    if meta_path.exists() and not overwrite:
        old = json.loads(meta_path.read_text())
        if {k: old.get(k) for k in identity} != identity:
            raise ConfigError(
                f"output folder {out} holds the results of another study ({old.get('study')}, "
                f"{old.get('samples')} samples, seed {old.get('seed')}); pass --overwrite or another --out"
            )
    out.mkdir(parents=True, exist_ok=True)
    config = load_config(beam_config_path(spec))
    model = model_from_config(config)
    prob = probability_model(spec, model.k_auto)
    start = time.perf_counter()
    ckpt = out / "checkpoint"
    if overwrite and ckpt.exists():
        import shutil

        shutil.rmtree(ckpt)
    res = run_monte_carlo(
        config,
        spec.law,
        spec.law_params,
        prob,
        n_samples=n,
        seed=s,
        t_end=spec.t_end,
        dt_out=spec.dt_out,
        method=spec.method,
        options=RunOptions(chunk_size=200, out_dir=ckpt, progress=progress, scheduler=scheduler),
    )
    from rotbeam_env.laws import make_law

    det = simulate(config, make_law(spec.law, **spec.law_params), spec.t_end, spec.dt_out, model=model, progress=False)
    low, high = res.band(spec.level)
    conv = res.convergence()
    # Eq. 37 also with the tip displacement alone (a cheaper variant)
    ok = ~res.failed
    conv_tip = statistics.convergence(statistics.norm2_integral(res.t, res.tip_v[ok]))
    detail = np.array(spec.detail if spec.detail is not None else [np.nan, np.nan], float)
    data = dict(
        detail=detail,
        t=res.t,
        mean=res.mean(),
        std=res.std(),
        low=low,
        high=high,
        mean_model=det.tip_v[:, 0],
        convergence=conv,
        convergence_tip=conv_tip,
        params=res.params,
        names=np.array(res.names),
        failed=res.failed,
        peak_tip_v=res.peak_tip_v,
        q_norm2_integral=res.q_norm2_integral,
        level=spec.level,
    )
    atomic_write(out / "data.npz", lambda f: np.savez(f, **data))
    import scipy

    meta = {
        **identity,
        "config": config.to_dict(),
        "wall_s": time.perf_counter() - start,
        "failures": res.n_failed,
        "chunks_loaded": res.chunks_loaded,
        "chunks_simulated": res.chunks_simulated,
        "springs_auto": model.k_auto,
        "k_v_mean_model": springs(config, model)[0],
        "versions": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__},
        "convergence_final": float(conv[-1]),
        "convergence_change_last_half": float(abs(conv[-1] / conv[len(conv) // 2] - 1)),
    }
    atomic_write(meta_path, lambda f: f.write(json.dumps(meta, indent=1, default=float).encode()))
    report(out)
    return meta


def report(out_dir: str | Path) -> list[Path]:
    """Re-plot a results folder from data.npz and metadata.json (no simulation); returns the PNGs."""
    from rotbeam_env.plots import study_bands, study_convergence

    out = Path(out_dir)
    try:
        data = np.load(out / "data.npz")
        meta = json.loads((out / "metadata.json").read_text())
    except (OSError, ValueError) as err:
        raise ConfigError(f"{out} is not a study results folder: {err}") from None
    title = meta.get("spec", {}).get("description", meta.get("study", ""))
    paths = [out / "bands.png", out / "convergence.png"]
    atomic_write(paths[0], lambda f: study_bands(data, title).savefig(f, dpi=120, format="png"))
    atomic_write(paths[1], lambda f: study_convergence(data, title).savefig(f, dpi=120, format="png"))
    if "detail" in data and np.all(np.isfinite(data["detail"])):
        paths.append(out / "bands_detail.png")
        window = tuple(data["detail"])
        atomic_write(
            paths[2], lambda f: study_bands(data, f"{title} (detail)", window=window).savefig(f, dpi=120, format="png")
        )
    return paths
