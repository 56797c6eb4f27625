"""Parsing of the K=V lists of the command line: --law-param and --set take several pairs, and a
K=V that argparse would read as the CONFIG positional is refused instead of silently ignored."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

from rotbeam_env.cli import main
from rotbeam_env.resources import config_path

FAST = ["--set", "beam.elements=4"]  # a coarse mesh: these tests are about the arguments


def _simulate(tmp_path, capsys, *law_args, name="r.npz"):
    out = tmp_path / name
    code = main(
        [
            "simulate",
            "--law",
            "cycloidal",
            *law_args,
            "--t-end",
            "0.4",
            "--dt-out",
            "0.01",
            "--out",
            str(out),
            "--json",
            *FAST,
        ]
    )
    assert code == 0, capsys.readouterr().err
    summary = json.loads(capsys.readouterr().out)
    with np.load(out) as z:
        return summary, z["psi"].copy()


def test_law_param_takes_several_pairs_after_one_flag(tmp_path, capsys):
    """Cycloidal rest-to-rest: psi(T0) = psi0 and at rest after; both pairs differ from the defaults
    (psi0 = 2, T0 = 2), so a dropped pair shows."""
    summary, psi = _simulate(tmp_path, capsys, "--law-param", "psi0=0.5", "T0=0.3")
    assert summary["law_params"] == {"psi0": 0.5, "T0": 0.3}
    t = np.arange(psi.size) * 0.01
    np.testing.assert_allclose(psi[t >= 0.3], 0.5, rtol=1e-12)
    assert psi[t < 0.3].max() < 0.5


def test_repeated_flag_and_one_list_are_the_same_run(tmp_path, capsys):
    a, psi_a = _simulate(tmp_path, capsys, "--law-param", "psi0=0.5", "T0=0.3", name="a.npz")
    b, psi_b = _simulate(tmp_path, capsys, "--law-param", "T0=0.3", "--law-param", "psi0=0.5", name="b.npz")
    assert a["law_params"] == b["law_params"]
    np.testing.assert_array_equal(psi_a, psi_b)


@pytest.mark.parametrize(
    "argv, needles",
    [
        # a pair after another option lands on the CONFIG positional: refused, not read as a file name
        (
            ["simulate", "--law", "eq39", "--law-param", "psi0=2", "--t-end", "1", "T0=2"],
            ["'T0=2'", "K=V pair", "--law-param"],
        ),
        (["modes", "beam.length=2"], ["'beam.length=2'", "K=V pair", "--set"]),
        (["campbell", "--omega-max", "10", "beam.length=2"], ["'beam.length=2'", "K=V pair"]),
        # a config file after a K=V list is taken into the list: refused with the way out
        (
            ["simulate", "--law", "eq39", "--t-end", "1", "--law-param", "psi0=2", "paper.yaml"],
            ["--law-param 'paper.yaml' is not of the form K=V", "config file goes before"],
        ),
        (["modes", "--set", "beam.elements=4", "paper.yaml"], ["--set 'paper.yaml' is not of the form K=V"]),
        # one key twice is ambiguous
        (
            ["simulate", "--law", "eq39", "--t-end", "1", "--law-param", "psi0=2", "psi0=3"],
            ["--law-param psi0 is given twice"],
        ),
        (["modes", "--set", "beam.elements=4", "beam.elements=5"], ["--set beam.elements is given twice"]),
        (
            ["simulate", "--law", "eq39", "--t-end", "1", "--law-param", "psi0=two"],
            ["--law-param psi0 = 'two' is not a number"],
        ),
    ],
)
def test_ambiguous_pairs_are_one_clear_error(argv, needles, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("rotbeam: error:") and len(err.strip().splitlines()) == 1, err
    for needle in needles:
        assert needle in err, (needle, err)


def test_set_takes_several_pairs(capsys):
    """Bending frequencies scale as 1/L^2: the second pair of one --set list is applied."""

    def first(*args):
        assert main(["modes", "--json", "--count", "1", *args]) == 0
        return json.loads(capsys.readouterr().out)["frequencies_hz"][0]

    one_list = first("--set", "beam.elements=6", "beam.length=2.0")
    two_flags = first("--set", "beam.elements=6", "--set", "beam.length=2.0")
    assert one_list == two_flags
    assert one_list == pytest.approx(first("--set", "beam.elements=6") / 4, rel=0.03)


def test_a_config_file_with_equals_in_its_name_is_a_config(tmp_path, capsys):
    cfg = tmp_path / "beam=paper.yaml"
    shutil.copy(config_path("paper.yaml"), cfg)
    assert main(["modes", str(cfg), "--json", "--count", "1", *FAST]) == 0
    from_file = json.loads(capsys.readouterr().out)["frequencies_hz"][0]
    assert main(["modes", "--json", "--count", "1", *FAST]) == 0
    assert from_file == json.loads(capsys.readouterr().out)["frequencies_hz"][0]
