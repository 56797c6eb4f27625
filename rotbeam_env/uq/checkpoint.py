"""On-disk checkpoints of a Monte Carlo run: manifest.json (the run's description and hash) and chunk files.

out_dir/manifest.json holds {"hash", "spec"}; out_dir/chunks/chunk_{i:05d}.npz holds chunk i's record
(t, tip_v, params and the per-sample SCALARS), each file written atomically. A rerun is allowed only
with an identical spec, and a chunk file is used only if it belongs to the run (shapes, times, samples).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from rotbeam_env.atomic import atomic_write

#: Version of the on-disk layout (manifest + chunk files).
FORMAT_VERSION = 1

#: Per-sample arrays of a chunk file besides tip_v: name -> dtype.
SCALARS = {"failed": bool, "max_slope": float, "q_norm2_integral": float, "peak_tip_v": float}


def plain(value):
    """JSON-safe copy of a law parameter / option (numpy scalars and arrays to floats and lists)."""
    if isinstance(value, Mapping):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, str | bool) or value is None:
        return value
    if isinstance(value, np.ndarray):
        return plain(value.tolist())
    if isinstance(value, list | tuple):
        return [plain(v) for v in value]
    if isinstance(value, int | np.integer):
        return int(value)
    try:
        return float(value)
    except (TypeError, ValueError):
        return str(value)


def spec_hash(spec: dict) -> str:
    """SHA-256 of the canonical JSON of a run spec (key order and spacing fixed)."""
    text = json.dumps(spec, sort_keys=True, allow_nan=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def differences(old, new, prefix: str = "") -> list[str]:
    """Dotted keys where two nested plain structures differ."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            key = f"{prefix}.{k}" if prefix else str(k)
            if k not in old or k not in new:
                out.append(
                    f"{key} ({'absent' if k not in old else old[k]!r} -> {'absent' if k not in new else new[k]!r})"
                )
            else:
                out.extend(differences(old[k], new[k], key))
        return out
    same = old == new or (isinstance(old, float) and isinstance(new, float) and math.isnan(old) and math.isnan(new))
    return [] if same else [f"{prefix} ({old!r} -> {new!r})"]


def chunk_path(out_dir: Path, i: int) -> Path:
    """out_dir/chunks/chunk_{i:05d}.npz."""
    return Path(out_dir) / "chunks" / f"chunk_{i:05d}.npz"


def load_chunk(path: Path, n: int, K: int, t: np.ndarray, params: np.ndarray) -> dict:
    """Read a chunk file and check it against the run (n samples, K outputs); ValueError naming the file."""
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: np.array(z[k]) for k in ("t", "tip_v", "params", *SCALARS)}
    except Exception as exc:  # noqa: BLE001  (zip, pickle, key and OS errors all mean a bad file)
        raise ValueError(
            f"chunk file {str(path)!r} is corrupted or unreadable ({type(exc).__name__}: {exc}); "
            "delete it to have the chunk simulated again"
        ) from None
    expect = {"t": (K,), "tip_v": (n, K), "params": params.shape, **{k: (n,) for k in SCALARS}}
    for k, shape in expect.items():
        if data[k].shape != shape:
            raise ValueError(
                f"chunk file {str(path)!r} is corrupted: {k} has shape {data[k].shape}, expected {shape}; "
                "delete it to have the chunk simulated again"
            )
    if not (np.array_equal(data["t"], t) and np.array_equal(data["params"], params)):
        raise ValueError(
            f"chunk file {str(path)!r} does not belong to this run (its output times or drawn "
            "parameters differ); delete it to have the chunk simulated again"
        )
    return data


def check_manifest(out: Path, spec: dict, digest: str) -> None:
    """Resume check: a new out_dir gets the run's manifest; an existing manifest must describe this very run."""
    (out / "chunks").mkdir(parents=True, exist_ok=True)
    manifest = out / "manifest.json"
    if not manifest.exists():
        text = json.dumps({"hash": digest, "spec": spec}, indent=2, sort_keys=True, allow_nan=True)
        atomic_write(manifest, lambda f: f.write(text.encode("utf-8")))
        return
    try:
        old = json.loads(manifest.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"manifest {str(manifest)!r} is unreadable ({exc}); remove {str(out)!r} or use another out_dir"
        ) from None
    if not isinstance(old, dict) or old.get("hash") != digest or old.get("spec") != spec:
        diff = differences(old.get("spec", {}) if isinstance(old, dict) else {}, spec) or ["hash"]
        raise ValueError(
            f"out_dir {str(out)!r} holds a different run (manifest {str(manifest)!r}); differs in: "
            + "; ".join(diff)
            + ". Results are never mixed: use another out_dir or delete it"
        )


def write_chunk(out_dir: Path, i: int, data: dict) -> None:
    """Chunk i's record, written atomically (a crash leaves the old file or none, never half a file)."""
    atomic_write(chunk_path(out_dir, i), lambda f: np.savez(f, **data))
