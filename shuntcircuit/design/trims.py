"""Standard values and trims of a realised shunt: the parts bought at series values and the parts set on the bench.

:func:`rounded_tree` buys every part at its series value, except the trimmed ones; :func:`trim_for` makes the trim
of one part (a fixed series part plus a trimmer set to the exact design value, :class:`Trim`) with its bench
procedure; :func:`part_draws` says what a tolerance draw of the built shunt varies (for
:func:`shuntcircuit.stability.tolerance.tolerance_monte_carlo`). Designators are those of
:mod:`shuntcircuit.design.parts` (the netlist's instance names). Which parts to trim is the caller's choice (the
design job trims the gain resistor of every NIC, :func:`shuntcircuit.design.hardware.nic_trims`; a search for the
smallest set that passes a check is ``examples/trim_plan.py``). Conventions are in docs/bom.md. SI units
throughout: ohm, F, H.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

from shuntcircuit import _validation as v
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import Element, OnePort
from shuntcircuit.circuits.values import ceil_to_series, check_series, floor_to_series, round_to_series
from shuntcircuit.design.parts import (
    UNIT,
    BomOptions,
    Part,
    as_options,
    check_designator,
    check_known,
    check_text,
    passive,
    percent_text,
    prepare,
    rebuild,
    rounded_values,
    si_text,
    walk,
)
from shuntcircuit.stability.tolerance import PartDraws

__all__ = ["Trim", "designators_of", "rounded_tree", "part_draws", "trim_for"]

_TRIMMER_SUFFIX = "_T"
_LCR_FREQUENCY = 1e3  # the usual LCR-meter test frequency, Hz


@dataclass(frozen=True)
class Trim:
    """A part set on the bench: a fixed E-series part plus a trimmer, adjusted to the exact design value.

    Resistors and inductors take the trimmer in series, capacitors in parallel (the values add). The pair
    spans ``[trim_min, trim_max]`` whatever the fixed part's and the trimmer's tolerances: the fixed part at
    ``+tolerance`` stays below ``trim_min``, and at ``-tolerance`` plus the trimmer's full scale at
    ``-trimmer_tolerance`` reaches ``trim_max``.

    Parameters
    ----------
    designator : str
        The netlist part being trimmed (the fixed part keeps this designator), e.g. ``"R2_U2"``.
    trimmer : str
        Designator of the trimmer, ``designator + "_T"``.
    kind : {"R", "C", "L"}
        Element kind.
    target : float
        The exact design value (ohm, F or H) the pair is set to.
    resolution : float
        Relative accuracy of the setting, in (0, 0.1).
    fixed : float
        Value of the fixed part (its series), SI.
    fixed_series : str
        Series of the fixed part.
    fixed_tolerance : float
        Relative tolerance of the fixed part.
    trimmer_value : float
        Full-scale value of the trimmer (1-2-5 series by default), SI.
    trimmer_tolerance : float
        Relative tolerance of the trimmer's full scale.
    trim_min, trim_max : float
        Range of the pair, SI: ``target (1 -/+ (tolerance + rounding error))``.
    connection : {"series", "parallel"}
        How the trimmer joins the fixed part.
    nodes : tuple of str
        Netlist nodes of the part.
    importance : float
        Ranking figure of a trim plan (``examples/trim_plan.py``: the margin change caused by the part's expected
        error); NaN when not ranked.
    measure, adjust : str
        What the bench measures and what it turns (one line of ASCII each).
    procedure : str
        The whole procedure: measure, adjust, target and tolerance (one line of ASCII).

    Raises
    ------
    TypeError
        A numeric field is not a real number.
    ValueError
        A field out of range, or a pair that cannot cover its trim range.
    """

    designator: str
    trimmer: str
    kind: str
    target: float
    resolution: float
    fixed: float
    fixed_series: str
    fixed_tolerance: float
    trimmer_value: float
    trimmer_tolerance: float
    trim_min: float
    trim_max: float
    connection: str
    nodes: tuple = ()
    importance: float = float("nan")
    measure: str = ""
    adjust: str = ""
    procedure: str = ""

    def __post_init__(self):
        check_designator(self.designator, "designator")
        check_designator(self.trimmer, "trimmer")
        if self.kind not in UNIT:
            raise ValueError(f"kind must be one of 'R', 'C', 'L'; got {self.kind!r}")
        unit = UNIT[self.kind]
        for name in ("target", "fixed", "trimmer_value", "trim_min", "trim_max"):
            object.__setattr__(self, name, v.positive(name, getattr(self, name), unit))
        object.__setattr__(self, "resolution", v.in_open_interval("resolution", self.resolution, 0.0, 0.1))
        for name in ("fixed_tolerance", "trimmer_tolerance"):
            object.__setattr__(self, name, v.in_open_interval(name, getattr(self, name), 0.0, 1.0))
        check_series(self.fixed_series, "fixed_series")
        if self.connection not in ("series", "parallel"):
            raise ValueError(f"connection must be 'series' or 'parallel'; got {self.connection!r}")
        self._check_range(unit)
        object.__setattr__(self, "nodes", tuple(str(n) for n in self.nodes))
        object.__setattr__(self, "importance", float(self.importance))
        for name in ("measure", "adjust", "procedure"):
            check_text(getattr(self, name), name)

    def _check_range(self, unit: str) -> None:
        """The pair covers ``[trim_min, trim_max]`` around the target at the tolerances' worst ends."""
        if not self.trim_min < self.target < self.trim_max:
            raise ValueError(
                f"trim range must contain the target: need trim_min < target < trim_max; got "
                f"{self.trim_min!r} < {self.target!r} < {self.trim_max!r} {unit}"
            )
        slack = 1e-12 * self.target
        if self.fixed * (1 + self.fixed_tolerance) > self.trim_min + slack:
            raise ValueError(
                f"fixed part {self.fixed!r} {unit} at +{self.fixed_tolerance!r} exceeds trim_min {self.trim_min!r}"
            )
        reach = self.fixed * (1 - self.fixed_tolerance) + self.trimmer_value * (1 - self.trimmer_tolerance)
        if reach < self.trim_max - slack:
            raise ValueError(
                f"trimmer_value {self.trimmer_value!r} {unit} cannot reach trim_max {self.trim_max!r} from the "
                f"fixed part {self.fixed!r} at -{self.fixed_tolerance!r}"
            )

    @property
    def setting(self) -> float:
        """Nominal trimmer setting, SI: ``target - fixed``."""
        return self.target - self.fixed


