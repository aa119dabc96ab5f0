"""Which parts of a shunt must be trimmed so that the circuit as built passes a check: a greedy, minimal trim plan.

The design job trims the gain resistor ``R2`` of every NIC by rule (:func:`shuntcircuit.design.hardware.nic_trims`).
This study asks instead which parts (of the kinds allowed) must be set on the bench for the rounded circuit to pass
the caller's check (:func:`plan_trims`):

1. Round every part to its series; if ``check`` passes, nothing is trimmed.
2. Else rank the candidates by the largest change of ``margin`` (or ``score``) when the part alone moves by its
   expected error ``h = tolerance + rounding error``, one-sided (a figure with its optimum at the design still
   ranks; non-finite: infinitely important); without either, netlist order.
3. Keep the most important parts exact (trimmed), one at a time, until the rounded tree passes.
4. Drop every trim, least important first, whose removal still passes: the set is minimal in that sense.

Run on the benchmark's recommended P1 shunt (``netlists/benchmark/P1.cir``, realised with ideal NICs) with the check
"the impedance as built within ``--tolerance`` of the design's over 200 Hz-3 kHz"; prints the plan, its note and the
bench procedure. Usage::

    python examples/trim_plan.py [--tolerance 0.01] [--kinds R C L] [--netlist netlists/benchmark/P1.cir]

Conventions of the trims and procedures: docs/bom.md. SI units (ohm, F, H, Hz).
"""

from __future__ import annotations

import argparse
import math
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits import realise
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.topologies import eq38
from shuntcircuit.circuits.values import round_to_series
from shuntcircuit.design.parts import (
    UNIT,
    BomOptions,
    as_options,
    check_text,
    passive,
    prepare,
    rebuild,
    rounded_values,
    si_text,
    walk,
)
from shuntcircuit.design.trims import Trim, trim_for
from shuntcircuit.spice.reader import parse_value


@dataclass(frozen=True)
class TrimPlan:
    """Result of :func:`plan_trims`.

    Attributes
    ----------
    trims : tuple of Trim
        The parts to trim, in netlist order (empty when the rounded tree passes; every candidate when no
        set of trims passes).
    passes : bool
        ``check`` passes on the rounded tree with these parts exact.
    exact_passes, rounded_passes : bool
        ``check`` on the exact design and on the tree with every part rounded.
    score_exact, score_rounded, score_trimmed : float
        ``score`` of the same three trees (NaN without ``score``).
    ranking : tuple of (str, float)
        The candidates and their importance, most important first (the order trims were tried in); NaN
        importance without ``margin`` and ``score``; empty when the rounded tree passes.
    checks : int
        Number of ``check`` calls made.
    verify : str
        A final check of the assembled shunt (its impedance at a named frequency), or ``""``.
    note : str
        Why the plan is what it is (one line).
    """

    trims: tuple
    passes: bool
    exact_passes: bool
    rounded_passes: bool
    score_exact: float
    score_rounded: float
    score_trimmed: float
    ranking: tuple
    checks: int
    verify: str = ""
    note: str = ""

    def __post_init__(self):
        object.__setattr__(self, "trims", tuple(self.trims))
        for t in self.trims:
            if not isinstance(t, Trim):
                raise TypeError(f"trims must hold Trim records; got {t!r} ({type(t).__name__})")
        object.__setattr__(self, "ranking", tuple((str(d), float(x)) for d, x in self.ranking))
        check_text(self.verify, "verify")
        check_text(self.note, "note")

    @property
    def designators(self) -> tuple[str, ...]:
        """Designators of the trimmed parts."""
        return tuple(t.designator for t in self.trims)

    def procedure_text(self) -> str:
        """The trim procedures, one numbered line per trimmer, then the final check (ASCII, ``\\n`` ends).

        Returns
        -------
        str
        """
        lines = [f"{i}. {t.procedure}" for i, t in enumerate(self.trims, start=1)]
        if self.verify:
            lines.append(f"{len(lines) + 1}. {self.verify}")
        return "\n".join(lines) + ("\n" if lines else "")


def _kinds(kinds) -> tuple[str, ...]:
    kinds = (kinds,) if isinstance(kinds, str) else tuple(kinds)
    bad = [k for k in kinds if k not in UNIT]
    if bad or not kinds:
        raise ValueError(f"kinds must be a non-empty subset of 'R', 'C', 'L'; got {kinds!r}")
    return kinds


def _scalar(fn: Callable, tree: OnePort) -> float:
    try:
        x = float(fn(tree))
    except (TypeError, ValueError) as exc:
        raise TypeError(f"score/margin must return a real number; got {exc}") from exc
    return x


