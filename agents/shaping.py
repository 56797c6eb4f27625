"""Input shaping (Singer & Seering 1990): ZV and ZVD shapers and the shaped rest-to-rest bang-bang law.

Derivation
----------
A flexible mode of natural frequency omega and damping ratio zeta (0 <= zeta < 1), excited by
the hub acceleration, answers a unit impulse at time t_i with

    x_i(t) = (1 / omega_d) exp(-zeta omega (t - t_i)) sin(omega_d (t - t_i)),   t >= t_i,
    omega_d = omega sqrt(1 - zeta^2)   (damped frequency, damped period Td = 2 pi / omega_d).

A train of impulses A_i at t_i (t_1 = 0 < t_2 < ... < t_N) therefore leaves, for t >= t_N,

    x(t) = Im[ exp((-zeta omega + i omega_d) t) / omega_d * Z ],
    Z(omega) = sum_i A_i exp(zeta omega t_i) exp(-i omega_d t_i),

a free vibration of amplitude |Z| exp(-zeta omega t) / omega_d. The shaper must leave no
residual vibration at the tuned mode, so the constraint equations are (C, S real and imaginary
parts of Z)

    C = sum_i A_i exp(zeta omega t_i) cos(omega_d t_i) = 0,                    (1)
    S = sum_i A_i exp(zeta omega t_i) sin(omega_d t_i) = 0,                    (2)

with unit gain, sum_i A_i = 1 (the shaped command reaches the same end point), A_i > 0 and
the shortest duration t_N.

ZV (N = 2, t = [0, t_2]). (2) gives sin(omega_d t_2) = 0, the shortest t_2 = pi / omega_d = Td / 2,
so cos = -1 and (1) gives A_1 - A_2 exp(zeta omega Td / 2) = 0, i.e. A_2 / A_1 = K with

    K = exp(-zeta pi / sqrt(1 - zeta^2))      (zeta omega Td / 2 = zeta pi / sqrt(1 - zeta^2)),

and with A_1 + A_2 = 1: A = [1, K] / (1 + K) at t = [0, Td / 2].

ZVD (N = 3, t = [0, Td/2, Td]). ZV is sensitive to an error in omega: |Z| grows linearly in
the error. ZVD adds the derivatives of (1)-(2) with respect to omega (zeta fixed),

    dC/domega = sum_i A_i t_i exp(zeta omega t_i) [zeta cos(omega_d t_i) - sqrt(1 - zeta^2) sin(omega_d t_i)] = 0,
    dS/domega = sum_i A_i t_i exp(zeta omega t_i) [zeta sin(omega_d t_i) + sqrt(1 - zeta^2) cos(omega_d t_i)] = 0.

At t = [0, Td/2, Td] every sine vanishes and the cosines are [1, -1, 1], so with
k_i = exp(zeta omega t_i) = [1, 1/K, 1/K^2] these are
(1): A_1 - A_2 / K + A_3 / K^2 = 0 and (d): -A_2 (Td/2) / K + A_3 Td / K^2 = 0, i.e.
A_3 = K A_2 / 2 and A_1 = A_2 / (2K): A proportional to [1, 2K, K^2]. Unit gain:

    A = [1, 2K, K^2] / (1 + K)^2  at  t = [0, Td / 2, Td]

(the ZV shaper convolved with itself, so Z_ZVD = Z_ZV^2 has a double zero in omega).

Shaped bang-bang
----------------
The rest-to-rest minimum-time profile in time T (acceleration +a for T/2, then -a for T/2,
a = 4 psi0 / T^2) is convolved with the shaper: at the same manoeuvre time T0 the base
bang-bang lasts Tb = T0 - Ts (Ts = t_N the shaper duration) with a = 4 psi0 / Tb^2, so the
shaped command psi''(t) = sum_i A_i psi''_base(t - t_i) ends at T0 and, since sum A_i = 1,
turns the hub by psi0 and stops it (rate 0 at T0). Its peak acceleration stays <= a.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from rotbeam_env.laws import Law, reached

SHAPERS = ("none", "zv", "zvd")


@dataclass(frozen=True)
class Shaper:
    """Impulse train: amplitudes (sum 1, all > 0) at times [s] (first 0, ascending)."""

    amplitudes: tuple[float, ...]
    times: tuple[float, ...]
    name: str = "shaper"

    def __post_init__(self) -> None:
        a, t = np.asarray(self.amplitudes, float), np.asarray(self.times, float)
        if a.ndim != 1 or a.shape != t.shape or a.size == 0:
            raise ValueError(
                f"shaper {self.name}: amplitudes {self.amplitudes} and times {self.times} must be two "
                "non-empty sequences of the same length"
            )
        if not (np.all(np.isfinite(a)) and np.all(a > 0) and abs(a.sum() - 1.0) < 1e-12):
            raise ValueError(f"shaper {self.name}: amplitudes {self.amplitudes} must be > 0 and sum to 1")
        if not (np.all(np.isfinite(t)) and t[0] == 0.0 and np.all(np.diff(t) > 0)):
            raise ValueError(f"shaper {self.name}: times {self.times} must start at 0 and increase")

    @property
    def duration(self) -> float:
        """Ts = t_N [s]: how much the shaper lengthens a command."""
        return float(self.times[-1])


UNSHAPED = Shaper((1.0,), (0.0,), "none")


def _damped(omega: float, zeta: float) -> tuple[float, float]:
    """(Td [s], K [-]) of a mode: damped period and the amplitude ratio over half a period."""
    omega, zeta = float(omega), float(zeta)
    if not (math.isfinite(omega) and omega > 0):
        raise ValueError(f"omega = {omega!r} is not admissible: must be a finite number > 0 [rad/s]")
    if not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
        raise ValueError(f"zeta = {zeta!r} is not admissible: must be in [0, 1)")
    s = math.sqrt(1.0 - zeta**2)
    return 2.0 * math.pi / (omega * s), math.exp(-zeta * math.pi / s)


def zv(omega: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration shaper: [1, K] / (1 + K) at [0, Td / 2] (module docstring)."""
    Td, K = _damped(omega, zeta)
    return Shaper((1.0 / (1.0 + K), K / (1.0 + K)), (0.0, 0.5 * Td), "zv")