def designators_of(items, what: str) -> list[str]:
    """The designators of ``items`` (designators or :class:`Trim` records, or one of them); TypeError naming
    ``what`` for anything else."""
    if isinstance(items, str | Trim):
        items = (items,)
    out = []
    for it in items:
        if isinstance(it, Trim):
            out.append(it.designator)
        elif isinstance(it, str):
            out.append(it)
        else:
            raise TypeError(f"{what} must hold designators (str) or Trim records; got {it!r} ({type(it).__name__})")
    return out


def rounded_tree(tree: OnePort, options: BomOptions | None = None, keep: Iterable = ()) -> OnePort:
    """The realised tree with every passive value rounded to its series, except the parts in ``keep``.

    Parameters
    ----------
    tree : OnePort
        The shunt (realised first if it still has negative elements, see :mod:`shuntcircuit.design.parts`).
    options : BomOptions, optional
        Series per kind (default :class:`~shuntcircuit.design.parts.BomOptions`).
    keep : iterable of str or Trim
        Designators (or :class:`Trim` records) of the trimmed parts: they keep their exact value, a trimmer
        set to target.

    Returns
    -------
    OnePort
        Same structure, names, op-amp models and NIC orientations; only R, L, C values (NIC ``R1``/``R2``,
        GIC resistors and capacitor included) changed. A GIC's inductance becomes ``C4 R1 R3 R5 / R2`` of its
        rounded parts.

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort, or ``keep`` holds something else than designators or Trim records.
    ValueError
        ``keep`` names a part the tree does not have, or as :func:`~shuntcircuit.spice.writer.realised`.
    """
    options = as_options(options)
    prepared = prepare(tree)
    parts = passive(walk(prepared))
    names = designators_of(keep, "keep")
    check_known(names, parts, "keep")
    return rebuild(prepared, rounded_values(parts, options, names))


def part_draws(tree: OnePort, options: BomOptions | None = None, trims: Iterable = ()) -> PartDraws:
    """What a tolerance draw of the built shunt varies: every passive part, untrimmed parts about their rounded
    value with their tolerance, trimmed parts about the exact value with the trim resolution, in netlist order.

    Parameters
    ----------
    tree : OnePort
        The shunt (realised first if needed).
    options : BomOptions, optional
        Series, tolerances, trim resolution, draw distribution.
    trims : iterable of str or Trim
        The trimmed parts.

    Returns
    -------
    PartDraws
        For :func:`shuntcircuit.stability.tolerance.tolerance_monte_carlo`.

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort, or ``trims`` holds something else than designators or Trim records.
    ValueError
        ``trims`` names a part the tree does not have.
    """
    options = as_options(options)
    prepared = prepare(tree)
    parts = passive(walk(prepared))
    keep = designators_of(trims, "trims")
    check_known(keep, parts, "trims")
    nominal = rounded_values(parts, options, keep)
    return PartDraws(
        designators=tuple(parts),
        nominal=tuple(nominal[d] for d in parts),
        spread=tuple(options.trim_resolution if d in keep else options.tolerance(p.kind) for d, p in parts.items()),
        build=lambda vals: rebuild(prepared, vals),
        draw=options.draw,
        trims=tuple(keep),
    )


