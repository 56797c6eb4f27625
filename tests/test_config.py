"""Typed configuration: defaults, files, round trips, overrides and every rejected input."""

import dataclasses
import math
from pathlib import Path

import pytest
import yaml

from rotbeam_env.config import (
    BoxSection,
    Config,
    ConfigError,
    DirectSection,
    apply_overrides,
    load_config,
    section_properties,
)

CONFIGS = Path(__file__).resolve().parents[1] / "configs"
KANE_SECTION = [
    "section.type=direct",
    "section.EA=2.8e7",
    "section.EI=1.4e4",
    "section.GAs=inf",
    "section.rhoA=1.2",
    "section.rhoI=0",
]


def _leaves(d, prefix=""):
    """{dotted key: value} of a nested dict."""
    out = {}
    for k, v in d.items():
        out.update(_leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else {f"{prefix}{k}": v})
    return out


def test_defaults_are_the_papers_beam():
    c = Config()
    assert (c.beam.length, c.beam.hub_radius, c.beam.clamp_angle, c.beam.elements) == (1.0, 0.2, 0.1, 20)
    assert c.beam.length + c.beam.hub_radius == pytest.approx(1.2)
    assert isinstance(c.section, BoxSection) and c.section.type == "box"
    s = c.section
    assert (s.width, s.height, s.wall, s.layup) == (0.03, 0.01, 0.002, (0.0, 0.0, 0.0, 0.0))
    assert (s.material, s.shear_coefficient) == ("AS4/3501", "energy")
    assert (c.hub.k_v, c.hub.k_theta) == ("auto", "auto")
    assert c.damping.zeta == (0.01, 0.01)
    assert (c.model.nonlinear, c.model.strain) == (True, "corotational")
    assert (c.integrator.dt, c.integrator.rtol, c.integrator.max_iter) == ("auto", 1e-6, 8)
    assert c.beam.element_length == pytest.approx(0.05)
    assert s.ply_thickness == pytest.approx(0.5e-3)


def test_paper_yaml_equals_defaults_and_writes_every_key():
    assert load_config(CONFIGS / "paper.yaml") == Config() == load_config()
    written = yaml.safe_load((CONFIGS / "paper.yaml").read_text())
    assert set(_leaves(written)) == set(_leaves(Config().to_dict()))


def test_kane_yaml():
    c = load_config(str(CONFIGS / "kane.yaml"))
    assert isinstance(c.section, DirectSection)
    assert (c.beam.length, c.beam.hub_radius, c.beam.clamp_angle, c.beam.elements) == (10.0, 0.0, 0.0, 20)
    s = c.section
    assert (s.EA, s.EI, s.GAs, s.rhoA, s.rhoI, s.EI4, s.GI) == (2.8e7, 1.4e4, math.inf, 1.2, 0.0, 0.0, 0.0)
    # a trace of stiffness-proportional damping on the stiff modes (configs/kane.yaml says why)
    assert (c.hub.k_v, c.hub.k_theta, c.damping.zeta) == ("rigid", "rigid", (1.6e-5, 1.0e-4))
    assert c.model.strain == "corotational"
    assert c == apply_overrides(
        Config(),
        [
            *KANE_SECTION,
            "beam.length=10",
            "beam.hub_radius=0",
            "beam.clamp_angle=0",
            "hub.k_v=rigid",
            "hub.k_theta=rigid",
            "damping.zeta=[1.6e-5, 1.0e-4]",
            "model.strain=corotational",
        ],
    )


@pytest.mark.parametrize("name", ["paper.yaml", "kane.yaml"])
def test_round_trip_through_dict_and_yaml(name):
    c = load_config(CONFIGS / name)
    d = c.to_dict()
    assert Config.from_dict(d) == c
    assert Config.from_dict(yaml.safe_load(yaml.safe_dump(d))) == c
    assert all(not isinstance(v, tuple) for v in _leaves(d).values())


def test_round_trip_material_mapping_and_numbers():
    ply = {"E1": 144e9, "E2": 9.65e9, "G12": 4.14e9, "nu12": 0.3, "rho": 1389}
    c = Config.from_dict(
        {
            "section": {"material": ply, "shear_coefficient": 0.75, "layup": [45, -45, -45, 45]},
            "hub": {"k_v": 9.216e10, "k_theta": "rigid"},
            "integrator": {"dt": 1e-3},
        }
    )
    assert Config.from_dict(yaml.safe_load(yaml.safe_dump(c.to_dict()))) == c
    assert c.get("section.material.E1") == 144e9 and c.get("section.shear_coefficient") == 0.75
    hash(c)  # frozen, hashable


def test_frozen():
    with pytest.raises(dataclasses.FrozenInstanceError):
        Config().beam.length = 2.0