def zvd(omega: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration-and-derivative shaper: [1, 2K, K^2] / (1 + K)^2 at [0, Td / 2, Td]."""
    Td, K = _damped(omega, zeta)
    d = (1.0 + K) ** 2
    return Shaper((1.0 / d, 2.0 * K / d, K**2 / d), (0.0, 0.5 * Td, Td), "zvd")


def make_shaper(name: str, omega: float, zeta: float = 0.0) -> Shaper:
    """The shaper `name` (one of SHAPERS) tuned to omega [rad/s], zeta [-]."""
    if name == "none":
        return UNSHAPED
    if name == "zv":
        return zv(omega, zeta)
    if name == "zvd":
        return zvd(omega, zeta)
    raise ValueError(f"unknown shaper {name!r}: valid shapers are {SHAPERS}")


def nominal_first_mode(cfg) -> tuple[float, float]:
    """(omega_1 [rad/s], zeta_1) of the nominal plant of an EnvConfig: the first non-rotating mode
    at the mean springs and clamping angle (the same omega_1 as the environment's Core), and the
    Rayleigh damping ratio matched at that mode (plant.damping.zeta[0])."""
    from rotbeam_env.envs import randomize
    from rotbeam_env.simulate import model_from_config
    from rotbeam_env.solver.stepper import modal_system

    model = model_from_config(cfg.plant)
    m = randomize.means(cfg, model.k_auto)
    zeta = tuple(cfg.plant.damping.zeta)
    system = modal_system(model, m["hub.k_v"], m["hub.k_theta"], m["beam.clamp_angle"], zeta)
    return float(system.omega[0, 0]), float(zeta[0])


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ShapedBangBang(Law):
    """Rest-to-rest bang-bang in T0 convolved with a shaper (module docstring); psi(T0) = psi0, psi'(T0) = 0.

    Base profile of duration Tb = T0 - Ts: psi''_base = a [H(t) - 2 H(t - Tb/2) + H(t - Tb)],
    a = 4 psi0 / Tb^2; the law is sum_i A_i base(t - t_i). With the UNSHAPED shaper it is the
    plain bang-bang (+a for T0/2, -a for T0/2, a = 4 psi0 / T0^2).
    """

    name: ClassVar[str] = "shaped_bangbang"
    param_names: ClassVar[tuple[str, ...]] = ("psi0", "T0")
    rules: ClassVar[tuple[str, ...]] = ("positive", "positive")
    options: ClassVar[tuple[str, ...]] = ("shaper",)
    psi0: np.ndarray  # target angle [rad], (B,)
    T0: np.ndarray  # manoeuvre time [s], (B,), > shaper duration
    shaper: Shaper = UNSHAPED

    def __post_init__(self) -> None:
        Law.__post_init__(self)
        bad = np.flatnonzero(self.T0 <= self.shaper.duration)
        if bad.size:
            raise ValueError(
                f"shaped bang-bang ({self.shaper.name}): T0 = {float(self.T0[bad[0]])} s is not admissible: "
                f"must exceed the shaper duration {self.shaper.duration:.6g} s"
            )

    @property
    def base_duration(self) -> np.ndarray:
        return self.T0 - self.shaper.duration

    @property
    def base_accel(self) -> np.ndarray:
        """a = 4 psi0 / Tb^2 [rad/s^2], the peak acceleration."""
        return 4.0 * self.psi0 / self.base_duration**2

    def _evaluate(self, t, side):
        Tb, a = self.base_duration, self.base_accel
        psi = np.zeros(t.shape)
        rate = np.zeros(t.shape)
        acc = np.zeros(t.shape)
        for A, ti in zip(self.shaper.amplitudes, self.shaper.times):
            s = t - ti
            for c, tk in ((1.0, 0.0), (-2.0, 0.5 * Tb), (1.0, Tb)):  # ramps of the three switches
                r = np.maximum(s - tk, 0.0)
                psi = psi + A * c * 0.5 * a * r**2
                rate = rate + A * c * a * r
                acc = acc + A * c * a * reached(s, tk, side)
        done = t >= self.T0  # at rest at psi0 (not the sums' rounding)
        psi = np.where(done, self.psi0, psi)
        rate = np.where(done, 0.0, rate)
        acc = np.where(reached(t, self.T0, side), 0.0, acc)
        return psi, rate, acc

    def breakpoints(self):
        Tb = self.base_duration
        pts = [ti + f * Tb for ti in self.shaper.times for f in (0.0, 0.5, 1.0)]
        bps = np.sort(np.stack(pts, -1), -1)
        return bps[:, 1:] if bps.shape[1] > 1 else bps  # drop t = 0 (the first impulse's start)

    def end_of_manoeuvre(self):
        return self.T0.copy()


def shaped_bangbang(psi0, T0, shaper: Shaper = UNSHAPED) -> ShapedBangBang:
    """The shaped bang-bang law (batched over psi0, T0)."""
    return ShapedBangBang(psi0=psi0, T0=T0, shaper=shaper)


# -- robust shapers: ZVDD, EI and the specified-insensitivity (SI) shaper ------------------------------
def _check_zeta(zeta: float) -> float:
    zeta = float(zeta)
    if not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
        raise ValueError(f"zeta = {zeta!r} is not admissible: must be in [0, 1)")
    return zeta


def residual_vibration(shaper: Shaper, omega, zeta: float = 0.0) -> np.ndarray:
    """Percentage residual vibration V(omega) [-] (as a fraction) of a mode omega [rad/s] (any shape),
    damping ratio zeta, under `shaper`: the residual amplitude over that of one unit impulse at t_N,

        V = exp(-zeta omega t_N) sqrt(C^2 + S^2)      (C, S of Eqs. (1)-(2) of the module docstring)."""
    zeta = _check_zeta(zeta)
    w = np.asarray(omega, float)[..., None]
    a, t = np.asarray(shaper.amplitudes), np.asarray(shaper.times)
    e = a * np.exp(zeta * w * (t - t[-1]))
    wd = w * math.sqrt(1.0 - zeta**2)
    return np.hypot((e * np.cos(wd * t)).sum(-1), (e * np.sin(wd * t)).sum(-1))


def zvdd(omega: float, zeta: float = 0.0) -> Shaper:
    """Zero-vibration-derivative-derivative shaper (Singer & Seering 1990): [1, 3K, 3K^2, K^3] / (1 + K)^3
    at [0, Td/2, Td, 3 Td/2].

    Convolving two impulse trains adds their times and multiplies their amplitudes, so the residual
    vector of a convolution is the product of the factors' residual vectors (exp((zeta omega - i omega_d)
    (t_i + t_j)) factorises): Z_ZVD = Z_ZV^2 (module docstring). ZV^3 therefore has a triple zero at the
    tuned mode, Z = dZ/domega = d^2Z/domega^2 = 0, and its amplitudes are the coefficients of
    (1 + K x)^3 / (1 + K)^3 with x a half-period delay. Over a frequency error d, V grows as d^3
    (ZV: d, ZVD: d^2): the band with V <= 5 % is |omega / omega_n - 1| <= 0.20 undamped (ZVD 0.14)."""
    Td, K = _damped(omega, zeta)
    d = (1.0 + K) ** 3
    return Shaper((1.0 / d, 3.0 * K / d, 3.0 * K**2 / d, K**3 / d), (0.0, 0.5 * Td, Td, 1.5 * Td), "zvdd")


def ei(omega: float, zeta: float = 0.0, vtol: float = 0.05) -> Shaper:
    """Extra-insensitive shaper: three impulses at ZVD's times [0, Td/2, Td] that leave V = vtol (not
    0) at the tuned mode, so that V stays below vtol over a band twice as wide as ZVD's.

    With a_i = A_i exp(zeta omega_n t_i) = A_i [1, 1/K, 1/K^2]_i every sine of Eqs. (1)-(2) vanishes at
    the tuned mode and V(omega_n) = K^2 |a_1 - a_2 + a_3| / sum_i A_i. The damping-weighted amplitudes are
    made symmetric, a_1 = a_3 = alpha, a_2 = 1 - 2 alpha, so that near omega_n (theta = omega_d Td / 2)

        Z = exp(-i theta) (2 alpha cos theta + 1 - 2 alpha)     (to O(zeta d omega) in the weights),

    the undamped EI's hump, with its maximum vtol at theta = pi and zeros on either side. Unit gain,
    A = [alpha, (1 - 2 alpha) K, alpha K^2] / (alpha (1 - K)^2 + K), and V(omega_n) = vtol give

        alpha = K (K + vtol) / (4 K^2 - vtol (1 - K)^2).

    zeta = 0 (K = 1): alpha = (1 + vtol)/4, A = [(1 + vtol)/4, (1 - vtol)/2, (1 + vtol)/4], Singer &
    Seering's EI shaper, for which V = |(1 + vtol)/2 cos theta + (1 - vtol)/2| <= vtol exactly where
    cos(pi omega / omega_n) <= (3 vtol - 1)/(1 + vtol): |omega / omega_n - 1| <= 0.20 at vtol = 5 %
    (ei_band). With damping the weights change with omega, at O(zeta d omega): the hump's top moves a
    little below omega_n and exceeds vtol (by 5e-4 vtol at zeta = 0.05, vtol = 0.2), so alpha is then
    lowered (brentq) until the top itself is vtol, and V(omega_n) is a little below. (Singhose's damped
    EI also moves t_2, t_3 by curve-fitted amounts; here the times stay.)"""
    from scipy.optimize import brentq, minimize_scalar

    Td, K = _damped(omega, zeta)
    vtol = float(vtol)
    if not (math.isfinite(vtol) and 0.0 < vtol < 1.0):
        raise ValueError(f"vtol = {vtol!r} is not admissible: must be in (0, 1)")

    def make(alpha):
        d = alpha * (1.0 - K) ** 2 + K
        return Shaper((alpha / d, (1.0 - 2.0 * alpha) * K / d, alpha * K**2 / d), (0.0, 0.5 * Td, Td), "ei")

    def top(alpha):  # the hump's maximum of V minus vtol
        half = 0.5 * ei_band(vtol) * omega
        res = minimize_scalar(
            lambda w: -residual_vibration(make(alpha), w, zeta),
            bounds=(omega - half, omega + half),
            method="bounded",
            options={"xatol": 1e-10 * omega},
        )
        return -res.fun - vtol

    alpha = K * (K + vtol) / (4.0 * K**2 - vtol * (1.0 - K) ** 2)
    if not 0.0 < alpha < 0.5:
        raise ValueError(f"ei: vtol = {vtol} and zeta = {zeta} give no positive amplitudes (alpha = {alpha:.4g})")
    if zeta > 0.0 and top(alpha) > 0.0:
        alpha = brentq(top, alpha - vtol / 8.0, alpha, xtol=1e-14)
    return make(alpha)


def ei_band(vtol: float) -> float:
    """Half-width delta of the undamped EI's band, V <= vtol for |omega / omega_n - 1| <= delta (ei)."""
    return 1.0 - math.acos((3.0 * vtol - 1.0) / (1.0 + vtol)) / math.pi


