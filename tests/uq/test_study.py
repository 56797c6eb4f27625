"""Studies as files: listing, running a small study end to end, refusal of foreign results, report, resume."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rotbeam_env.config import ConfigError
from rotbeam_env.uq.study import list_studies, load_study, report, run_study

PAPER_FIGURES = {"fig3", "fig4", "fig5", "fig6a", "fig6b", "fig7", "fig8", "fig9a", "fig9b"}


def test_every_paper_figure_has_a_study_file():
    names = {n for n, _ in list_studies()}
    assert PAPER_FIGURES <= names
    for name in PAPER_FIGURES:
        spec = load_study(name)
        assert spec.samples == 400  # N_MS as the paper
        assert spec.level == (0.98 if spec.law == "eq38" else 0.95)
        deltas = {v: e["delta"] for v, e in spec.variables.items()}
        assert set(deltas) <= ({"V1", "V2", "V3", "V4"} if spec.law == "eq38" else {"V1", "V2", "V3", "V5", "V6"})


def test_list_command_prints_names_first():
    res = subprocess.run([sys.executable, "-m", "rotbeam_env.cli", "study", "--list"], capture_output=True, text=True)
    assert res.returncode == 0
    first = [line.split()[0] for line in res.stdout.splitlines()]
    assert PAPER_FIGURES <= set(first)


def test_run_writes_data_metadata_plots_and_is_reproducible(tmp_path, tiny_study):
    spec = load_study(tiny_study())
    meta = run_study(spec, out_dir=tmp_path / "a")
    d = np.load(tmp_path / "a" / "data.npz")
    K = int(round(spec.t_end / spec.dt_out)) + 1
    assert d["mean"].shape == d["low"].shape == d["high"].shape == d["mean_model"].shape == (K,)
    assert np.all(d["low"] <= d["high"]) and d["params"].shape == (6, 3)
    assert meta["failures"] == 0 and json.loads((tmp_path / "a" / "metadata.json").read_text())["seed"] == 3
    for png in ("bands.png", "convergence.png"):
        assert (tmp_path / "a" / png).read_bytes()[:4] == b"\x89PNG"
    run_study(spec, out_dir=tmp_path / "b")  # same seed, other folder: identical numbers
    d2 = np.load(tmp_path / "b" / "data.npz")
    assert np.array_equal(d["mean"], d2["mean"]) and np.array_equal(d["params"], d2["params"])


def test_rerun_in_same_folder_resumes_and_other_study_is_refused(tmp_path, tiny_study):
    spec = load_study(tiny_study())
    run_study(spec, out_dir=tmp_path / "r")
    again = run_study(spec, out_dir=tmp_path / "r")
    assert again["chunks_simulated"] == 0 and again["chunks_loaded"] >= 1
    other = load_study(tiny_study(seed=4))
    with pytest.raises(ConfigError, match="another study"):
        run_study(other, out_dir=tmp_path / "r")
    run_study(other, out_dir=tmp_path / "r", overwrite=True)
    assert json.loads((tmp_path / "r" / "metadata.json").read_text())["seed"] == 4


def test_report_replots_without_simulating(tmp_path, tiny_study):
    spec = load_study(tiny_study())
    run_study(spec, out_dir=tmp_path / "p")
    (tmp_path / "p" / "bands.png").unlink()
    paths = report(tmp_path / "p")
    assert all(p.exists() for p in paths)
    with pytest.raises(ConfigError, match="not a study results folder"):
        report(tmp_path)


def test_bad_study_files(tmp_path):
    with pytest.raises(ConfigError, match="unknown"):
        load_study("no_such_study")
    with pytest.raises(ConfigError, match="level"):
        p = tmp_path / "bad.yaml"
        p.write_text("law: eq38\nt_end: 1\nlevel: 1.5\n")
        load_study(p)
    p = tmp_path / "bad2.yaml"
    p.write_text("law: eq38\nt_end: 1\nsurprise: 1\n")
    with pytest.raises(ConfigError, match="surprise"):
        load_study(p)


def test_detail_window_and_tip_only_convergence(tmp_path, tiny_study):
    spec = load_study(tiny_study(extra="detail: [0.1, 0.3]\n"))
    run_study(spec, out_dir=tmp_path / "d")
    assert (tmp_path / "d" / "bands_detail.png").read_bytes()[:4] == b"\x89PNG"
    d = np.load(tmp_path / "d" / "data.npz")
    assert d["convergence_tip"].shape == d["convergence"].shape == (6,)
    assert np.all(d["convergence_tip"] > 0) and np.all(d["convergence_tip"] < d["convergence"])  # tip is one dof of Q
    with pytest.raises(ConfigError, match="detail"):
        load_study(tiny_study(name="bad", extra="detail: [0.3, 0.1]\n"))