def test_overrides_change_exactly_the_named_keys():
    base = Config()
    items = {
        "beam.length": ("2.5", 2.5),
        "section.layup": ("[0,90,90,0]", (0.0, 90.0, 90.0, 0.0)),
        "hub.k_v": ("rigid", "rigid"),
        "model.nonlinear": ("false", False),
        "integrator.rtol": ("1e-7", 1e-7),
        "beam.elements": ("40", 40),
        "damping.zeta": ("[0.02, 0.05]", (0.02, 0.05)),
    }
    for key, (text, value) in items.items():
        c = apply_overrides(base, [f"{key}={text}"])
        assert c.get(key) == value
        before, after = _leaves(base.to_dict()), _leaves(c.to_dict())
        assert {k for k in before if before[k] != after[k]} == {key}
    assert load_config(None, ["beam.length=2.5"]).beam.length == 2.5
    assert apply_overrides(base, []) == base


def test_section_type_switch_by_overrides():
    c = apply_overrides(Config(), KANE_SECTION)
    assert isinstance(c.section, DirectSection) and c.get("section.type") == "direct"
    assert c.section.GAs == math.inf and c.beam == Config().beam
    assert apply_overrides(c, ["section.EA=3e7"]).section.EA == 3e7
    back = apply_overrides(c, ["section.type=box", "section.width=0.04"])
    assert back.section == BoxSection(width=0.04)


def test_section_properties():
    p = section_properties(Config())  # docs/model.md, {0/0/0/0}
    assert p.EA == pytest.approx(2.304e7, rel=1e-4) and p.EI == pytest.approx(2593.92, rel=1e-4)
    assert p.GAs == pytest.approx(4.6095e5, rel=1e-4) and p.rhoA == pytest.approx(0.22224, rel=1e-4)
    k = section_properties(load_config(CONFIGS / "kane.yaml").section)
    assert (k.EA, k.EI, k.GAs, k.rhoA, k.rhoI) == (2.8e7, 1.4e4, math.inf, 1.2, 0.0)


BAD = [  # (overrides, dotted key and value that the message must quote)
    (["beam.length=-1.0"], "beam.length", "-1.0"),
    (["beam.length=0"], "beam.length", "0"),
    (["beam.length=.nan"], "beam.length", "nan"),
    (["beam.length=.inf"], "beam.length", "inf"),
    (["beam.length=long"], "beam.length", "long"),
    (["beam.hub_radius=-0.2"], "beam.hub_radius", "-0.2"),
    (["beam.clamp_angle=1.6"], "beam.clamp_angle", "1.6"),
    (["beam.elements=0"], "beam.elements", "0"),
    (["beam.elements=2.5"], "beam.elements", "2.5"),
    (["beam.elements=true"], "beam.elements", "True"),
    (["section.width=0"], "section.width", "0"),
    (["section.height=-0.01"], "section.height", "-0.01"),
    (["section.wall=0"], "section.wall", "0"),
    (["section.wall=0.01"], "section.wall", "0.01"),
    (["section.layup=[0,90]"], "section.layup", "[0, 90]"),
    (["section.layup=[]"], "section.layup", "[]"),
    (["section.layup=[0,.nan,0]"], "section.layup", "nan"),
    (["section.material=Steel"], "section.material", "Steel"),
    (["section.material={E1: 1.0e+11}"], "section.material", "E1"),
    (["section.shear_coefficient=0"], "section.shear_coefficient", "0"),
    (["section.EA=2.8e7"], "section.EA", "2.8e7"),
    (["section.type=circle"], "section.type", "circle"),
    (["section.type=direct"], "section.EA", "required"),
    ([*KANE_SECTION, "section.GAs=-1"], "section.GAs", "-1"),
    ([*KANE_SECTION, "section.GAs=-inf"], "section.GAs", "-inf"),
    ([*KANE_SECTION, "section.rhoI=-1"], "section.rhoI", "-1"),
    ([*KANE_SECTION, "section.width=0.03"], "section.width", "0.03"),
    (["hub.k_v=0"], "hub.k_v", "0"),
    (["hub.k_theta=stiff"], "hub.k_theta", "stiff"),
    (["damping.zeta=[0.01, 1.0]"], "damping.zeta", "1.0"),
    (["damping.zeta=[-0.01, 0.01]"], "damping.zeta", "-0.01"),
    (["damping.zeta=[0.01]"], "damping.zeta", "[0.01]"),
    (["damping.zeta=[0.01, .nan]"], "damping.zeta", "nan"),
    (["model.nonlinear=1"], "model.nonlinear", "1"),
    (["model.strain=quadratic"], "model.strain", "quadratic"),
    (["integrator.dt=-1e-3"], "integrator.dt", "-1e-3"),
    (["integrator.rtol=1"], "integrator.rtol", "1"),
    (["integrator.max_iter=0"], "integrator.max_iter", "0"),
    (["beam.lenght=2"], "beam.lenght", "2"),
    (["solver.dt=1"], "solver.dt", "solver.dt=1"),
    (["beam.length"], "beam.length", "beam.length"),
    (["length=2"], "length", "length=2"),
    (["section.layup=[0,90"], "section.layup", "[0,90"),
]


