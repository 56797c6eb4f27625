"""Tests of the hub rotation laws (Eqs. 38-39, cycloidal, bang-bang, spin-up, constant speed; the
zero-order-hold law of the environments: test_laws_hold.py)."""

import dataclasses
import pickle

import numpy as np
import pytest
from scipy.integrate import quad

from rotbeam_env.laws import LAWS, Law, law_from_spec, make_law

# Batched cases, three samples each with distinct parameters: id -> (name, params, options).
CASES = {
    "eq38": ("eq38", {"A": [5.0, 2.0, 0.7]}, {}),
    "eq39": ("eq39", {"psi0": [2.0, 1.0, 3.0], "T0": [2.0, 1.3, 2.7]}, {}),
    "eq39_periodic2T": ("eq39", {"psi0": [2.0, 0.4, 3.0], "T0": [2.0, 0.9, 1.7]}, {"variant": "periodic2T"}),
    "cycloidal": ("cycloidal", {"psi0": [2.0, 1.5, 0.3], "T0": [2.0, 3.1, 0.8]}, {}),
    "bangbang": ("bangbang", {"psi0": [2.0, 0.5, 1.2], "T": [2.4, 1.0, 1.7]}, {}),
    "spinup": ("spinup", {"omega_s": [6.0, 2.0, 10.0], "t_s": [15.0, 3.0, 1.5]}, {}),
    "constant": ("constant", {"omega": [1.0, -2.0, 0.5]}, {}),
}


def build(case):
    name, params, options = CASES[case]
    return make_law(name, **params, **options)


def single(case, i):
    """Sample i of a case, built from scalar parameters."""
    name, params, options = CASES[case]
    return make_law(name, **{p: v[i] for p, v in params.items()}, **options)


def horizon(law):
    """A time past every breakpoint and the end of the manoeuvre, per batch [s]."""
    ends = np.concatenate([law.breakpoints().ravel(), law.end_of_manoeuvre(), [1.0]])
    return float(np.max(ends[np.isfinite(ends)])) + 2.0


def smooth_grid(law, n=4001, gap=1e-3):
    """Times (n, 1) and a mask (n, B) of points at least `gap` from 0 and every breakpoint."""
    t = np.linspace(-1.0, horizon(law), n)[:, None]
    kinks = np.concatenate([np.zeros((law.batch_size, 1)), law.breakpoints()], axis=1)  # (B, k + 1)
    far = np.min(np.abs(t[:, :, None] - kinks[None]), axis=2) > gap
    return t, far


@pytest.mark.parametrize("case", CASES)
def test_rates_are_time_derivatives(case):
    law = build(case)
    t, far = smooth_grid(law)
    h = 1e-5
    psi_p, dot_p, _ = law.evaluate(t + h)
    psi_m, dot_m, _ = law.evaluate(t - h)
    _, psi_dot, psi_ddot = law.evaluate(t)
    for fd, exact in (((psi_p - psi_m) / (2 * h), psi_dot), ((dot_p - dot_m) / (2 * h), psi_ddot)):
        scale = np.max(np.abs(exact)) + 1e-300
        np.testing.assert_allclose(fd[far], exact[far], rtol=1e-6, atol=1e-6 * scale)
    assert np.max(np.abs(psi_ddot)) > 0 or case == "constant"


@pytest.mark.parametrize("case", ["eq39", "eq39_periodic2T", "cycloidal"])
def test_reaches_psi0_at_rest_at_T0(case):
    law = build(case)
    p = law.params()
    for side in ("left", "right"):
        psi, psi_dot, _ = law.evaluate(p["T0"], side=side)
        np.testing.assert_allclose(psi, p["psi0"], rtol=1e-14)
        np.testing.assert_allclose(psi_dot, 0.0, atol=1e-14)


def test_eq38_values():
    law = build("eq38")
    A = law.params()["A"]
    np.testing.assert_allclose(law.evaluate(4.0)[0], 4.0 * A, rtol=1e-15)
    np.testing.assert_allclose(law.evaluate(2.0)[1], 2.0 * A, rtol=1e-15)
    np.testing.assert_allclose(law.evaluate(1.0)[0], 0.5 * A, rtol=1e-15)
    np.testing.assert_allclose(law.evaluate(3.0)[0], 3.5 * A, rtol=1e-15)
    t = np.linspace(0.0, 6.0, 6001)[:, None]
    np.testing.assert_allclose(law.evaluate(t)[1].max(axis=0), 2.0 * A, rtol=1e-15)
    np.testing.assert_array_equal(law.evaluate(t)[1].argmax(axis=0), 2000)
    np.testing.assert_allclose(law.evaluate(10.0)[0], 4.0 * A, rtol=1e-15)


