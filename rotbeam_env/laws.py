"""Prescribed hub rotation laws psi(t) (Eqs. 38-39 and alternatives), batched over law parameters."""

from __future__ import annotations

import abc
import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

_SIDES = ("right", "left")
# Admissibility rules: name -> (predicate on finite values, text for the error message).
_RULES: dict[str, tuple[Callable[[np.ndarray], np.ndarray], str]] = {
    "positive": (lambda v: v > 0, "a finite number > 0"),
    "finite": (lambda v: np.ones_like(v, dtype=bool), "a finite number"),
}


def reached(t: np.ndarray, t0, side: str) -> np.ndarray:
    """One-sided step H(t - t0) as a bool array of t's shape: True where t > t0, and at t == t0
    True from the right (side="right"), False from the left (side="left").

    The one-sided limits of a piecewise law at its switch times (`Law.evaluate`'s `side`) are
    built from it: a law whose acceleration jumps at t0 sums terms `c * reached(t, t0, side)`.
    `side` is not validated here (Law.evaluate does it)."""
    return t >= t0 if side == "right" else t > t0


class Law(abc.ABC):
    """A batch of B hub rotation laws; every parameter is a read-only float array of shape (B,)."""

    __slots__ = ()
    name: ClassVar[str]
    param_names: ClassVar[tuple[str, ...]]
    rules: ClassVar[tuple[str, ...]]  # one rule of _RULES per parameter
    options: ClassVar[tuple[str, ...]] = ()  # non-batched keyword options (e.g. eq39 variant)

    def __post_init__(self) -> None:
        values = {}
        for p in self.param_names:
            raw = getattr(self, p)
            try:
                v = np.asarray(raw, dtype=float)
            except (TypeError, ValueError):
                raise ValueError(self._bad(p, raw, p)) from None
            if v.ndim > 1:
                raise ValueError(
                    f"law {self.name}: {p} must be a scalar or a 1-D array of shape (B,), got shape {v.shape}"
                )
            values[p] = np.atleast_1d(v)
        try:
            shape = np.broadcast_shapes(*(v.shape for v in values.values()))
        except ValueError:
            shapes = ", ".join(f"{p}: {v.shape}" for p, v in values.items())
            raise ValueError(f"law {self.name}: parameter shapes do not broadcast to one batch ({shapes})") from None
        if shape[0] < 1:
            raise ValueError(f"law {self.name}: the batch must hold at least one sample, got B = 0")
        for p, rule in zip(self.param_names, self.rules):
            v = np.array(np.broadcast_to(values[p], shape))
            ok, _ = _RULES[rule]
            bad = np.flatnonzero(~np.isfinite(v) | ~ok(np.where(np.isfinite(v), v, 0.0)))
            if bad.size:
                i = bad[0]
                label = p if v.size == 1 else f"{p}[{i}]"
                raise ValueError(self._bad(p, float(v[i]), label))
            v.flags.writeable = False
            object.__setattr__(self, p, v)

    @classmethod
    def trusted(cls, **params) -> Law:
        """A law from parameters already of shape (B,) and admissible, without validation (the hot
        path of a controlled plant that builds one `hold` law per control interval)."""
        obj = object.__new__(cls)
        for p in cls.param_names:
            object.__setattr__(obj, p, params[p])
        for p in cls.options:
            object.__setattr__(obj, p, params.get(p, getattr(cls, p)))
        return obj

    def _bad(self, p: str, value, label: str) -> str:
        rule = _RULES[self.rules[self.param_names.index(p)]][1]
        return f"law {self.name}: {label} = {value!r} is not admissible: must be {rule}"

    @property
    def batch_size(self) -> int:
        """Number of samples B in the batch."""
        return int(getattr(self, self.param_names[0]).shape[0])

    def params(self) -> dict[str, np.ndarray]:
        """Copies of the batched parameters, each of shape (B,), keyed by `param_names`."""
        return {p: getattr(self, p).copy() for p in self.param_names}

    def take(self, index) -> Law:
        """The same law restricted to `index` (int, slice, integer array or boolean mask of shape (B,))."""
        return dataclasses.replace(self, **{p: np.atleast_1d(getattr(self, p)[index]) for p in self.param_names})

    def evaluate(self, t, side: str = "right") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Hub angle and its rates at time t.

        t: time [s], scalar or array broadcastable with (B,) (per-sample times of shape (B,); a time grid
        of shape (n_t, 1) gives outputs of shape (n_t, B)).
        side: "right" = limit from the piece starting at t, "left" = from the piece ending at t; the two
        differ only where psi_ddot jumps (at a breakpoint, or at t = 0).
        Returns psi [rad], psi_dot [rad/s], psi_ddot [rad/s^2], each of shape broadcast(t, (B,)), (B,) usually.
        For t < 0 the hub is at rest at psi = 0.
        """
        if side not in _SIDES:
            raise ValueError(f"side = {side!r} is not admissible: must be one of {_SIDES}")
        t = np.asarray(t, dtype=float)
        shape = np.broadcast_shapes(t.shape, (self.batch_size,))
        return self._evaluate(np.broadcast_to(t, shape), side)

    def rates(self, t: float, side: str) -> tuple[np.ndarray, np.ndarray]:
        """psi' [rad/s] and psi'' [rad/s^2], each (B,), at one time t [s] (the integrator's hot path:
        `side` is not validated)."""
        _, w, a = self._evaluate(np.full(self.batch_size, float(t)), side)
        return np.ascontiguousarray(w, dtype=float), np.ascontiguousarray(a, dtype=float)

    @abc.abstractmethod
    def _evaluate(self, t: np.ndarray, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Kernel of `evaluate`; t already has the broadcast shape (..., B)."""

    @abc.abstractmethod
    def breakpoints(self) -> np.ndarray:
        """Times > 0 [s] where psi_ddot or one of its derivatives jumps, shape (B, k), sorted per sample."""

    @abc.abstractmethod
    def end_of_manoeuvre(self) -> np.ndarray:
        """Time [s] after which the hub is at rest, shape (B,); inf if it keeps turning."""