@pytest.mark.parametrize("overrides, key, value", BAD, ids=[" ".join(o[-1:]) for o, _, _ in BAD])
def test_bad_override_raises_config_error_naming_key_and_value(overrides, key, value):
    with pytest.raises(ConfigError) as info:
        apply_overrides(Config(), overrides)
    assert key in str(info.value) and value in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize(
    "data, key, value",
    [
        ({"beam": {"length": -1.0}}, "beam.length", "-1.0"),
        ({"beam": {"elements": 2.5}}, "beam.elements", "2.5"),
        ({"beam": {"lenght": 2.0}}, "beam.lenght", "2.0"),
        ({"beams": {}}, "beams", "{}"),
        ({"section": {"type": "box", "EI": 1.0}}, "section.EI", "1.0"),
        (
            {"section": {"type": "direct", "EA": 1.0, "EI": 1.0, "GAs": 1.0, "rhoA": 1.0, "rhoI": 0, "wall": 0.002}},
            "section.wall",
            "0.002",
        ),
        ({"model": {"nonlinear": "yes"}}, "model.nonlinear", "yes"),
        ({"hub": 3}, "hub", "3"),
    ],
)
def test_bad_mapping_raises_config_error_naming_key_and_value(data, key, value):
    with pytest.raises(ConfigError) as info:
        Config.from_dict(data)
    assert key in str(info.value) and value in str(info.value)


def test_unknown_key_lists_the_valid_keys():
    with pytest.raises(ConfigError, match="length, hub_radius, clamp_angle, elements"):
        Config.from_dict({"beam": {"lenght": 2.0}})


def test_direct_validation_on_construction():
    with pytest.raises(ConfigError, match=r"beam.length = -1.0 is not admissible: must be a finite number > 0"):
        Config(beam=dataclasses.replace(Config().beam, length=-1.0))


def test_missing_or_bad_file(tmp_path):
    missing = tmp_path / "nope.yaml"
    with pytest.raises(ConfigError, match="nope.yaml"):
        load_config(missing)
    bad = tmp_path / "bad.yaml"
    bad.write_text("beam: [1, 2\n")
    with pytest.raises(ConfigError, match="bad.yaml"):
        load_config(bad)
    wrong = tmp_path / "wrong.yaml"
    wrong.write_text("beam:\n  length: -2.0\n")
    with pytest.raises(ConfigError, match=r"wrong.yaml.*beam.length = -2.0"):
        load_config(wrong)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    assert load_config(empty) == Config()


def test_get_unknown_key():
    for key in ["beam.width", "beam.type", "beam.length.x", "solver"]:
        with pytest.raises(ConfigError, match=key):
            Config().get(key)


def test_section_properties_of_a_batch_equal_one_overridden_config_per_sample():
    """The vector env's per-sample sections (config.section_properties with a batch) are those of
    one config per sample with the values set (env_config.plant_override), bit for bit."""
    import numpy as np

    from rotbeam_env.config import section_properties
    from rotbeam_env.envs.config import load_env_config, plant_override

    plant = load_env_config("slew_flexible").plant
    rng = np.random.default_rng(8)
    E1 = 144e9 * rng.uniform(0.9, 1.1, 5)
    width = 0.01 * rng.uniform(0.9, 1.1, 5)
    batch = section_properties(plant, {"section.material.E1": E1, "section.width": width})
    for i in range(5):
        one = section_properties(
            plant_override(plant_override(plant, "section.material.E1", float(E1[i])), "section.width", float(width[i]))
        )
        assert [getattr(batch, k)[i] for k in ("EA", "EI", "EI4", "GAs", "GI", "rhoA", "rhoI")] == [
            getattr(one, k) for k in ("EA", "EI", "EI4", "GAs", "GI", "rhoA", "rhoI")
        ]
    with pytest.raises(ConfigError, match=r"section\.layup: not a numeric key of section\.type = 'box'"):
        section_properties(plant, {"section.layup": np.zeros(2)})


def test_section_properties_of_a_batch_of_direct_sections():
    """A direct section (the Kane beam) with a per-sample EA: the same constants as one config per
    sample, the others repeated."""
    import numpy as np

    kane = load_config(str(CONFIGS / "kane.yaml"))
    EA = kane.section.EA * np.array([0.9, 1.0, 1.1])
    batch = section_properties(kane, {"section.EA": EA})
    for i in range(3):
        one = section_properties(apply_overrides(kane, [f"section.EA={float(EA[i])!r}"]))
        assert [getattr(batch, k)[i] for k in ("EA", "EI", "GAs", "rhoA", "rhoI")] == [
            getattr(one, k) for k in ("EA", "EI", "GAs", "rhoA", "rhoI")
        ]