def test_eq38_paper_numbers():
    psi, psi_dot, _ = make_law("eq38", A=5.0).evaluate(np.array([4.0]))
    assert psi[0] == pytest.approx(20.0) and make_law("eq38", A=5.0).evaluate(2.0)[1][0] == pytest.approx(10.0)


def test_eq39_peak_speed():
    law = build("eq39")
    p = law.params()
    peak = 3.0 * np.sqrt(3.0) / 8.0 * np.pi * p["psi0"] / p["T0"]
    np.testing.assert_allclose(law.evaluate(2.0 * p["T0"] / 3.0)[1], peak, rtol=1e-14)
    t = np.linspace(0.0, 1.0, 30001)[:, None] * p["T0"]
    dense = law.evaluate(t)[1]
    assert np.all(dense <= peak * (1 + 1e-14))
    np.testing.assert_allclose(dense.max(axis=0), peak, rtol=1e-8)
    assert make_law("eq39", psi0=2.0, T0=2.0).evaluate(4.0 / 3.0)[1][0] == pytest.approx(2.0405, abs=1e-4)


def test_eq39_acceleration_jump_at_T0():
    law = build("eq39")
    p = law.params()
    jump = -p["psi0"] * np.pi**2 / p["T0"] ** 2
    np.testing.assert_allclose(law.evaluate(p["T0"], side="left")[2], jump, rtol=1e-14)
    np.testing.assert_array_equal(law.evaluate(p["T0"], side="right")[2], 0.0)
    # The periodic variant goes on through T0 with the same formula and no jump.
    per = make_law("eq39", **p, variant="periodic2T")
    for side in ("left", "right"):
        np.testing.assert_allclose(per.evaluate(p["T0"], side=side)[2], jump, rtol=1e-14)
    np.testing.assert_allclose(per.evaluate(2 * p["T0"])[0], 0.0, atol=1e-15)


@pytest.mark.parametrize("case", CASES)
def test_psi_and_psi_dot_continuous_at_breakpoints(case):
    law = build(case)
    kinks = np.concatenate([np.zeros((law.batch_size, 1)), law.breakpoints()], axis=1)
    eps = 1e-9
    for j, b in enumerate(kinks.T):
        before, after = law.evaluate(b - eps), law.evaluate(b + eps)
        orders = (0,) if (case, j) == ("constant", 0) else (0, 1)  # constant speed jumps to omega at t = 0
        for k in orders:
            scale = 1.0 + np.abs(law.evaluate(b)[k + 1])  # the next derivative bounds the change
            assert np.all(np.abs(after[k] - before[k]) <= 10 * eps * scale), (case, k, b)
        for side in ("left", "right"):
            for k in orders:
                np.testing.assert_allclose(law.evaluate(b, side=side)[k], law.evaluate(b)[k], atol=1e-15)


@pytest.mark.parametrize("case", CASES)
def test_left_and_right_limits(case):
    law = build(case)
    kinks = np.concatenate([np.zeros((law.batch_size, 1)), law.breakpoints()], axis=1)
    eps = 1e-10
    for b in kinks.T:
        for side, t_near in (("left", b - eps), ("right", b + eps)):
            near = law.evaluate(t_near)[2]
            scale = 1.0 + np.max(np.abs(near))
            np.testing.assert_allclose(law.evaluate(b, side=side)[2], near, atol=1e-7 * scale)
    # Away from breakpoints the two sides agree exactly.
    t, far = smooth_grid(law, n=301)
    for k in range(3):
        np.testing.assert_array_equal(law.evaluate(t, "left")[k][far], law.evaluate(t, "right")[k][far])