# ---------------------------------------------------------------------------------------------------------
# one trim
def _measure_text(p: Part, trimmer: str, connection: str) -> str:
    pair = f"{p.designator} {'in series with' if connection == 'series' else 'in parallel with'} {trimmer}"
    inside = ""
    if p.where and isinstance(p.owner, Element):
        inside = f", inside the converted network Zn of NIC {p.where}"
    elif p.where:
        inside = f", gain resistor of NIC {p.where}" if p.role in ("R1", "R2") else f", part of GIC {p.where}"
    how = {
        "R": "the resistance of {pair} with an ohmmeter",
        "C": "the capacitance of {pair} with an LCR meter at {f}",
        "L": "the inductance of {pair} with an LCR meter at {f}",
    }[p.kind].format(pair=pair, f=si_text(_LCR_FREQUENCY, "Hz", 3))
    where = f" (nodes {p.nodes[0]}-{p.nodes[1]}{inside})"
    return (
        f"{how}{where}, circuit unpowered and one end of the pair lifted so that the rest of the shunt does not load it"
    )


def _gain_text(p: Part, target: float, digits: int) -> str:
    if not (isinstance(p.owner, NIC) and p.role in ("R1", "R2")):
        return ""
    nic = p.owner
    r1, r2 = (target, nic.R2) if p.role == "R1" else (nic.R1, target)
    other = "R2" if p.role == "R1" else "R1"
    return (
        f" This sets the gain R2/R1 of NIC {nic.name} to {r2 / r1:.{digits}g} with {other}_{nic.name} at its "
        f"value {si_text(r1 if other == 'R1' else r2, 'ohm', digits)} (Z_in = -Zn R1/R2)."
    )


def trim_for(tree: OnePort, designator: str, options: BomOptions | None = None, importance: float = float("nan")):
    """The trim of one part: fixed part, trimmer, range and bench procedure.

    The range is ``target (1 -/+ w)`` with ``w = tolerance + |rounded - target| / target`` (the part's tolerance
    plus its rounding error in its series). The fixed part is the largest value of the part's series whose
    ``+tolerance`` end stays at or below ``trim_min``; the trimmer the smallest full-scale value of
    ``options.trimmer_series`` that, at its ``-tolerance``, lifts the fixed part's ``-tolerance`` end to
    ``trim_max``.

    Parameters
    ----------
    tree : OnePort
        The shunt (realised first if needed).
    designator : str
        The passive part to trim (a netlist designator, see :func:`shuntcircuit.design.bom.bill_of_materials`).
    options : BomOptions, optional
        Series, tolerances and trim resolution.
    importance : float
        Stored on the record (see :attr:`Trim.importance`).

    Returns
    -------
    Trim

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort.
    ValueError
        ``designator`` is not a passive part of the tree, or the trimmer designator clashes with a part.
    """
    options = as_options(options)
    parts = walk(prepare(tree))
    return _trim(passive(parts), {p.designator.lower() for p in parts}, designator, options, importance)


def _trim(parts: Mapping[str, Part], taken, designator, options: BomOptions, importance=float("nan")) -> Trim:
    check_known([designator], parts, "designator")
    p = parts[designator]
    trimmer = f"{designator}{_TRIMMER_SUFFIX}"
    if trimmer.lower() in taken:
        raise ValueError(f"trimmer designator {trimmer!r} clashes with a part of the tree; rename that part")
    series, tol = options.series(p.kind), options.tolerance(p.kind)
    target = p.value
    err = abs(round_to_series(target, series) - target) / target
    w = tol + err
    lo, hi = target * (1 - w), target * (1 + w)
    fixed = floor_to_series(lo / (1 + tol), series)
    pot = ceil_to_series((hi - fixed * (1 - tol)) / (1 - options.trimmer_tolerance), options.trimmer_series)
    connection = "parallel" if p.kind == "C" else "series"
    res = options.trim_resolution
    digits = max(4, math.ceil(-math.log10(res)) + 2)
    unit = UNIT[p.kind]
    measure = _measure_text(p, trimmer, connection)
    adjust = f"{trimmer} ({si_text(pot, unit, 3)} multi-turn trimmer, {connection} with {p.designator})"
    procedure = (
        f"{p.designator}: measure {measure}. Adjust {adjust} until it reads {si_text(target, unit, digits)} "
        f"+/- {si_text(res * target, unit, 3)} (+/- {percent_text(res)}). Fixed part {p.designator} = "
        f"{si_text(fixed, unit, 3)} ({series}, {percent_text(tol)}); the pair spans {si_text(lo, unit, digits)} .. "
        f"{si_text(hi, unit, digits)}.{_gain_text(p, target, digits)}"
    )
    return Trim(
        designator=designator,
        trimmer=trimmer,
        kind=p.kind,
        target=target,
        resolution=res,
        fixed=fixed,
        fixed_series=series,
        fixed_tolerance=tol,
        trimmer_value=pot,
        trimmer_tolerance=options.trimmer_tolerance,
        trim_min=lo,
        trim_max=hi,
        connection=connection,
        nodes=p.nodes,
        importance=importance,
        measure=measure,
        adjust=adjust,
        procedure=procedure,
    )
