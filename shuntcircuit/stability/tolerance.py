"""Tolerance Monte Carlo: the share of as-built shunts, parts drawn within their tolerances, that pass a check.

The caller says what is drawn (:class:`PartDraws`: each part's nominal value and relative spread, and how a tree
is rebuilt from drawn values; :func:`shuntcircuit.design.trims.part_draws` makes it from a realised shunt and its
purchase options) and what passes (``check(tree) -> bool``, e.g. an exact drift-range check of the drawn circuit)
and, optionally, a figure of merit (``score(tree) -> float``). Draws are seeded and reproducible. SI units.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, fields
from types import MappingProxyType

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._io import jsonable

__all__ = ["DRAWS", "PartDraws", "MonteCarloResult", "tolerance_monte_carlo"]

DRAWS = ("uniform", "normal")
"""Draw distributions of :func:`tolerance_monte_carlo` (see :class:`PartDraws`)."""


@dataclass(frozen=True)
class PartDraws:
    """What a tolerance draw varies.

    Attributes
    ----------
    designators : tuple of str
        The drawn parts, in the column order of the draws (netlist order).
    nominal : tuple of float
        Their nominal values, SI (ohm, F, H).
    spread : tuple of float
        Their relative spread ``t`` (> 0): a part of nominal ``v`` is drawn uniform on ``[v (1 - t), v (1 + t)]``
        or normal with ``3 sigma = t v`` (not truncated).
    build : callable
        ``build(values) -> OnePort``: the tree with the parts at ``values`` (designator -> value, SI).
    draw : {"uniform", "normal"}
        The distribution.
    trims : tuple of str
        The trimmed parts among them (reported).

    Raises
    ------
    TypeError
        ``build`` is not callable.
    ValueError
        Lengths that differ, a value or spread that is not finite and > 0, or an unknown draw.
    """

    designators: tuple
    nominal: tuple
    spread: tuple
    build: Callable
    draw: str = "uniform"
    trims: tuple = ()

    def __post_init__(self):
        object.__setattr__(self, "designators", tuple(str(d) for d in self.designators))
        object.__setattr__(self, "nominal", tuple(v.positive("nominal", x) for x in self.nominal))
        object.__setattr__(self, "spread", tuple(v.positive("spread", x) for x in self.spread))
        object.__setattr__(self, "trims", tuple(self.trims))
        if not len(self.designators) == len(self.nominal) == len(self.spread):
            raise ValueError(
                f"designators, nominal and spread must have one entry per part; got {len(self.designators)}, "
                f"{len(self.nominal)}, {len(self.spread)}"
            )
        if not callable(self.build):
            raise TypeError(f"build must be a callable build(values) -> OnePort; got {self.build!r}")
        if self.draw not in DRAWS:
            raise ValueError(f"draw must be one of {', '.join(map(repr, DRAWS))}; got {self.draw!r}")


@dataclass(frozen=True)
class MonteCarloResult:
    """Result of :func:`tolerance_monte_carlo`.

    Attributes
    ----------
    n : int
        Number of draws.
    draw : {"uniform", "normal"}
        The distribution used (:class:`PartDraws`).
    yield_fraction : float
        Share of draws for which ``check`` is True.
    passes : ndarray of bool
        ``check`` per draw (read-only).
    scores : ndarray of float
        ``score`` per draw (read-only; NaN without ``score``).
    score_mean, score_std : float
        Mean and sample standard deviation of the finite scores.
    score_p5, score_p50, score_p95 : float
        5th, 50th and 95th percentiles of the finite scores (linear interpolation).
    worst_index : int
        The worst draw: the lowest score (highest with ``higher_is_better=False``); without finite scores the
        first failing draw, else 0.
    worst_score : float
    worst_passes : bool
    worst_values : Mapping of str to float
        The drawn value of every part in the worst draw, SI (read-only).
    designators : tuple of str
        The drawn parts, in the column order of the draws.
    nominal : tuple of float
        Their nominal values (rounded, or exact for trimmed parts), SI.
    trims : tuple of str
        The trimmed parts.
    seed : int or None
        The seed given (None when a Generator was given).
    rng_state : Mapping
        The bit generator's state before the first draw (JSON-ready, read-only):
        ``numpy.random.Generator(PCG64()).bit_generator.state = dict(rng_state)`` replays the draws.
    """

    n: int
    draw: str
    yield_fraction: float
    passes: np.ndarray
    scores: np.ndarray
    score_mean: float
    score_std: float
    score_p5: float
    score_p50: float
    score_p95: float
    worst_index: int
    worst_score: float
    worst_passes: bool
    worst_values: Mapping
    designators: tuple
    nominal: tuple
    trims: tuple
    seed: int | None
    rng_state: Mapping

    def __post_init__(self):
        if not isinstance(self.n, int | np.integer) or self.n < 1:
            raise ValueError(f"n must be an integer >= 1; got {self.n!r}")
        object.__setattr__(self, "passes", v.readonly(np.asarray(self.passes, dtype=bool)))
        object.__setattr__(self, "scores", v.readonly(np.asarray(self.scores, dtype=float)))
        if self.passes.shape != (self.n,) or self.scores.shape != (self.n,):
            raise ValueError(f"passes and scores must have shape ({self.n},); got {self.passes.shape}, "
                             f"{self.scores.shape}")  # fmt: skip
        if not 0.0 <= self.yield_fraction <= 1.0:
            raise ValueError(f"yield_fraction must lie in [0, 1]; got {self.yield_fraction!r}")
        object.__setattr__(self, "worst_values", MappingProxyType(dict(self.worst_values)))
        object.__setattr__(self, "rng_state", MappingProxyType(dict(self.rng_state)))
        object.__setattr__(self, "designators", tuple(self.designators))
        object.__setattr__(self, "nominal", tuple(float(x) for x in self.nominal))
        object.__setattr__(self, "trims", tuple(self.trims))

    @property
    def yield_stderr(self) -> float:
        """Binomial standard error of :attr:`yield_fraction`: ``sqrt(y (1 - y) / n)``."""
        y = self.yield_fraction
        return math.sqrt(y * (1 - y) / self.n)

    def to_dict(self) -> dict:
        """JSON-ready summary (no per-draw arrays except ``passes``/``scores``).

        Returns
        -------
        dict
        """
        return jsonable({f.name: getattr(self, f.name) for f in fields(self)} | {"yield_stderr": self.yield_stderr})


def _generator(rng) -> tuple[np.random.Generator, int | None]:
    if rng is None:
        rng = 0  # reproducible by default
    if isinstance(rng, np.random.Generator):
        return rng, None
    if isinstance(rng, bool) or not isinstance(rng, int | np.integer) or rng < 0:
        raise TypeError(f"rng must be a seed (int >= 0), a numpy.random.Generator or None; got {rng!r}")
    return np.random.default_rng(int(rng)), int(rng)


def _score(fn: Callable, tree) -> float:
    try:
        x = float(fn(tree))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"score/margin must return a real number; got {exc}") from exc
    return x


def _statistics(scores: np.ndarray, passes: np.ndarray, higher_is_better: bool) -> tuple:
    """``(mean, std, p5, p50, p95, worst index)`` of the finite scores; without any, NaNs and the first failing
    draw (else 0)."""
    finite = scores[np.isfinite(scores)]
    if not finite.size:
        worst = int(np.argmax(~passes)) if not passes.all() else 0
        return (float("nan"),) * 5 + (worst,)
    mean = float(np.mean(finite))
    std = float(np.std(finite, ddof=1)) if finite.size > 1 else float("nan")
    p5, p50, p95 = (float(x) for x in np.percentile(finite, [5, 50, 95]))
    masked = np.where(np.isfinite(scores), scores if higher_is_better else -scores, np.inf)
    return mean, std, p5, p50, p95, int(np.argmin(masked))


def _check_arguments(draws, check, score, n) -> int:
    if not isinstance(draws, PartDraws):
        raise TypeError(f"draws must be a PartDraws; got {draws!r} ({type(draws).__name__})")
    if not callable(check):
        raise TypeError(f"check must be a callable check(tree) -> bool; got {check!r}")
    if score is not None and not callable(score):
        raise TypeError(f"score must be a callable score(tree) -> float or None; got {score!r}")
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n must be an integer >= 1; got {n!r}")
    return int(n)


def _draw(draws: PartDraws, gen: np.random.Generator, n: int) -> np.ndarray:
    """``(n, parts)`` drawn values, SI: one array from ``gen`` (the seed fixes every draw)."""
    shape = (n, len(draws.designators))
    u = gen.uniform(-1.0, 1.0, size=shape) if draws.draw == "uniform" else gen.standard_normal(size=shape) / 3.0
    return np.array(draws.nominal, dtype=float) * (1.0 + np.array(draws.spread, dtype=float) * u)


def tolerance_monte_carlo(
    draws: PartDraws,
    check: Callable,
    score: Callable | None = None,
    n: int = 200,
    rng=None,
    *,
    higher_is_better: bool = True,
) -> MonteCarloResult:
    """Yield and score spread of the as-built shunt over the parts' tolerances.

    Each part is drawn independently about its nominal value ``v`` with its relative spread ``t``: uniform on
    ``[v (1 - t), v (1 + t)]`` (``draws.draw == "uniform"``) or normal with standard deviation ``t v / 3`` (not
    truncated). All draws come from one ``(n, parts)`` array in the order of ``draws.designators``, so a seed
    fixes the result; ``check`` (and ``score``) are called once per draw, in draw order.

    Parameters
    ----------
    draws : PartDraws
        The parts, their nominal values and spreads, and how the drawn tree is built.
    check : callable
        ``check(tree) -> bool``: True when a drawn tree passes every as-built check.
    score : callable or None
        ``score(tree) -> float``: a performance figure per draw (None: scores are NaN).
    n : int
        Number of draws (>= 1).
    rng : int, numpy.random.Generator or None
        Seed (>= 0) or a Generator (it advances); None means seed 0.
    higher_is_better : bool
        Direction of ``score`` for the worst draw.

    Returns
    -------
    MonteCarloResult

    Raises
    ------
    TypeError
        ``draws`` not a PartDraws, ``check`` not callable, a bad ``rng``, or ``score`` returning a non-number.
    ValueError
        ``n`` < 1.
    """
    n = _check_arguments(draws, check, score, n)
    gen, seed = _generator(rng)
    names = draws.designators
    state = jsonable(gen.bit_generator.state)
    values = _draw(draws, gen, n)
    passes = np.zeros(n, dtype=bool)
    scores = np.full(n, np.nan)
    for k in range(n):
        t = draws.build(dict(zip(names, values[k].tolist(), strict=True)))
        passes[k] = bool(check(t))
        if score is not None:
            scores[k] = _score(score, t)
    mean, std, p5, p50, p95, worst = _statistics(scores, passes, higher_is_better)
    return MonteCarloResult(
        n=n,
        draw=draws.draw,
        yield_fraction=float(passes.mean()),
        passes=passes,
        scores=scores,
        score_mean=mean,
        score_std=std,
        score_p5=p5,
        score_p50=p50,
        score_p95=p95,
        worst_index=worst,
        worst_score=float(scores[worst]),
        worst_passes=bool(passes[worst]),
        worst_values=dict(zip(names, values[worst].tolist(), strict=True)),
        designators=names,
        nominal=draws.nominal,
        trims=draws.trims,
        seed=seed,
        rng_state=state,
    )