def test_left_and_right_differ_at_jumps():
    eq38 = make_law("eq38", A=[5.0, 1.0])
    np.testing.assert_array_equal(eq38.evaluate(2.0, "left")[2], [5.0, 1.0])
    np.testing.assert_array_equal(eq38.evaluate(2.0, "right")[2], [-5.0, -1.0])
    np.testing.assert_array_equal(eq38.evaluate(4.0, "left")[2], [-5.0, -1.0])
    np.testing.assert_array_equal(eq38.evaluate(4.0, "right")[2], [0.0, 0.0])
    np.testing.assert_array_equal(eq38.evaluate(0.0, "left")[2], [0.0, 0.0])
    np.testing.assert_array_equal(eq38.evaluate(0.0, "right")[2], [5.0, 1.0])
    const = make_law("constant", omega=3.0)
    assert const.evaluate(0.0, "left")[1][0] == 0.0 and const.evaluate(0.0, "right")[1][0] == 3.0


@pytest.mark.parametrize("case", CASES)
def test_integrals_of_rates(case):
    law = build(case)
    for i in range(law.batch_size):
        one = law.take(i)
        kinks = np.concatenate([[0.0], one.breakpoints()[0]])
        for t in np.linspace(0.0, horizon(law), 7)[1:]:
            edges = np.concatenate([kinks[kinks < t], [t]])
            pieces = list(zip(edges[:-1], edges[1:]))
            ddot = sum(
                quad(lambda s, one=one: one.evaluate(s)[2][0], a, b, epsabs=1e-12, epsrel=1e-11)[0] for a, b in pieces
            )
            dot = sum(
                quad(lambda s, one=one: one.evaluate(s)[1][0], a, b, epsabs=1e-12, epsrel=1e-11)[0] for a, b in pieces
            )
            psi, psi_dot, _ = one.evaluate(t)
            start = one.evaluate(0.0, side="right")[1][0]  # 0, except for the constant-speed start-up shock
            assert start + ddot == pytest.approx(psi_dot[0], rel=1e-9, abs=1e-10), (case, i, t)
            assert dot == pytest.approx(psi[0], rel=1e-9, abs=1e-10), (case, i, t)


@pytest.mark.parametrize("case", CASES)
def test_batch_equals_loop_of_singles(case):
    law = build(case)
    B = law.batch_size
    bp = law.breakpoints()
    last = bp[:, -1] if bp.shape[1] else np.ones(B)
    times = [last * np.array([0.3, 1.0, 1.7]), *bp.T, last * 0.45, last + 1.0, np.zeros(B), np.full(B, -0.5)]
    for ti in times:
        for side in ("left", "right"):
            batched = law.evaluate(ti, side=side)
            for i in range(B):
                for lone in (single(case, i), law.take(i)):
                    got = lone.evaluate(ti[i], side=side)
                    for k in range(3):
                        np.testing.assert_allclose(batched[k][i], got[k][0], rtol=1e-14, atol=1e-300)
    for i in range(B):
        np.testing.assert_array_equal(law.breakpoints()[i], single(case, i).breakpoints()[0])
        np.testing.assert_array_equal(law.end_of_manoeuvre()[i], single(case, i).end_of_manoeuvre()[0])


@pytest.mark.parametrize("case", CASES)
def test_rest_before_start_and_after_end(case):
    law = build(case)
    for v in law.evaluate(np.array([-3.0, -1e-12, -1.0])[: law.batch_size]):
        np.testing.assert_array_equal(v, 0.0)
    end = law.end_of_manoeuvre()
    if np.all(np.isfinite(end)):
        at_end, later = law.evaluate(end, side="right"), law.evaluate(end + 5.0)
        np.testing.assert_array_equal(at_end[0], later[0])
        for k in (1, 2):
            np.testing.assert_array_equal(later[k], 0.0)
            np.testing.assert_array_equal(at_end[k], 0.0)


def test_spinup_and_constant_keep_turning():
    spin = build("spinup")
    p = spin.params()
    psi, psi_dot, psi_ddot = spin.evaluate(p["t_s"] + 10.0)
    np.testing.assert_allclose(psi, p["omega_s"] * (p["t_s"] / 2 + 10.0), rtol=1e-14)
    np.testing.assert_array_equal(psi_dot, p["omega_s"])
    np.testing.assert_array_equal(psi_ddot, 0.0)
    np.testing.assert_allclose(spin.evaluate(p["t_s"] / 2)[2], 2 * p["omega_s"] / p["t_s"], rtol=1e-14)
    const = build("constant")
    np.testing.assert_allclose(const.evaluate(2.5)[0], 2.5 * const.params()["omega"], rtol=1e-15)
    assert np.all(np.isinf(spin.end_of_manoeuvre())) and np.all(np.isinf(const.end_of_manoeuvre()))