def ei_vtol(delta: float) -> float:
    """The inverse of ei_band: the vtol whose undamped EI band has half-width delta, (1 - cos pi d)/(3 + cos pi d)."""
    c = math.cos(math.pi * delta)
    return (1.0 - c) / (3.0 + c)


def si(
    omega_lo: float,
    omega_hi: float,
    zeta: float = 0.0,
    vtol: float = 0.05,
    steps_per_period: int = 16,
    n_freq: int = 64,
    directions: int = 16,
    max_duration: float | None = None,
) -> Shaper:
    """Specified-insensitivity shaper (Singhose, Seering & Singer 1996): the shortest impulse train on the
    grid t_j = j tau, tau = Td(omega_hi) / steps_per_period, with V <= vtol over [omega_lo, omega_hi].

    For a fixed last time t_n = n tau the residual vector Z(omega) = sum_j A_j exp(-zeta omega (t_n - t_j))
    exp(-i omega_d t_j) (so that V = |Z|) is linear in the amplitudes, and min over A of max_m V(omega_m)
    is a linear program: |Z| <= v is imposed as Re(exp(-i phi_p) Z) <= v cos(pi / P) for P = `directions`
    angles phi_p = 2 pi p / P (then Z lies in the regular P-gon of circumradius v: |Z| <= v), at n_freq
    frequencies spread over the range, with A_j >= 0 and sum_j A_j = 1 (scipy.optimize.linprog, HiGHS).
    n grows from steps_per_period / 2 (ZV's half period at omega_hi) until the optimum v*, recomputed with the shaper's own last impulse (amplitudes below
    1e-9 of the largest dropped), is <= vtol on a grid 8 times finer than the LP's; the LP is solved at
    0.98 vtol so that V stays under vtol between its frequencies. No train is longer than max_duration
    [s] (default: four damped periods at omega_lo)."""
    from scipy.optimize import linprog

    zeta = _check_zeta(zeta)
    lo, hi, vtol = float(omega_lo), float(omega_hi), float(vtol)
    if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi):
        raise ValueError(
            f"si: the range [{omega_lo!r}, {omega_hi!r}] rad/s is not admissible: need 0 < omega_lo < omega_hi"
        )
    if not (math.isfinite(vtol) and 0.0 < vtol < 1.0):
        raise ValueError(f"vtol = {vtol!r} is not admissible: must be in (0, 1)")
    tau = _damped(hi, zeta)[0] / int(steps_per_period)
    w = np.linspace(lo, hi, int(n_freq))[:, None]
    fine = np.linspace(lo, hi, 8 * int(n_freq))
    phi = 2.0 * np.pi * np.arange(int(directions)) / int(directions)
    wd = w * math.sqrt(1.0 - zeta**2)
    # no train shorter than ZV's half period at omega_hi can zero even one frequency of the range
    longest = 4.0 * _damped(lo, zeta)[0] if max_duration is None else float(max_duration)
    for n in range(max(1, int(steps_per_period) // 2), int(np.floor(longest / tau + 1e-9)) + 1):
        t = tau * np.arange(n + 1)
        g = np.exp(-zeta * w * (t[-1] - t))  # (M, n+1)
        re, im = g * np.cos(wd * t), -g * np.sin(wd * t)
        # rows Re(exp(-i phi) Z) - v cos(pi/P) <= 0 over (frequency, direction); variables (A_0..A_n, v)
        rows = (np.cos(phi)[None, :, None] * re[:, None] + np.sin(phi)[None, :, None] * im[:, None]).reshape(-1, n + 1)
        A_ub = np.hstack([rows, -math.cos(math.pi / directions) * np.ones((rows.shape[0], 1))])
        res = linprog(
            np.r_[np.zeros(n + 1), 1.0],
            A_ub=A_ub,
            b_ub=np.zeros(rows.shape[0]),
            A_eq=np.r_[np.ones(n + 1), 0.0][None],
            b_eq=[1.0],
            bounds=[(0, None)] * (n + 2),
            method="highs",
        )
        if not res.success or res.x[-1] > 0.98 * vtol:
            continue
        a = res.x[:-1]
        keep = a > 1e-9 * a.max()
        amps, times = a[keep] / a[keep].sum(), t[keep] - t[keep][0]
        shaper = Shaper(tuple(amps), tuple(times), "si")
        if residual_vibration(shaper, fine, zeta).max() <= vtol:
            return shaper
    raise ValueError(f"si: no shaper of at most {longest:.4g} s keeps V <= {vtol} on [{lo:.4g}, {hi:.4g}] rad/s")
