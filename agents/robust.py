"""Robust input-shaped bang-bang policies: the ZVDD, EI and SI shapers of agents.shaping over a frequency range.

The payload (or any plant uncertainty) moves the first bending frequency over a range
[omega_lo, omega_hi]; a shaper tuned to one frequency (ZV, ZVD) leaves a residual vibration that
grows with the frequency error. These policies shape the rest-to-rest bang-bang of
agents.policies.ShapedPolicy (base duration T0 - Ts, so the manoeuvre still ends at T0) with a
shaper made for the whole range:

- "zvdd": ZVDD tuned at the centre (omega_lo + omega_hi) / 2 (V grows as the cube of the error);
- "ei": EI tuned at the centre, its vtol the one that puts the band edges (V = vtol) at omega_lo and
  omega_hi (a root in vtol, bracketed about the undamped closed form agents.shaping.ei_vtol);
- "si": the specified-insensitivity shaper, V <= vtol (default 5 %) over the range, shortest on its grid.

The range is given explicitly (`omega_range` [rad/s]) or from the env config's nominal first
frequency omega_1 and a `ratio` rho = omega_hi / omega_lo, geometrically centred on it:
[omega_1 / sqrt(rho), omega_1 sqrt(rho)]. The damping ratio is plant.damping.zeta[0].

Measured (SlewFlexible-v1, rho = 1.6: worst V over the range 4.3 % zvdd, 6.5 % ei, 4.4 % si, at
0.69 s, 0.46 s and 0.56 s against ZVD's 0.47 s). One quiet episode (no noise, no impulse, psi* =
0.3 rad, T0 = 1.5 s), residual RMS [mm] as the ply modulus moves omega_1:

    omega_1 x    0.894   1.000   1.225   1.414
    zvd          0.33    0.43    3.40    9.49
    zvdd         0.41    0.71    0.19    3.15
    ei           0.36    0.49    0.70    6.65
    si           0.48    0.50    0.62    3.59

(x 1.414 lies outside the range. At x 1 ZVD leaves no first-mode vibration in the linear model, so
its 0.43 mm are the other modes and the terms that model leaves out.) On SlewFlexible-v1 itself,
whose random plant moves omega_1 by a few per cent only, ZVD stays the better shaper (64 held-out
episodes: residual RMS 0.67 mm against 0.84 zvdd, 1.14 ei, 1.17 si; benchmarks/mpc.py).
"""

from __future__ import annotations

import math

import numpy as np

from rotbeam_env.envs.config import EnvConfig

from .rule import RulePolicy
from .shaping import ei, ei_vtol, nominal_first_mode, residual_vibration, shaped_bangbang, si, zvdd


class RobustShapedPolicy(RulePolicy):
    """Rest-to-rest bang-bang in T0 shaped for the frequency range of the module docstring."""

    shaper_name = "zvdd"

    def __init__(
        self,
        config: EnvConfig,
        omega_range: tuple[float, float] | None = None,
        ratio: float = 1.6,
        vtol: float | None = None,
    ):
        super().__init__(config)
        self.omega1, self.zeta1 = nominal_first_mode(config)
        if omega_range is None:
            if not (math.isfinite(ratio) and ratio >= 1.0):
                raise ValueError(
                    f"ratio = {ratio!r} is not admissible: must be a finite number >= 1 (omega_hi / omega_lo)"
                )
            omega_range = (self.omega1 / math.sqrt(ratio), self.omega1 * math.sqrt(ratio))
        lo, hi = (float(v) for v in omega_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo <= hi):
            raise ValueError(f"omega_range = {omega_range!r} is not admissible: need 0 < omega_lo <= omega_hi [rad/s]")
        self.omega_range = (lo, hi)
        shortest = config.support("task.T0")[0]
        self.shaper = self.design(lo, hi, self.zeta1, vtol, shortest)
        self.vtol = float(
            residual_vibration(self.shaper, np.linspace(lo, hi, 512), self.zeta1).max()
        )  # worst V over the range
        if shortest <= self.shaper.duration:
            raise ValueError(
                f"policy {self.name!r}: the shortest manoeuvre time T0 = {shortest:.4g} s of this environment is "
                f"not longer than the {self.shaper_name} shaper ({self.shaper.duration:.4g} s for "
                f"[{lo:.4g}, {hi:.4g}] rad/s)"
            )

    def design(self, lo: float, hi: float, zeta: float, vtol: float | None, longest: float):
        """The shaper for [lo, hi] [rad/s] (it must be shorter than `longest` [s], the shortest T0)."""
        return zvdd(0.5 * (lo + hi), zeta)

    def reference(self, target, T0):
        return shaped_bangbang(target, T0, self.shaper)


class ZVDDPolicy(RobustShapedPolicy):
    """Bang-bang rest-to-rest in T0, ZVDD-shaped (a triple zero of residual vibration) at the range's centre."""

    name, shaper_name = "zvdd", "zvdd"


class EIPolicy(RobustShapedPolicy):
    """Bang-bang rest-to-rest in T0, extra-insensitive (EI) shaped: residual vibration at most V_tol over the range."""

    name, shaper_name = "ei", "ei"

    def design(self, lo, hi, zeta, vtol, longest):
        from scipy.optimize import brentq

        wc = 0.5 * (lo + hi)
        if vtol is not None:
            return ei(wc, zeta, vtol)
        # V(lo), V(hi) fall as vtol (the hump at wc) rises: the best EI has its band edges at lo, hi
        edges = lambda v: residual_vibration(ei(wc, zeta, v), np.array([lo, hi]), zeta).max() - v  # noqa: E731
        v0 = max(ei_vtol(0.5 * (hi - lo) / wc), 1e-4)  # the undamped root, the bracket's centre
        return ei(wc, zeta, brentq(edges, 0.5 * v0, min(2.0 * v0, 0.9), xtol=1e-9))


class SIPolicy(RobustShapedPolicy):
    """Bang-bang rest-to-rest in T0, specified-insensitivity shaped (a linear programme over impulse amplitudes)."""

    name, shaper_name = "si", "si"

    def design(self, lo, hi, zeta, vtol, longest):
        try:
            return si(lo, hi, zeta, 0.05 if vtol is None else vtol, max_duration=longest)
        except ValueError as err:
            raise ValueError(
                f"policy {self.name!r}: the shortest manoeuvre time T0 = {longest:.4g} s of this environment "
                f"is too short: {err}"
            ) from None