def test_breakpoints_shapes():
    expect = {
        "eq38": lambda p: [[2.0, 4.0]] * 3,
        "eq39": lambda p: p["T0"][:, None],
        "eq39_periodic2T": lambda p: 2 * p["T0"][:, None],
        "cycloidal": lambda p: p["T0"][:, None],
        "spinup": lambda p: p["t_s"][:, None],
        "constant": lambda p: np.empty((3, 0)),
    }
    for case, f in expect.items():
        law = build(case)
        bp = law.breakpoints()
        assert bp.shape == np.shape(f(law.params())), case
        np.testing.assert_array_equal(bp, f(law.params()))
        assert np.all(bp > 0) and np.all(np.diff(bp, axis=1) > 0)
    np.testing.assert_array_equal(build("eq38").end_of_manoeuvre(), 4.0)


def test_shapes_take_and_immutability():
    law = build("eq39_periodic2T")
    assert isinstance(law, Law) and law.batch_size == 3
    assert law.param_names == ("psi0", "T0") and set(law.params()) == {"psi0", "T0"}
    assert law.evaluate(1.0)[0].shape == (3,)
    assert all(v.shape == (5, 3) for v in law.evaluate(np.linspace(0, 1, 5)[:, None]))
    sub = law.take(np.array([True, False, True]))
    assert type(sub) is type(law) and sub.variant == "periodic2T" and sub.batch_size == 2
    np.testing.assert_array_equal(sub.params()["T0"], [2.0, 1.7])
    np.testing.assert_array_equal(law.take([2, 0]).params()["psi0"], [3.0, 2.0])
    assert law.take(1).batch_size == 1 and law.take(slice(1, None)).batch_size == 2
    assert make_law("eq38", A=5.0).params()["A"].shape == (1,)
    with pytest.raises(dataclasses.FrozenInstanceError):
        law.T0 = np.ones(3)
    with pytest.raises(ValueError):
        law.T0[0] = 5.0
    law.params()["T0"][0] = 99.0  # params() hands out copies
    assert law.T0[0] == 2.0
    back = pickle.loads(pickle.dumps(law))
    np.testing.assert_array_equal(back.evaluate(1.0)[1], law.evaluate(1.0)[1])


def test_law_from_spec_broadcasts():
    law = law_from_spec("eq39", {"psi0": 2.0, "T0": [1.5], "variant": "periodic2T"}, batch_size=4)
    assert law.batch_size == 4 and law.variant == "periodic2T"
    np.testing.assert_array_equal(law.params()["T0"], np.full(4, 1.5))
    assert law_from_spec("eq38", {"A": [1.0, 2.0]}).batch_size == 2
    with pytest.raises(ValueError, match="A has shape \\(2,\\), cannot broadcast to batch_size = 3"):
        law_from_spec("eq38", {"A": [1.0, 2.0]}, batch_size=3)
    with pytest.raises(ValueError, match="batch_size = 0"):
        law_from_spec("eq38", {"A": 1.0}, batch_size=0)


@pytest.mark.parametrize(
    ("name", "params", "message"),
    [
        (
            "eq99",
            {},
            "unknown rotation law 'eq99': known laws are \\['bangbang', 'constant', 'cycloidal', 'eq38', 'eq39', 'hold', 'spinup'\\]",
        ),
        ("eq39", {"psi0": 1.0, "T0": -1.0}, "law eq39: T0 = -1.0 is not admissible: must be a finite number > 0"),
        ("eq39", {"psi0": 1.0}, "law eq39: missing parameter 'T0'"),
        ("eq39", {"psi0": 1.0, "T0": 1.0, "T": 2.0}, "law eq39: unknown parameter 'T'"),
        ("eq39", {"psi0": 1.0, "T0": 1.0, "variant": "full"}, "law eq39: variant = 'full' is not admissible"),
        ("eq38", {"A": 0.0}, "law eq38: A = 0.0 is not admissible: must be a finite number > 0"),
        ("eq38", {"A": [1.0, np.nan]}, "law eq38: A\\[1\\] = nan is not admissible"),
        ("eq38", {"A": "fast"}, "law eq38: A = 'fast' is not admissible"),
        ("eq38", {"A": [[1.0]]}, "law eq38: A must be a scalar or a 1-D array"),
        ("eq38", {"A": []}, "at least one sample"),
        ("cycloidal", {"psi0": [1.0, 2.0], "T0": [1.0, 2.0, 3.0]}, "parameter shapes do not broadcast"),
        (
            "spinup",
            {"omega_s": 6.0, "t_s": np.inf},
            "law spinup: t_s = inf is not admissible: must be a finite number > 0",
        ),
        ("constant", {"omega": -np.inf}, "law constant: omega = -inf is not admissible: must be a finite number"),
    ],
)
def test_bad_input_messages(name, params, message):
    with pytest.raises(ValueError, match=message):
        make_law(name, **params)


