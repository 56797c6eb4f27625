"""Laminate moduli and box-section constants against closed forms and the derivation in docs/model.md."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rotbeam_env.section.constants import SectionProperties, box_section, box_shear_coefficient, direct_section
from rotbeam_env.section.laminate import closed_section_wall, laminate_abd, reduced_stiffness, transformed_stiffness
from rotbeam_env.section.materials import MATERIALS, Ply, get_material

AS4 = MATERIALS["AS4/3501"]
E = 2e-3  # wall thickness of the paper's box [m]
B, H = 0.03, 0.01  # mid-line width (along y) and height (along z) [m]
LAYUPS = {"0/0/0/0": [0, 0, 0, 0], "0/90/90/0": [0, 90, 90, 0], "45/-45/-45/45": [45, -45, -45, 45]}


def printed(value: float, text: str, rel: float = 1e-3) -> bool:
    """True if value agrees with a printed number to its last digit (or to rel, if looser)."""
    mantissa = text.lower().split("e")[0]
    exponent = int(text.lower().split("e")[1]) if "e" in text.lower() else 0
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    half_unit = 0.5 * 10.0 ** (exponent - decimals)
    return abs(value - float(text)) <= max(half_unit, rel * abs(float(text)))


def box(layup, b=B, h=H, e=E, **kw):
    return box_section(width=b, height=h, wall=e, layup=layup, material="AS4/3501", **kw)


# --- ply and laminate (docs/model.md) ---------------------------------------------------------


def test_reduced_stiffness_of_a_ply_is_the_plane_stress_closed_form():
    q = reduced_stiffness(AS4)
    d = 1.0 - 0.3 * 0.3 * 9.65e9 / 144e9
    assert q[0, 0] == pytest.approx(144e9 / d, rel=1e-14)
    assert q[1, 1] == pytest.approx(9.65e9 / d, rel=1e-14)
    assert q[0, 1] == q[1, 0] == pytest.approx(0.3 * 9.65e9 / d, rel=1e-14)
    assert q[2, 2] == 4.14e9
    assert q[0, 2] == q[1, 2] == 0.0
    np.testing.assert_allclose(transformed_stiffness(q, 0.0), q, rtol=1e-14)


def test_transformed_stiffness_matches_the_stress_transformation_and_symmetries():
    q = reduced_stiffness(AS4)
    q90 = transformed_stiffness(q, 90.0)
    assert q90[0, 0] == pytest.approx(q[1, 1], rel=1e-12)
    assert q90[1, 1] == pytest.approx(q[0, 0], rel=1e-12)
    assert q90[0, 1] == pytest.approx(q[0, 1], rel=1e-12)
    assert q90[2, 2] == pytest.approx(q[2, 2], rel=1e-12)
    # Independent route: Qbar = T^-1 Q R T R^-1 (engineering shear strain, Reuter matrix R).
    angles = np.array([-75.0, -30.0, 10.0, 45.0, 120.0])
    r = np.diag([1.0, 1.0, 2.0])
    for angle, qbar in zip(angles, transformed_stiffness(q, angles)):
        c, s = math.cos(math.radians(angle)), math.sin(math.radians(angle))
        t = np.array([[c * c, s * s, 2 * c * s], [s * s, c * c, -2 * c * s], [-c * s, c * s, c * c - s * s]])
        expected = np.linalg.inv(t) @ q @ r @ t @ np.linalg.inv(r)
        np.testing.assert_allclose(qbar, expected, rtol=0, atol=1e-9 * q[0, 0])
    np.testing.assert_allclose(transformed_stiffness(q, angles + 180.0), transformed_stiffness(q, angles), atol=1e-4)
    flip = np.array([[1, 1, -1], [1, 1, -1], [-1, -1, 1]])  # -theta flips the 16, 26 couplings
    np.testing.assert_allclose(transformed_stiffness(q, -angles), transformed_stiffness(q, angles) * flip, atol=1e-4)


def test_unidirectional_laminate_has_e_star_equal_to_e1_exactly():
    # A11 - A12^2/A22 = (E1 - nu12^2 E2)/(1 - nu12 nu21) e = E1 e (docs/model.md).
    w = closed_section_wall(AS4, [0, 0, 0, 0], E)
    assert w.Abar11 == pytest.approx(144e9 * E, rel=1e-13)
    assert w.E_membrane == pytest.approx(144e9, rel=1e-13)
    assert w.E_bending == pytest.approx(144e9, rel=1e-13)
    assert w.Fbar11 == pytest.approx(144e9 * E**5 / 80, rel=1e-12)
    assert w.G_membrane == pytest.approx(4.14e9, rel=1e-13)


@pytest.mark.parametrize(
    "name, abar11, abar66, dbar11, e_star, e_bend, g_star",
    [
        ("0/0/0/0", "2.880e8", "8.280e6", "96.00", "144.00", "144.00", "4.14"),
        ("0/90/90/0", "1.5436e8", "8.280e6", "85.11", "77.18", "127.66", "4.14"),
        ("45/-45/-45/45", "3.0021e7", "7.4379e7", "10.01", "15.01", "15.01", "37.19"),
    ],
)
def test_wall_moduli_match_the_physics_table(name, abar11, abar66, dbar11, e_star, e_bend, g_star):
    w = closed_section_wall(AS4, LAYUPS[name], E)
    assert printed(w.Abar11, abar11)
    assert printed(w.Abar66, abar66)
    assert printed(w.Dbar11, dbar11)
    assert printed(w.E_membrane / 1e9, e_star)
    assert printed(w.E_bending / 1e9, e_bend)
    assert printed(w.G_membrane / 1e9, g_star)
    assert w.rho == 1389.0 and w.thickness == E


def test_symmetric_laminates_have_no_coupling_and_the_45_laminate_has_d16():
    for layup in LAYUPS.values():
        a, b, d = laminate_abd(AS4, layup, E / 4)
        assert np.abs(b).max() < 1e-9 * a[0, 0] * E
        assert abs(a[0, 2]) < 1e-9 * a[0, 0] and abs(a[1, 2]) < 1e-9 * a[0, 0]
    _, _, d = laminate_abd(AS4, LAYUPS["45/-45/-45/45"], E / 4)
    assert printed(d[0, 2], "16.9") and printed(d[1, 2], "16.9")  # docs/model.md
    # Ply order matters for D: a 90-degree ply outside is softer in axial bending.
    assert closed_section_wall(AS4, [90, 0, 0, 90], E).Dbar11 < closed_section_wall(AS4, [0, 90, 90, 0], E).Dbar11


def test_rotating_every_ply_by_180_degrees_changes_nothing():
    for layup in LAYUPS.values():
        w0 = closed_section_wall(AS4, layup, E)
        w1 = closed_section_wall(AS4, [a + 180 for a in layup], E)
        for field in ("Abar11", "Abar66", "Dbar11", "Dbar66", "Fbar11"):
            assert getattr(w1, field) == pytest.approx(getattr(w0, field), rel=1e-12)


# --- shear coefficient (docs/model.md) -----------------------------------------------------


def cowper_box(depth: float, width: float, nu: float) -> float:
    """Cowper (1966), thin-walled box of uniform wall: depth parallel to the shear force."""
    m = n = width / depth  # m = b t1/(h t) with equal walls, n = b/h
    num = 10 * (1 + nu) * (1 + 3 * m) ** 2
    den = (12 + 72 * m + 150 * m**2 + 90 * m**3) + nu * (11 + 66 * m + 135 * m**2 + 90 * m**3)
    return num / (den + 10 * n**2 * ((3 + nu) * m + 3 * m**2))


def kappa_by_contour_quadrature(b: float, h: float, n: int = 200_001) -> float:
    """kappa = I^2/(A oint S^2 ds) by walking the closed contour from the cut at z = 0."""
    side = lambda p0, p1, k: np.linspace(p0, p1, k)  # noqa: E731
    half_h, half_b = h / 2, b / 2
    k = n // 4
    ys = np.concatenate([np.full(k, half_b), side(half_b, -half_b, 2 * k)[1:], np.full(k, -half_b)[1:]])
    zs = np.concatenate([side(0, half_h, k), np.full(2 * k - 1, half_h), side(half_h, 0, k)[1:]])
    ds = np.hypot(np.diff(ys), np.diff(zs))
    ym = 0.5 * (ys[1:] + ys[:-1])
    s_nodes = np.concatenate([[0.0], np.cumsum(ym * ds)])  # S(s) = int Y ds (unit thickness)
    # Exact integral of the piecewise quadratic S^2 per segment (S linear in s on each).
    s0, s1 = s_nodes[:-1], s_nodes[1:]
    half_loop = np.sum((s0 * s0 + s0 * s1 + s1 * s1) / 3 * ds)  # upper half; lower half by symmetry
    inertia = b**3 / 6 + h * b**2 / 2
    return inertia**2 / (2 * (b + h) * 2 * half_loop)


def test_box_shear_coefficient_of_the_paper_box():
    assert box_shear_coefficient(0.03, 0.01) == pytest.approx(0.69588, abs=5e-6)
    assert box_shear_coefficient(0.028, 0.008) == pytest.approx(0.7213, abs=5e-5)
    assert cowper_box(0.03, 0.01, 0.3) == pytest.approx(0.7124, abs=5e-5)  # checks the transcription


@pytest.mark.parametrize("ratio", [0.1, 0.5, 1.0, 2.0, 3.0, 7.0, 20.0])
def test_box_shear_coefficient_equals_cowper_with_nu_zero_and_the_contour_quadrature(ratio):
    b, h = 0.01 * ratio, 0.01
    kappa = box_shear_coefficient(b, h)
    assert kappa == pytest.approx(cowper_box(b, h, 0.0), rel=1e-12)
    assert kappa == pytest.approx(kappa_by_contour_quadrature(b, h), rel=1e-6)
    assert box_shear_coefficient(5 * b, 5 * h) == pytest.approx(kappa, rel=1e-13)  # scale-free
    assert 0 < kappa < 2 * b / (2 * (b + h)) + 1e-12  # below the projected web-area value


# --- section integrals (docs/model.md) --------------------------------------------------


@pytest.mark.parametrize(
    "name, j11e, j22e, j11g",
    [
        ("0/0/0/0", "2.3040e7", "2593.92", "4.6095e5"),
        ("0/90/90/0", "1.2349e7", "1390.97", "4.6095e5"),
        ("45/-45/-45/45", "2.4017e6", "270.39", "4.1407e6"),
    ],
)
def test_box_section_matches_the_physics_table(name, j11e, j22e, j11g):
    s = box(LAYUPS[name])
    assert printed(s.EA, j11e) and printed(s.EI, j22e) and printed(s.GAs, j11g)
    assert printed(s.rhoA, "0.22224")
    # Printed 2.500e-5 omits the flanges' own rho 2 h e^3/12 (+0.08 %); the formula of §3.1 has it.
    assert printed(s.rhoI, "2.500e-5", rel=1e-3)
    assert s.rhoI == pytest.approx(1389 * (E * (2 * B**3 / 12 + 2 * H * (B / 2) ** 2) + 2 * H * E**3 / 12), rel=1e-13)
    assert not s.euler_bernoulli


def test_outer_dimension_alternative_matches_the_physics_table():
    s = box(LAYUPS["0/0/0/0"], b=0.028, h=0.008)
    assert printed(s.EA, "2.0736e7") and printed(s.EI, "1958.4") and printed(s.GAs, "4.3002e5")
    assert printed(s.rhoA, "0.20002") and printed(s.rhoI, "1.9e-5")


def ply_wise_brute_force(layup, power, b=B, h=H, e=E, n_s=4000, n_per_ply=40):
    """int E y^power dA over the four wall strips on a midpoint grid, E = Q11 - Q12^2/Q22 per ply."""
    qbar = transformed_stiffness(reduced_stiffness(AS4), np.asarray(layup, float))
    e_ply = qbar[:, 0, 0] - qbar[:, 0, 1] ** 2 / qbar[:, 1, 1]
    t = e / len(layup)
    n = (np.arange(len(layup) * n_per_ply) + 0.5) * (t / n_per_ply) - e / 2  # inner to outer
    modulus = np.repeat(e_ply, n_per_ply)
    total = 0.0
    for length, y_of in (
        (b, lambda s, n: s + 0 * n),  # webs at z = +-h/2: y = Y, dZ/ds = 0
        (h, lambda s, n: b / 2 + n + 0 * s),  # flanges at Y = +-b/2: y = Y - n dZ/ds, n outward
    ):
        s = (np.arange(n_s) + 0.5) * (length / n_s) - length / 2
        y = y_of(s[:, None], n[None, :])
        total += 2 * np.sum(modulus[None, :] * y**power) * (length / n_s) * (t / n_per_ply)
    return total


@pytest.mark.parametrize("name", ["0/0/0/0", "45/-45/-45/45"])
def test_section_integrals_equal_a_brute_force_integration_for_homogeneous_walls(name):
    # Through-thickness homogeneous in Q11, Q12, Q22: laminate and ply-wise condensation agree.
    s = box(LAYUPS[name])
    assert s.EA == pytest.approx(ply_wise_brute_force(LAYUPS[name], 0), rel=1e-10)
    assert s.EI == pytest.approx(ply_wise_brute_force(LAYUPS[name], 2), rel=1e-6)
    assert s.EI4 == pytest.approx(ply_wise_brute_force(LAYUPS[name], 4), rel=1e-6)


def test_cross_ply_j33e_is_close_to_the_ply_wise_brute_force():
    # The laminate-level condensation (A12, D12, F12 of the whole wall) is stiffer than condensing
    # each ply alone by about 0.5 % for {0/90/90/0}; the geometry is the same.
    s = box(LAYUPS["0/90/90/0"])
    for power, value in ((0, s.EA), (2, s.EI), (4, s.EI4)):
        brute = ply_wise_brute_force(LAYUPS["0/90/90/0"], power)
        assert brute < value < 1.01 * brute


def test_quartic_section_terms_have_their_closed_forms():
    s = box(LAYUPS["0/0/0/0"])
    c = B / 2
    assert s.EI4 == pytest.approx(
        144e9 * (E * (2 * B**5 / 80 + 2 * H * c**4) + 2 * H * (6 * c**2 * E**3 / 12 + E**5 / 80)), rel=1e-12
    )
    kappa = box_shear_coefficient(B, H)
    assert s.GI == pytest.approx(kappa * 4.14e9 * s.rhoI / 1389, rel=1e-12)


def test_section_scalings_and_given_shear_coefficient():
    s1, s2 = box(LAYUPS["0/90/90/0"]), box(LAYUPS["0/90/90/0"], e=2 * E)
    assert s2.EA == pytest.approx(2 * s1.EA, rel=1e-13)
    assert s2.GAs == pytest.approx(2 * s1.GAs, rel=1e-13)
    assert s2.rhoA == pytest.approx(2 * s1.rhoA, rel=1e-13)
    rotated = box([a + 180 for a in LAYUPS["45/-45/-45/45"]])
    for field in (f.name for f in dataclasses.fields(SectionProperties)):
        assert getattr(rotated, field) == pytest.approx(getattr(box(LAYUPS["45/-45/-45/45"]), field), rel=1e-12)
    s = box(LAYUPS["0/0/0/0"], shear_coefficient=0.75)
    assert s.GAs == pytest.approx(0.75 * 4.14e9 * E * 2 * (B + H), rel=1e-13)
    same_ply = box_section(
        width=B, height=H, wall=E, layup=[0] * 4, material=dict(E1=144e9, E2=9.65e9, G12=4.14e9, nu12=0.3, rho=1389)
    )
    assert same_ply == box(LAYUPS["0/0/0/0"])


def test_direct_section_and_euler_bernoulli_limit():
    s = direct_section(EA=1e7, EI=1e3, GAs=math.inf, rhoA=0.2, rhoI=0)
    assert s.euler_bernoulli and s.EI4 == 0.0 and s.GI == 0.0 and s.rhoI == 0.0
    assert isinstance(s.EA, float)


# --- validation ------------------------------------------------------------------------------


def test_ply_rejects_inadmissible_constants():
    good = dict(E1=144e9, E2=9.65e9, G12=4.14e9, nu12=0.3, rho=1389.0)
    with pytest.raises(ValueError, match=r"^ply\.E1 = -3\.0 is not admissible: must be a finite number > 0$"):
        Ply(**{**good, "E1": -3.0})
    for key, bad in (("E2", 0.0), ("G12", math.nan), ("rho", math.inf), ("nu12", -0.1)):
        with pytest.raises(ValueError, match=rf"ply\.{key} = {bad}"):
            Ply(**{**good, key: bad})
    with pytest.raises(ValueError, match=r"ply\.nu12 = 4\.0 is not admissible: .*sqrt\(E1/E2\) = 3\.86"):
        Ply(**{**good, "nu12": 4.0})


def test_get_material_by_name_and_by_mapping():
    assert get_material("AS4/3501") is AS4
    assert get_material(AS4) is AS4
    with pytest.raises(ValueError, match=r"material = 'T300' is not admissible: .*\['AS4/3501'\]"):
        get_material("T300")
    with pytest.raises(ValueError, match=r"unknown: \['E3'\], missing: \['rho'\]"):
        get_material(dict(E1=1e9, E2=1e9, G12=1e9, nu12=0.3, E3=1.0))
    with pytest.raises(ValueError, match=r"section\.material: ply\.G12 = -1"):
        get_material(dict(E1=1e9, E2=1e9, G12=-1, nu12=0.3, rho=1.0), key="section.material")
    with pytest.raises(ValueError, match=r"section\.material = 'XYZ' is not admissible"):
        box_section(width=B, height=H, wall=E, layup=[0, 0], material="XYZ")


@pytest.mark.parametrize(
    "kwargs, pattern",
    [
        (dict(layup=[0, 90]), r"section\.layup = \[0\.0, 90\.0\] is not admissible: must be symmetric"),
        (dict(layup=[]), r"section\.layup = \[\] is not admissible: must be a non-empty"),
        (dict(layup=[0, math.nan, 0]), r"section\.layup = \[0\.0, nan, 0\.0\] is not admissible: .*finite"),
        (dict(wall=-0.002), r"section\.wall = -0\.002 is not admissible: must be a finite number > 0"),
        (dict(wall=0.01), r"section\.wall = 0\.01 is not admissible: .*\(0, 0\.01\) m"),
        (dict(width=math.inf), r"section\.width = inf is not admissible"),
        (dict(height=0), r"section\.height = 0 is not admissible"),
        (dict(shear_coefficient=0.0), r"section\.shear_coefficient = 0\.0 is not admissible"),
        (dict(shear_coefficient=math.inf), r"section\.shear_coefficient = inf is not admissible"),
    ],
)
def test_box_section_rejects_bad_input_naming_key_and_value(kwargs, pattern):
    args = dict(width=B, height=H, wall=E, layup=[0, 0, 0, 0], material="AS4/3501") | kwargs
    with pytest.raises(ValueError, match=pattern):
        box_section(**args)


def test_section_properties_reject_inadmissible_values():
    good = dict(EA=1e7, EI=1e3, EI4=0.0, GAs=1e6, GI=0.0, rhoA=0.2, rhoI=1e-5)
    with pytest.raises(ValueError, match=r"^section\.EA = 0 is not admissible: must be a finite number > 0$"):
        SectionProperties(**{**good, "EA": 0})
    for key, bad in (
        ("EI", math.inf),
        ("rhoA", -1.0),
        ("GAs", math.nan),
        ("GAs", 0.0),
        ("rhoI", -1e-9),
        ("EI4", math.inf),
        ("GI", -1.0),
    ):
        with pytest.raises(ValueError, match=rf"section\.{key} = {bad} is not admissible"):
            SectionProperties(**{**good, key: bad})
    with pytest.raises(ValueError, match=r"section\.EA = abc"):
        direct_section(EA="abc", EI=1.0, GAs=1.0, rhoA=1.0, rhoI=0.0)


# --- batches (a vector env's per-sample sections) ----------------------------------------------


def test_a_batch_of_sections_equals_one_section_per_sample_exactly():
    """box_section broadcast over arrays gives bit for bit what one call per sample gives, for the
    ply moduli and the geometry varied together (a cross-ply layup, so that every ply term counts)."""
    rng = np.random.default_rng(3)
    S = 7
    E1 = AS4.E1 * rng.uniform(0.8, 1.2, S)
    G12 = AS4.G12 * rng.uniform(0.8, 1.2, S)
    b = B * rng.uniform(0.9, 1.1, S)
    wall = E * rng.uniform(0.5, 1.5, S)
    mat = {"E1": E1, "E2": AS4.E2, "G12": G12, "nu12": AS4.nu12, "rho": AS4.rho}
    batch = box_section(width=b, height=H, wall=wall, layup=[0, 90, 90, 0], material=mat)
    for i in range(S):
        one = box_section(
            width=float(b[i]),
            height=H,
            wall=float(wall[i]),
            layup=[0, 90, 90, 0],
            material={**mat, "E1": float(E1[i]), "G12": float(G12[i])},
        )
        for f in dataclasses.fields(SectionProperties):
            assert getattr(batch, f.name).shape == (S,)
            assert getattr(batch, f.name)[i] == getattr(one, f.name), f.name


def test_a_batch_names_the_first_inadmissible_sample():
    mat = {"E1": np.array([AS4.E1, -1.0, 0.0]), "E2": AS4.E2, "G12": AS4.G12, "nu12": AS4.nu12, "rho": AS4.rho}
    with pytest.raises(ValueError, match=r"section\.material: ply\.E1 = -1\.0 \(sample 1\) is not admissible"):
        box_section(width=B, height=H, wall=E, layup=[0, 0], material=mat)
    with pytest.raises(ValueError, match=r"section\.wall = 0\.02 \(sample 2\) is not admissible: .*\(0, 0\.01\) m"):
        box(LAYUPS["0/0/0/0"], e=np.array([E, E, 0.02]))
    with pytest.raises(ValueError, match=r"ply\.nu12 = 0\.3 \(sample 1\) is not admissible: .*sqrt\(E1/E2\)"):
        Ply(E1=np.array([AS4.E1, 0.05 * AS4.E2]), E2=AS4.E2, G12=AS4.G12, nu12=0.3, rho=AS4.rho)
    with pytest.raises(ValueError, match=r"ply\.nu12 = 5\.0 \(sample 1\) is not admissible: .*= 3\.86"):
        Ply(E1=AS4.E1, E2=AS4.E2, G12=AS4.G12, nu12=np.array([0.3, 5.0]), rho=AS4.rho)
