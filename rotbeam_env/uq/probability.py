"""Maximum-entropy probability model of the six uncertain parameters V1..V6 (Eqs. 33-34) and its samplers."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from scipy import stats
from scipy.stats import qmc

# Paper's variables: name -> (physical parameter, unit, maximum-entropy law).
VARIABLES: dict[str, tuple[str, str, str]] = {
    "V1": ("k_v", "N/m", "gamma"),
    "V2": ("k_theta", "N m/rad", "gamma"),
    "V3": ("alpha", "rad", "uniform"),
    "V4": ("A", "rad/s^2 (law amplitude)", "uniform"),
    "V5": ("T0", "s", "uniform"),
    "V6": ("psi0", "rad", "uniform"),
}
LAWS = ("gamma", "uniform")
METHODS = ("mc", "lhs", "sobol")
DELTA_MAX = 1.0 / math.sqrt(3.0)  # Soize's 1x1 bound sqrt((n+1)/(n+5)) at n = 1; also uniform support positivity
_TOL = 1e-12  # relative slack on the closed bound delta <= 1/sqrt(3) (rounding of user-computed 1/sqrt(3))


def _check_name(name) -> str:
    if name not in VARIABLES:
        raise ValueError(f"unknown variable name {name!r}: valid names are {', '.join(VARIABLES)}")
    return name


def _as_float(name: str, what: str, value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} {what} = {value!r} is not a number") from None


def _check_mean(name: str, mean) -> float:
    m = _as_float(name, "mean", mean)
    if name == "V3":
        if not (math.isfinite(m) and m != 0.0):
            raise ValueError(f"{name} mean = {mean!r} is not admissible: {name} mean must be a finite nonzero number")
    elif not (math.isfinite(m) and m > 0.0):
        raise ValueError(f"{name} mean = {mean!r} is not admissible: {name} mean must be a finite number > 0")
    return m


@dataclass(frozen=True, slots=True, kw_only=True)
class RandomVariable:
    """One random parameter V_i with mean `mean` (unit of the parameter, see VARIABLES) and dispersion `delta` = std/|mean|.

    law "gamma" (Eq. 33, V1, V2): shape 1/delta^2, scale delta^2 * mean; admissible 0 < delta <= 1/sqrt(3).
    law "uniform" (Eq. 34, V3..V6): on mean * (1 -+ sqrt(3) delta); admissible 0 <= delta < 1/sqrt(3).
    `law=None` selects the paper's law for `name`; a law other than the paper's raises ValueError.
    """

    name: str
    mean: float
    delta: float
    law: Literal["gamma", "uniform"] | None = None

    def __post_init__(self) -> None:
        name = _check_name(self.name)
        paper_law = VARIABLES[name][2]
        law = paper_law if self.law is None else self.law
        if law not in LAWS:
            raise ValueError(f"{name} law = {law!r} is not admissible: valid laws are {', '.join(LAWS)}")
        if law != paper_law:
            raise ValueError(
                f"{name} law = {law!r} is not admissible: the maximum-entropy law of {name} "
                f"({VARIABLES[name][0]}) is {paper_law!r}"
            )
        mean = _check_mean(name, self.mean)
        delta = _as_float(name, "dispersion", self.delta)
        if law == "gamma":
            ok = 0.0 < delta <= DELTA_MAX * (1.0 + _TOL)
            rule = f"gamma law needs 0 < delta <= 1/sqrt(3) = {DELTA_MAX:.4f}"
        else:
            ok = 0.0 <= delta < DELTA_MAX
            rule = f"uniform law needs 0 <= delta < 1/sqrt(3) = {DELTA_MAX:.4f}"
        if not ok:  # also catches NaN
            raise ValueError(f"{name} dispersion = {self.delta!r} is not admissible: {rule}")
        object.__setattr__(self, "law", law)
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "delta", delta)

    @property
    def std(self) -> float:
        """Standard deviation delta * |mean| (unit of the parameter)."""
        return self.delta * abs(self.mean)

    @property
    def gamma_shape_scale(self) -> tuple[float, float]:
        """Gamma parameters (shape 1/delta^2 [-], scale delta^2 * mean [unit of V]) of Eq. 33."""
        if self.law != "gamma":
            raise ValueError(f"{self.name} has law {self.law!r}, not 'gamma'")
        return 1.0 / self.delta**2, self.delta**2 * self.mean

    @property
    def bounds(self) -> tuple[float, float]:
        """Support (low, high) of the uniform law of Eq. 34, low <= high (also for a negative V3 mean)."""
        if self.law != "uniform":
            raise ValueError(f"{self.name} has law {self.law!r}, not 'uniform'")
        a = self.mean * (1.0 - math.sqrt(3.0) * self.delta)
        b = self.mean * (1.0 + math.sqrt(3.0) * self.delta)
        return min(a, b), max(a, b)

    def _frozen(self):
        if self.law == "gamma":
            k, s = self.gamma_shape_scale
            return stats.gamma(k, scale=s)
        low, high = self.bounds
        return stats.uniform(loc=low, scale=high - low)

    def pdf(self, v) -> np.ndarray:
        """Density (Eq. 33 or 34) at v (any shape, unit of V) -> same shape [1/unit of V]."""
        return self._frozen().pdf(np.asarray(v, dtype=float))

    def ppf(self, u) -> np.ndarray:
        """Inverse CDF at probabilities u in [0, 1] (any shape) -> values of the same shape (unit of V)."""
        u = np.asarray(u, dtype=float)
        if self.law == "uniform":
            low, high = self.bounds
            return low + u * (high - low)
        return self._frozen().ppf(u)

    def draw(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """n plain Monte Carlo draws (rng.gamma / rng.uniform) -> (n,) (unit of V)."""
        if self.law == "gamma":
            k, s = self.gamma_shape_scale
            return rng.gamma(k, s, size=n)
        low, high = self.bounds
        return rng.uniform(low, high, size=n)


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
        raise ValueError(f"sample size n = {n!r} is not admissible: n must be an integer >= 2")
    return int(n)


def _check_rng(rng) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng = {rng!r} is not a numpy Generator: pass np.random.default_rng(seed)")
    return rng


@dataclass(frozen=True, slots=True, kw_only=True)
class ProbabilityModel:
    """Independent random variables `random` plus deterministic variables `fixed` (name -> value at its mean).

    Columns of every sample array follow `names`: the union of both groups in canonical order V1..V6.
    """

    random: tuple[RandomVariable, ...] = ()
    fixed: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        rvs = tuple(self.random)
        for rv in rvs:
            if not isinstance(rv, RandomVariable):
                raise ValueError(f"random entry {rv!r} is not a RandomVariable")
        fixed = {}
        for name, value in dict(self.fixed).items():
            fixed[_check_name(name)] = _check_mean(name, value)
        seen = [rv.name for rv in rvs] + list(fixed)
        dup = sorted({s for s in seen if seen.count(s) > 1})
        if dup:
            raise ValueError(f"variables {', '.join(dup)} given more than once (random and/or fixed)")
        if not seen:
            raise ValueError("the probability model holds no variable: give at least one of " + ", ".join(VARIABLES))
        order = {k: i for i, k in enumerate(VARIABLES)}
        object.__setattr__(self, "random", tuple(sorted(rvs, key=lambda rv: order[rv.name])))
        object.__setattr__(self, "fixed", dict(sorted(fixed.items(), key=lambda kv: order[kv[0]])))

    @classmethod
    def from_spec(cls, spec: Mapping[str, Mapping]) -> ProbabilityModel:
        """Build from {"V1": {"mean": 9.216e10, "delta": 0.05}, "V4": {"mean": 2.0}, ...}.

        An entry with "delta" is random (optional "law" must be the paper's); one without "delta" is fixed at "mean".
        """
        if not isinstance(spec, Mapping):
            raise ValueError(f"probability spec = {spec!r} is not a mapping of variable name -> {{mean, delta}}")
        rvs, fixed = [], {}
        for name, entry in spec.items():
            _check_name(name)
            if not isinstance(entry, Mapping) or "mean" not in entry:
                raise ValueError(f"{name} spec = {entry!r} is not admissible: needs a mapping with a 'mean' key")
            extra = set(entry) - {"mean", "delta", "law"}
            if extra:
                raise ValueError(f"{name} spec has unknown keys {sorted(extra)}: valid keys are mean, delta, law")
            if entry.get("delta") is None:
                fixed[name] = entry["mean"]
            else:
                rvs.append(RandomVariable(name=name, mean=entry["mean"], delta=entry["delta"], law=entry.get("law")))
        return cls(random=tuple(rvs), fixed=fixed)

    @property
    def names(self) -> tuple[str, ...]:
        """Column names, canonical order V1..V6."""
        return tuple(k for k in VARIABLES if k in self._index)

    @property
    def n_vars(self) -> int:
        return len(self.random) + len(self.fixed)

    @property
    def _index(self) -> dict[str, RandomVariable | float]:
        d: dict[str, RandomVariable | float] = {rv.name: rv for rv in self.random}
        d.update(self.fixed)
        return d

    @property
    def random_names(self) -> tuple[str, ...]:
        return tuple(rv.name for rv in self.random)

    def means(self) -> np.ndarray:
        """Mean model (n_vars,) in the order of `names` (units of the parameters)."""
        idx = self._index
        return np.array([v.mean if isinstance(v, RandomVariable) else v for v in (idx[k] for k in self.names)])

    def from_unit(self, u) -> np.ndarray:
        """Inverse-CDF transform of unit-hypercube points u (n, n_vars) in [0, 1] -> samples (n, n_vars).

        Column j of u drives variable names[j]; columns of fixed variables are ignored (value = mean).
        """
        u = np.asarray(u, dtype=float)
        if u.ndim != 2 or u.shape[1] != self.n_vars:
            raise ValueError(f"u shape = {u.shape} is not admissible: needs (n, n_vars) = (n, {self.n_vars})")
        if not np.all((u >= 0.0) & (u <= 1.0)):
            raise ValueError("u is not admissible: all unit-hypercube coordinates must lie in [0, 1]")
        out = np.empty_like(u)
        idx = self._index
        for j, name in enumerate(self.names):
            v = idx[name]
            out[:, j] = v.ppf(u[:, j]) if isinstance(v, RandomVariable) else v
        return out

    def sample(self, n: int, rng: np.random.Generator, method: str = "mc") -> np.ndarray:
        """n samples (n, n_vars), columns ordered as `names` (units of the parameters).

        method "mc": rng.gamma / rng.uniform; "lhs": Latin hypercube; "sobol": scrambled Sobol (n a power of two).
        "lhs" and "sobol" are scipy.stats.qmc designs seeded from rng and mapped through `from_unit`.
        """
        n = _check_n(n)
        rng = _check_rng(rng)
        if method not in METHODS:
            raise ValueError(f"method = {method!r} is not admissible: valid methods are {', '.join(METHODS)}")
        if method == "sobol" and n & (n - 1):
            raise ValueError(f"sample size n = {n} is not admissible for method 'sobol': n must be a power of two")
        d = len(self.random)
        cols = [j for j, name in enumerate(self.names) if name in self.random_names]
        if method == "mc":
            out = np.tile(self.means(), (n, 1))
            for j, rv in zip(cols, self.random):
                out[:, j] = rv.draw(n, rng)
            return out
        u = np.full((n, self.n_vars), 0.5)
        if d:
            if method == "lhs":
                u[:, cols] = qmc.LatinHypercube(d=d, rng=rng).random(n)
            else:
                u[:, cols] = qmc.Sobol(d=d, scramble=True, rng=rng).random_base2(int(n).bit_length() - 1)
        return self.from_unit(u)