def test_bad_evaluate_arguments():
    law = build("eq38")
    with pytest.raises(ValueError, match="side = 'middle' is not admissible"):
        law.evaluate(1.0, side="middle")
    with pytest.raises(ValueError):
        law.evaluate(np.ones(2))
    assert make_law("constant", omega=-2.0).evaluate(1.0)[0][0] == -2.0  # negative speed is admissible
    assert sorted(LAWS) == ["bangbang", "constant", "cycloidal", "eq38", "eq39", "hold", "spinup"]


@pytest.mark.parametrize(
    "name, params",
    [
        ("eq38", {"A": [5.0, 2.0]}),
        ("eq39", {"psi0": [0.6, 0.3], "T0": [0.2, 0.15]}),
        ("cycloidal", {"psi0": [0.6, 0.3], "T0": [0.2, 0.15]}),
        ("spinup", {"omega_s": [6.0, 1.0], "t_s": [15.0, 2.0]}),
        ("constant", {"omega": [3.0, -1.0]}),
        ("hold", {"psi0": [0.1, 0.0], "omega0": [2.0, -1.0], "accel": [0.5, 3.0], "t0": [0.0, 0.1]}),
    ],
)
def test_rates_equal_evaluate(name, params):
    """The integrator's hot-path rates (psi', psi'') at one time equal evaluate's, on both sides."""
    law = make_law(name, **params)
    for t in (0.0, 0.1, 0.15, 0.2, 1.0, 2.0, 3.5):
        for side in ("left", "right"):
            _, w, a = law.evaluate(t, side=side)
            w1, a1 = law.rates(t, side)
            np.testing.assert_allclose(w1, w, rtol=1e-14, atol=1e-15)
            np.testing.assert_allclose(a1, a, rtol=1e-14, atol=1e-15)


def test_bangbang_is_the_minimum_time_slew():
    """psi(T) = psi0 at rest, psi(T/2) = psi0/2 at the peak rate 2 psi0 / T, |psi''| = 4 psi0 / T^2; the
    one-sided accelerations at T/2 and T; psi_dot is the time derivative of psi (central differences)."""
    law = make_law("bangbang", psi0=[2.0, 0.5], T=[2.4, 1.0])
    psi0, T = np.array([2.0, 0.5]), np.array([2.4, 1.0])
    psi, w, a = law.evaluate(T)
    np.testing.assert_allclose(psi, psi0, rtol=1e-14)
    np.testing.assert_allclose(w, 0.0, atol=1e-14)
    psi, w, _ = law.evaluate(T / 2)
    np.testing.assert_allclose(psi, psi0 / 2, rtol=1e-14)
    np.testing.assert_allclose(w, 2 * psi0 / T, rtol=1e-14)
    A = 4 * psi0 / T**2
    np.testing.assert_allclose(law.evaluate(T / 2, side="left")[2], A)
    np.testing.assert_allclose(law.evaluate(T / 2, side="right")[2], -A)
    np.testing.assert_allclose(law.evaluate(T, side="left")[2], -A)
    np.testing.assert_allclose(law.evaluate(T, side="right")[2], 0.0)
    t = np.linspace(0.05, 2.3, 40)[:, None]
    d = 1e-6
    np.testing.assert_allclose(
        law.evaluate(t)[1], (law.evaluate(t + d)[0] - law.evaluate(t - d)[0]) / (2 * d), atol=1e-6
    )
    np.testing.assert_allclose(law.breakpoints(), np.stack([T / 2, T], -1))
