"""The `rotbeam` command line: help, JSON contracts, files written, and clear errors."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from rotbeam_env.cli import main

ROTBEAM = [sys.executable, "-m", "rotbeam_env.cli"]


def run(*args):
    return subprocess.run(ROTBEAM + list(args), capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("command", [[], ["modes"], ["simulate"], ["campbell"], ["study"], ["report"], ["sensitivity"]])
def test_help(command):
    res = run(*command, "--help")
    assert res.returncode == 0 and "usage: rotbeam" in res.stdout
    if command and command[0] in ("modes", "simulate", "campbell"):
        assert "--set" in res.stdout


def test_modes_json_contract(capsys):
    assert main(["modes", "--json", "--count", "6"]) == 0
    data = json.loads(capsys.readouterr().out)
    f = np.array(data["frequencies_hz"])
    assert f.size == 6 and np.all(np.diff(f) > 0)
    assert data["kinds"] == ["bending"] * 5 + ["axial"]  # {0/0/0/0}: the first axial mode is the sixth (docs/model.md)
    # the first frequency is the paper beam's, and an override changes it the physical way
    assert 59.0 < f[0] < 60.5
    assert main(["modes", "--json", "--set", "beam.length=2.0"]) == 0
    f2 = np.array(json.loads(capsys.readouterr().out)["frequencies_hz"])
    assert f2[0] == pytest.approx(f[0] / 4, rel=0.03)  # bending: f ~ 1/L^2


def test_modes_gyroscopic_and_speed(capsys):
    assert main(["modes", "--json", "--omega", "100", "--gyroscopic", "--count", "3"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["gyroscopic"] and len(data["frequencies_hz"]) == 3


def test_simulate_writes_npz_and_json(tmp_path, capsys):
    out, png = tmp_path / "r.npz", tmp_path / "r.png"
    code = main(
        [
            "simulate",
            "--law",
            "eq39",
            "--law-param",
            "psi0=2",
            "--law-param",
            "T0=2",
            "--t-end",
            "0.5",
            "--dt-out",
            "0.01",
            "--out",
            str(out),
            "--plot",
            str(png),
            "--json",
            "--set",
            "beam.elements=8",
        ]
    )
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    for key in ("tip_v_min", "tip_v_max", "wall_s", "steps"):
        assert key in summary
    data = np.load(out)
    for key in ("t", "tip_v", "tip_u", "psi", "psi_dot", "psi_ddot"):
        assert data[key].shape == (51,)
    assert summary["tip_v_min"] == pytest.approx(data["tip_v"].min())
    assert json.loads(str(data["meta"]))["config"]["beam"]["elements"] == 8
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".*"))  # atomic writes leave no temporary files


def test_campbell_plot_and_data(tmp_path, capsys):
    png, js = tmp_path / "c.png", tmp_path / "c.json"
    assert (
        main(
            [
                "campbell",
                "--omega-max",
                "200",
                "--points",
                "3",
                "--count",
                "2",
                "--out",
                str(png),
                "--data",
                str(js),
                "--set",
                "beam.elements=8",
            ]
        )
        == 0
    )
    data = json.loads(js.read_text())
    f = np.array(data["frequencies_hz"])
    assert f.shape == (3, 2) and f[-1, 0] > f[0, 0]  # geometric stiffening raises f1 with speed
    assert png.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    "args, needle",
    [
        (["simulate", "--law", "eq38", "--t-end", "-1"], "--t-end = -1.0"),
        (["simulate", "--law", "eq38", "--t-end", "1", "--dt-out", "0"], "--dt-out = 0.0"),
        (["simulate", "--law", "nope", "--t-end", "1"], "known laws"),
        (["simulate", "--law", "eq38", "--law-param", "A=-5", "--t-end", "1"], "A = -5.0"),
        (["simulate", "--law", "eq38", "--law-param", "A", "--t-end", "1"], "K=V"),
        (["modes", "--set", "beam.length=-2"], "beam.length = -2"),
        (["modes", "--set", "section.layup=[0,90]"], "section.layup"),
        (["modes", "--set", "beam.elements=0"], "beam.elements = 0"),
        (["modes", "--set", "damping.zeta=[0.5,1.0]"], "damping.zeta"),
        (["modes", "--set", "beam.lenght=1"], "beam.lenght"),
        (["modes", "--count", "0"], "--count = 0"),
        (["modes", "/nonexistent/config.yaml"], "/nonexistent/config.yaml"),
        (["campbell", "--omega-max", "nan"], "--omega-max = nan"),
        (["study", "no_such_study"], "known studies"),
        (["study", "fig4", "--samples", "1"], "--samples = 1"),
        (["report", "/nonexistent/folder"], "not a study results folder"),
        (["sensitivity", "fig4", "--samples", "1"], "--samples = 1"),
    ],
)
def test_bad_input_is_one_clear_line(args, needle):
    res = run(*args)
    assert res.returncode == 2
    assert needle in res.stderr and "Traceback" not in res.stderr


def test_sensitivity_json_contract(tiny_study, capsys):
    """The JSON holds the library's indices for the same design (samples, seed) and the intervals S +- S_conf."""
    from rotbeam_env.uq.sensitivity import study_sensitivity

    path = tiny_study()
    assert main(["sensitivity", str(path), "--samples", "4", "--seed", "5", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    lib = study_sensitivity(path, n_base=4, seed=5)
    assert data["n_evaluations"] == 4 * (3 + 2) == lib["n_evaluations"]  # Saltelli design, d = 3, no 2nd order
    assert data["variables"] == ["V3", "V5", "V6"] and data["seed"] == 5
    for q in ("peak_abs_tip_v", "rms_tip_v_after", "final_tip_v"):
        for v in ("V3", "V5", "V6"):
            d, ref = data["indices"][q][v], lib["indices"][q][v]
            for k in ("S1", "ST"):
                assert d[k] == pytest.approx(ref[k], rel=1e-12) and d[f"{k}_conf"] == pytest.approx(
                    ref[f"{k}_conf"], rel=1e-12
                )
                assert ref[f"{k}_conf"] > 0  # a real bootstrap spread, so the check below can tell the ends apart
                assert d[f"{k}_interval"] == pytest.approx(
                    [ref[k] - ref[f"{k}_conf"], ref[k] + ref[f"{k}_conf"]], rel=1e-12
                )