class _Trials:
    """The prepared tree, its parts, and ``check`` on the rounded tree with some parts exact (calls counted)."""

    def __init__(self, tree: OnePort, check: Callable, options: BomOptions):
        self.source = tree
        self.prepared = prepare(tree)
        self.parts = walk(self.prepared)
        self.passive = passive(self.parts)
        self.check, self.options, self.calls = check, options, 0

    def tree(self, keep=None) -> OnePort:
        """The rounded tree with the parts in ``keep`` exact (None: the exact design)."""
        return (
            self.prepared if keep is None else rebuild(self.prepared, rounded_values(self.passive, self.options, keep))
        )

    def ok(self, keep=None) -> bool:
        self.calls += 1
        return bool(self.check(self.tree(keep)))


def _ranking(trials: _Trials, candidates: list, scalar: Callable | None) -> list[tuple[str, float]]:
    """The candidates, most important first: the largest change of ``scalar`` when the part alone moves by its
    expected error ``h = tolerance + rounding error``; without ``scalar`` all NaN, in netlist order."""
    if scalar is None:
        return [(d, float("nan")) for d in candidates]
    opts = trials.options
    f0 = _scalar(scalar, trials.prepared)
    ranking = []
    for d in candidates:
        p = trials.passive[d]
        h = opts.tolerance(p.kind) + abs(round_to_series(p.value, opts.series(p.kind)) - p.value) / p.value
        # one-sided changes: a margin with its optimum at the design has no central difference
        imp = max(abs(_scalar(scalar, rebuild(trials.prepared, {d: p.value * (1 + s)})) - f0) for s in (h, -h))
        ranking.append((d, imp if math.isfinite(imp) else math.inf))
    ranking.sort(key=lambda item: -item[1])  # stable: ties keep netlist order
    return ranking


def _choose(trials: _Trials, ranking: list) -> tuple[list, bool]:
    """Keep the most important parts exact, one at a time, until the check passes; then drop every trim whose
    removal still passes, least important first. ``(chosen, passes)``; every candidate when none passes."""
    chosen: list[str] = []
    for d, _ in ranking:
        chosen.append(d)
        if trials.ok(chosen):
            break
    else:
        return chosen, False
    for d in reversed(list(chosen)):
        trial = [x for x in chosen if x != d]
        if trials.ok(trial):
            chosen = trial
    return chosen, True


def _verify_text(built: OnePort, f: float) -> str:
    z = complex(built.impedance(f))
    return (
        f"Verify the assembled shunt (op-amps powered): impedance between a and b at "
        f"{si_text(f, 'Hz', 4)} = {z.real:.4g} {'+' if z.imag >= 0 else '-'} j{abs(z.imag):.4g} ohm "
        f"(|Z| = {si_text(abs(z), 'ohm', 4)}, phase {math.degrees(math.atan2(z.imag, z.real)):.2f} deg) with "
        f"ideal op-amps and the values of this bill of materials."
    )


def _check_plan_arguments(check, score, margin, kinds, verify_frequency) -> tuple:
    if not callable(check):
        raise TypeError(f"check must be a callable check(tree) -> bool; got {check!r}")
    for nm, fn in (("score", score), ("margin", margin)):
        if fn is not None and not callable(fn):
            raise TypeError(f"{nm} must be a callable {nm}(tree) -> float or None; got {fn!r}")
    if verify_frequency is not None:
        verify_frequency = v.positive("verify_frequency", verify_frequency, "Hz")
    return _kinds(kinds), verify_frequency