def bang_bang(t: np.ndarray, A, T, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(psi, psi', psi'') of psi'' = +A on [0, T/2), -A on [T/2, T), 0 after, at times t: sums of
    one-sided ramps, psi'' = A [H(t) - 2 H(t - T/2) + H(t - T)] integrated twice, t held at T after."""
    h = 0.5 * T
    tc = np.clip(t, 0.0, T)
    r = np.maximum(tc - h, 0.0)
    psi = 0.5 * A * (tc**2 - 2.0 * r**2)
    psi_dot = A * (tc - 2.0 * r)
    steps = reached(t, 0.0, side) * 1.0 - 2.0 * reached(t, h, side) + reached(t, T, side)
    return psi, psi_dot, A * steps


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class StepAcceleration(Law):
    """Eq. 38: psi_ddot = +A on [0, 2), -A on [2, 4), 0 after (psi_dot is the angular velocity); psi(4) = 4A."""

    name: ClassVar[str] = "eq38"
    param_names: ClassVar[tuple[str, ...]] = ("A",)
    rules: ClassVar[tuple[str, ...]] = ("positive",)
    A: np.ndarray  # acceleration magnitude [rad/s^2], (B,)

    def _evaluate(self, t, side):
        return bang_bang(t, self.A, 4.0, side)

    def breakpoints(self):
        return np.tile([2.0, 4.0], (self.batch_size, 1))

    def end_of_manoeuvre(self):
        return np.full(self.batch_size, 4.0)


class _RestToRest(Law):
    """A smooth formula on [0, T] (T = `_duration()`), the hub at rest before 0 and at psi(T) after T."""

    __slots__ = ()

    @abc.abstractmethod
    def _duration(self) -> np.ndarray:
        """Length T [s] of the manoeuvre, shape (B,)."""

    @abc.abstractmethod
    def _formula(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(psi, psi_dot, psi_ddot) of the formula on [0, T], and the exact psi(T); t has shape (..., B)."""

    def _evaluate(self, t, side):
        T = self._duration()
        psi, psi_dot, psi_ddot, psi_end = self._formula(np.clip(t, 0.0, T))
        inside = (t >= 0.0) & (t < T)  # psi_dot(T) = 0 exactly, not the formula's rounding
        active = reached(t, 0.0, side) & ~reached(t, T, side)
        psi = np.where(t > T, psi_end, np.where(t < 0.0, 0.0, psi))
        return psi, np.where(inside, psi_dot, 0.0), np.where(active, psi_ddot, 0.0)

    def breakpoints(self):
        return self._duration()[:, None].copy()

    def end_of_manoeuvre(self):
        return self._duration().copy()


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class BangBang(Law):
    """Rest-to-rest in T: psi_ddot = +A on [0, T/2), -A on [T/2, T), 0 after, A = 4 psi0 / T^2 (the
    minimum-time slew at that acceleration); psi(T) = psi0."""

    name: ClassVar[str] = "bangbang"
    param_names: ClassVar[tuple[str, ...]] = ("psi0", "T")
    rules: ClassVar[tuple[str, ...]] = ("positive", "positive")
    psi0: np.ndarray  # slew angle [rad], (B,)
    T: np.ndarray  # manoeuvre time [s], (B,)

    def _evaluate(self, t, side):
        return bang_bang(t, 4.0 * self.psi0 / self.T**2, self.T, side)

    def breakpoints(self):
        return np.stack([0.5 * self.T, self.T], -1)

    def end_of_manoeuvre(self):
        return self.T.copy()


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SmoothRule(_RestToRest):
    """Eq. 39: psi_dot = (psi0 pi / 2 T0) [sin(pi t/T0) - sin(2 pi t/T0)/2].

    variant "printed": on [0, T0], then rest at psi0 (psi_ddot jumps by psi0 pi^2/T0^2 at T0);
    variant "periodic2T": on [0, 2 T0] (out and back, C2 at 2 T0), then rest at psi = 0.
    """

    name: ClassVar[str] = "eq39"
    param_names: ClassVar[tuple[str, ...]] = ("psi0", "T0")
    rules: ClassVar[tuple[str, ...]] = ("positive", "positive")
    options: ClassVar[tuple[str, ...]] = ("variant",)
    variants: ClassVar[tuple[str, ...]] = ("printed", "periodic2T")
    psi0: np.ndarray  # spread angle [rad], (B,)
    T0: np.ndarray  # positioning time [s], (B,)
    variant: str = "printed"

    def __post_init__(self) -> None:
        if self.variant not in self.variants:
            raise ValueError(f"law eq39: variant = {self.variant!r} is not admissible: must be one of {self.variants}")
        Law.__post_init__(self)

    def _duration(self):
        return self.T0 if self.variant == "printed" else 2.0 * self.T0

    def _formula(self, t):
        a = np.pi * t / self.T0
        psi = 0.5 * self.psi0 * ((1.0 - np.cos(a)) - 0.25 * (1.0 - np.cos(2.0 * a)))
        psi_dot = self.psi0 * np.pi / (2.0 * self.T0) * (np.sin(a) - 0.5 * np.sin(2.0 * a))
        psi_ddot = self.psi0 * np.pi**2 / (2.0 * self.T0**2) * (np.cos(a) - np.cos(2.0 * a))
        return psi, psi_dot, psi_ddot, self.psi0 if self.variant == "printed" else 0.0 * self.psi0


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class Cycloidal(_RestToRest):
    """Cycloidal rest-to-rest motion (alternative to Eq. 39): psi = psi0 [t/T0 - sin(2 pi t/T0)/(2 pi)] on [0, T0]."""

    name: ClassVar[str] = "cycloidal"
    param_names: ClassVar[tuple[str, ...]] = ("psi0", "T0")
    rules: ClassVar[tuple[str, ...]] = ("positive", "positive")
    psi0: np.ndarray  # spread angle [rad], (B,)
    T0: np.ndarray  # positioning time [s], (B,)

    def _duration(self):
        return self.T0

    def _formula(self, t):
        a = 2.0 * np.pi * t / self.T0
        psi = self.psi0 * (t / self.T0 - np.sin(a) / (2.0 * np.pi))
        psi_dot = self.psi0 / self.T0 * (1.0 - np.cos(a))
        psi_ddot = 2.0 * np.pi * self.psi0 / self.T0**2 * np.sin(a)
        return psi, psi_dot, psi_ddot, self.psi0


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class SpinUp(Law):
    """Kane, Ryan & Banerjee (1987) spin-up: psi_ddot = (omega_s/t_s)(1 - cos(2 pi t/t_s)) on [0, t_s], then omega_s.

    The breakpoint t_s is where the spin-up ends (psi_ddot and its first derivative are continuous there,
    the second derivative jumps).
    """

    name: ClassVar[str] = "spinup"
    param_names: ClassVar[tuple[str, ...]] = ("omega_s", "t_s")
    rules: ClassVar[tuple[str, ...]] = ("positive", "positive")
    omega_s: np.ndarray  # final angular speed [rad/s], (B,)
    t_s: np.ndarray  # spin-up time [s], (B,)

    def _evaluate(self, t, side):
        w, ts = self.omega_s, self.t_s
        tc = np.clip(t, 0.0, ts)
        a = 2.0 * np.pi * tc / ts
        k = ts / (2.0 * np.pi)
        after = np.maximum(t - ts, 0.0)
        psi = w / ts * (0.5 * tc**2 + k**2 * (np.cos(a) - 1.0)) + w * after
        psi_dot = np.where(t > 0.0, w / ts * (tc - k * np.sin(a)), 0.0)
        psi_dot = np.where(t >= ts, w, psi_dot)
        active = reached(t, 0.0, side) & ~reached(t, ts, side)
        return psi, psi_dot, np.where(active, w / ts * (1.0 - np.cos(a)), 0.0)

    def breakpoints(self):
        return self.t_s[:, None].copy()

    def end_of_manoeuvre(self):
        return np.full(self.batch_size, np.inf)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ConstantSpeed(Law):
    """Constant speed from t = 0: psi = omega t (starting a beam at rest this way is a start-up shock)."""

    name: ClassVar[str] = "constant"
    param_names: ClassVar[tuple[str, ...]] = ("omega",)
    rules: ClassVar[tuple[str, ...]] = ("finite",)
    omega: np.ndarray  # angular speed [rad/s], (B,), any sign

    def _evaluate(self, t, side):
        psi = self.omega * np.maximum(t, 0.0)
        return psi, self.omega * reached(t, 0.0, side), np.zeros_like(psi)

    def breakpoints(self):
        return np.empty((self.batch_size, 0))

    def end_of_manoeuvre(self):
        return np.full(self.batch_size, np.inf)


@dataclass(frozen=True, slots=True, kw_only=True, eq=False)
class ConstantAcceleration(Law):
    """Zero-order hold of the hub acceleration from t0 on: psi = psi0 + omega0 (t - t0) + accel (t - t0)^2 / 2.

    The law of one control interval of a controlled manoeuvre: the integrator switches to a new
    one at every interval (Stepper.set_law), so psi and psi' stay continuous and psi'' jumps
    exactly at the interval boundaries. The same polynomial holds before t0 (it is not queried there).
    """

    name: ClassVar[str] = "hold"
    param_names: ClassVar[tuple[str, ...]] = ("psi0", "omega0", "accel", "t0")
    rules: ClassVar[tuple[str, ...]] = ("finite", "finite", "finite", "finite")
    psi0: np.ndarray  # hub angle at t0 [rad], (B,)
    omega0: np.ndarray  # hub rate at t0 [rad/s]
    accel: np.ndarray  # held hub acceleration [rad/s^2]
    t0: np.ndarray  # start of the interval [s]

    def _evaluate(self, t, side):
        tau = t - self.t0
        return (
            self.psi0 + self.omega0 * tau + 0.5 * self.accel * tau**2,
            self.omega0 + self.accel * tau,
            np.broadcast_to(self.accel, np.shape(tau)).copy(),
        )

    def rates(self, t, side):
        return self.omega0 + self.accel * (t - self.t0), self.accel.copy()

    def breakpoints(self):
        return np.empty((self.batch_size, 0))

    def end_of_manoeuvre(self):
        return np.where(self.accel == 0, np.where(self.omega0 == 0, self.t0, np.inf), np.inf)


LAWS: dict[str, type[Law]] = {
    c.name: c for c in (StepAcceleration, BangBang, SmoothRule, Cycloidal, SpinUp, ConstantSpeed, ConstantAcceleration)
}


def make_law(name: str, **params) -> Law:
    """Build the law `name` (one of `LAWS`) from its parameters (scalars or arrays of shape (B,)) and options."""
    if name not in LAWS:
        raise ValueError(f"unknown rotation law {name!r}: known laws are {sorted(LAWS)}")
    cls = LAWS[name]
    allowed = cls.param_names + cls.options
    for p in params:
        if p not in allowed:
            raise ValueError(f"law {name}: unknown parameter {p!r}: expected {allowed}")
    for p in cls.param_names:
        if p not in params:
            raise ValueError(f"law {name}: missing parameter {p!r}: expected {cls.param_names}")
    return cls(**params)


def law_from_spec(name: str, params: dict, batch_size: int | None = None) -> Law:
    """Build the law `name` from a parameter dict, broadcasting every parameter to shape (batch_size,).

    Options (e.g. eq39 `variant`) are passed through unchanged; batch_size None keeps the parameters' own batch.
    """
    if batch_size is None:
        return make_law(name, **params)
    if int(batch_size) < 1:
        raise ValueError(f"law {name}: batch_size = {batch_size!r} is not admissible: must be an integer >= 1")
    options = LAWS[name].options if name in LAWS else ()
    batched = {}
    for p, v in params.items():
        if p in options:
            batched[p] = v
            continue
        try:
            v = np.atleast_1d(np.asarray(v, dtype=float))
        except (TypeError, ValueError):  # let the law's own validation word the error
            batched[p] = v
            continue
        if v.ndim != 1 or v.shape[0] not in (1, batch_size):
            raise ValueError(f"law {name}: {p} has shape {v.shape}, cannot broadcast to batch_size = {batch_size}")
        batched[p] = np.broadcast_to(v, (batch_size,))
    return make_law(name, **batched)