def plan_trims(
    tree: OnePort,
    check: Callable[[OnePort], bool],
    score: Callable[[OnePort], float] | None = None,
    options: BomOptions | None = None,
    *,
    margin: Callable[[OnePort], float] | None = None,
    kinds: Sequence[str] = ("R",),
    verify_frequency: float | None = None,
) -> TrimPlan:
    """Decide which parts must be trimmed so that the as-built shunt passes ``check``.

    1. Round every part to its series; if ``check`` passes, nothing is trimmed.
    2. Else rank the candidate parts (kinds in ``kinds``) by importance: the largest change of ``margin`` (or,
       without it, of ``score``) when the part alone moves from the exact design by its expected error
       ``h = tolerance + rounding error``, ``max |f(x (1 +/- h)) - f(x)|`` (one-sided, so that a figure with its
       optimum at the design still ranks; non-finite: infinitely important). Without either, netlist order.
    3. Keep the most important parts exact (trimmed), one at a time, until the rounded tree passes.
    4. Drop every trim, least important first, whose removal still passes: the set is minimal in that sense.

    Parameters
    ----------
    tree : OnePort
        The shunt (realised first if needed).
    check : callable
        ``check(tree) -> bool``: True when a realised tree passes every as-built check.
    score : callable, optional
        ``score(tree) -> float``: a performance figure, reported and used for ranking without ``margin``.
    options : BomOptions, optional
        Series, tolerances, trim resolution, trimmers.
    margin : callable, optional
        ``margin(tree) -> float``: a scalar distance to failure (e.g. a stability margin) for the ranking.
    kinds : sequence of {"R", "C", "L"}
        Kinds that may be trimmed; default resistors only (trimming potentiometers are standard parts).
    verify_frequency : float, optional
        Frequency, Hz (> 0): the plan ends with a check of the assembled shunt's impedance there.

    Returns
    -------
    TrimPlan
        ``passes`` False (every candidate listed, ``note`` says so) when trimming every candidate fails too.

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort, a callable is missing or returns a non-number.
    ValueError
        Bad ``kinds`` or ``verify_frequency``.
    """
    options = as_options(options)
    kinds, verify_frequency = _check_plan_arguments(check, score, margin, kinds, verify_frequency)
    trials = _Trials(tree, check, options)
    exact_ok, rounded_ok = trials.ok(), trials.ok(())
    candidates = [d for d, p in trials.passive.items() if p.kind in kinds]
    chosen, ranking, passes, note = [], [], rounded_ok, "the rounded tree passes: nothing to trim"
    if not rounded_ok:
        ranking = _ranking(trials, candidates, margin if margin is not None else score)
        chosen, passes = _choose(trials, ranking)
        note = (
            f"trimming {len(chosen)} part(s) passes: {', '.join(sorted(chosen, key=candidates.index))}"
            if passes
            else "no trim set passes: the check fails with every candidate trimmed"
            + ("" if exact_ok else " (the exact design fails it too)")
        )
    return _plan(trials, chosen, ranking, (exact_ok, rounded_ok, passes), note, score, verify_frequency)


def _plan(trials: _Trials, chosen, ranking, verdicts, note, score, verify_frequency) -> TrimPlan:
    """The plan's record: the chosen parts' trims in netlist order, the three trees' scores, the final check."""
    importance = dict(ranking)
    order = {d: i for i, d in enumerate(trials.passive)}
    trims = tuple(
        trim_for(trials.source, d, trials.options, importance.get(d, float("nan")))
        for d in sorted(chosen, key=order.get)
    )
    built = trials.tree(chosen)
    verify = "" if verify_frequency is None else _verify_text(built, verify_frequency)

    def sc(t):
        return float("nan") if score is None else _scalar(score, t)

    exact_ok, rounded_ok, passes = verdicts
    return TrimPlan(
        trims=trims,
        passes=passes,
        exact_passes=exact_ok,
        rounded_passes=rounded_ok,
        score_exact=sc(trials.prepared),
        score_rounded=sc(trials.tree(())),
        score_trimmed=sc(built),
        ranking=tuple(ranking),
        checks=trials.calls,
        verify=verify,
        note=note,
    )


def _recommended(path) -> OnePort:
    """The job's recommended Eq. (38) shunt, from the element values in the committed netlist's header."""
    text = open(path, encoding="ascii").read()
    line = re.search(r"^\* element values \(SI: ohm, H, F\): (.*)$", text, re.M).group(1)
    return eq38(**{a.strip(): parse_value(b.strip()) for a, b in (p.split("=") for p in line.split(","))})


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tolerance", type=float, default=0.01, help="largest relative impedance error as built")
    ap.add_argument("--kinds", nargs="+", default=["R", "C", "L"], help="kinds that may be trimmed (R, C, L)")
    ap.add_argument("--netlist", default="netlists/benchmark/P1.cir", help="the job's netlist of the shunt")
    args = ap.parse_args(argv)
    if not args.tolerance > 0:
        ap.error(f"--tolerance must be > 0; got {args.tolerance}")
    tree = realise(_recommended(args.netlist))
    f = np.geomspace(200.0, 3000.0, 60)
    z0 = tree.impedance(f)

    def error(t) -> float:
        return float(np.max(np.abs(t.impedance(f) / z0 - 1.0)))

    plan = plan_trims(
        tree,
        lambda t: error(t) <= args.tolerance,
        score=error,
        margin=lambda t: args.tolerance - error(t),
        kinds=args.kinds,
        verify_frequency=1e3,
    )
    print(
        f"largest impedance error over 200 Hz-3 kHz: every part rounded {plan.score_rounded:.2%}, as planned "
        f"{plan.score_trimmed:.2%} (allowed {args.tolerance:.2%}); {plan.note}; {plan.checks} checks"
    )
    print("ranking:", ", ".join(f"{d} {x:.3g}" for d, x in plan.ranking) or "none")
    print(plan.procedure_text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
