"""Bill of materials of a shunt: one line per part to buy (E-series values, op-amps, trimmers), as CSV and JSON.

The lines are those of the *realised* tree, by the designators of :mod:`shuntcircuit.design.parts` (the netlist's
instance names); the trims come from :mod:`shuntcircuit.design.trims`. Conventions (series, tolerances, trimmers,
columns) are in docs/bom.md. SI units throughout: ohm, F, H, V, A, W.
"""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields
from types import MappingProxyType

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._io import jsonable, write_text_atomic
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.values import check_series, round_to_series
from shuntcircuit.design.parts import (
    UNIT,
    BomOptions,
    Part,
    as_options,
    check_designator,
    check_known,
    check_text,
    part_requirement,
    passive,
    prepare,
    si_text,
    walk,
)
from shuntcircuit.design.potentiometers import trimmer_text
from shuntcircuit.design.trims import Trim, designators_of, trim_for
from shuntcircuit.spice.reader import check_identifier

__all__ = [
    "BomLine",
    "KINDS",
    "RATING_KEYS",
    "COLUMNS",
    "PRE_CONSTRUCTION_COLUMNS",
    "LEGACY_COLUMNS",
    "bill_of_materials",
    "bom_csv_text",
    "write_bom_csv",
    "read_bom_csv",
    "bom_to_dict",
    "supervisor_bom_lines",
    "failsafe_bom_lines",
    "clamp_bom_lines",
]

KINDS = (
    "resistor",
    "capacitor",
    "inductor",
    "op-amp",
    "trimmer",
    "digital-potentiometer",
    "temperature-sensor",
    "bench-limit",
    "comparator",
    "analog-switch",
    "diode",
)
"""Kinds of :class:`BomLine`."""

RATING_KEYS = ("voltage", "current", "power")
"""Keys of one entry of the ``ratings`` mapping of :func:`bill_of_materials`: V, A, W."""

_KIND_NAME = {"R": "resistor", "C": "capacitor", "L": "inductor"}
_NODE_RE = re.compile(r"^[A-Za-z0-9_]{1,40}$")


@dataclass(frozen=True)
class BomLine:
    """One line of a bill of materials.

    Attributes
    ----------
    circuit : str
        The shunt's netlist name (``SHUNT_<circuit>``).
    designator : str
        The netlist element name (``Ro``, ``R1_U2``, ``Cn``), the op-amp's NIC/GIC name (``U1``, ``G1A``), or a
        trimmer's ``<part>_T``.
    kind : {"resistor", "capacitor", "inductor", "op-amp", "trimmer", "digital-potentiometer", "temperature-sensor", \
"bench-limit", "comparator", "analog-switch", "diode"}
        (``comparator``, ``analog-switch``: the latch supervisor, :class:`shuntcircuit.spice.writer.Supervisor`, and
        the fail-safe, :class:`shuntcircuit.spice.writer.FailSafe`; ``diode``: the op-amp input clamps,
        :class:`shuntcircuit.spice.writer.InputClamp`;
        ``digital-potentiometer`` and ``temperature-sensor``: the parts of a scheduled drift compensation,
        :mod:`shuntcircuit.design.schedule`; ``bench-limit``: not a part but what the bench must respect, e.g.
        ``Rleak_min``, the smallest resistance an instrument may put across the patch)
    value : float or None
        Exact design value, SI (ohm, F, H); a trimmer's nominal setting ``target - fixed``; None for op-amps.
    rounded : float or None
        The value to buy: the series value (a trimmed part's fixed part; a trimmer's full scale).
    unit : str
        ``"ohm"``, ``"F"``, ``"H"`` or ``""``.
    series : str or None
        Series of ``rounded``.
    tolerance : float or None
        Relative tolerance of the bought part.
    voltage, current, power : float or None
        Ratings, V, A, W (from the caller's ``ratings``; None when not given).
    trimmed : bool
        The part is set on the bench (a trimmed fixed part or its trimmer).
    trim_min, trim_max : float or None
        Range of the fixed part + trimmer pair, SI.
    fixed_part : str or None
        For a trimmer: the designator of the fixed part it joins.
    instance : str
        SPICE instance name in the netlist (``XU1`` for op-amp ``U1``); ``""`` for a trimmer.
    nodes : tuple of str
        Netlist nodes: element ``(n1, n2)``, op-amp ``(in+, in-, out, ref)``.
    note : str
        Where the part sits and what it does (one line of ASCII).
    dielectric : str
        Capacitors: the required dielectric (``"C0G/NP0"``, or ``"unmet"`` when no catalogue dielectric meets
        the drift budget, see :func:`shuntcircuit.design.parts.part_requirement`); ``""`` otherwise.
    tempco_ppm_per_K : float
        Largest temperature coefficient allowed, ppm/K (magnitude); NaN where not applicable (inductors,
        op-amps, trimmers, the parts of a schedule). Two lines with NaN here compare equal.
    construction : str
        What to buy or make (one line of ASCII): an inductor's catalogue part or winding spec (core, A_L, gap,
        turns, wire, R_dc, self-resonance, checked against the circuit's limits; docs/bom.md), a trimmer's or a
        digital potentiometer's catalogue part with its resistance, resolution, tempco and wiper resistance;
        ``""`` otherwise.

    Raises
    ------
    TypeError
        A field has the wrong type.
    ValueError
        A field out of range (unknown kind, negative rating, non-ASCII note, ...).
    """

    circuit: str
    designator: str
    kind: str
    value: float | None = None
    rounded: float | None = None
    unit: str = ""
    series: str | None = None
    tolerance: float | None = None
    voltage: float | None = None
    current: float | None = None
    power: float | None = None
    trimmed: bool = False
    trim_min: float | None = None
    trim_max: float | None = None
    fixed_part: str | None = None
    instance: str = ""
    nodes: tuple = field(default_factory=tuple)
    note: str = ""
    dielectric: str = ""
    tempco_ppm_per_K: float = math.nan
    construction: str = ""

    def _key(self) -> tuple:
        # the fields, NaN tempco as None: lines read back from a file equal the lines written
        tc = self.tempco_ppm_per_K
        rest = (getattr(self, f.name) for f in fields(self) if f.name != "tempco_ppm_per_K")
        return (*rest, None if math.isnan(tc) else tc)

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __post_init__(self):
        check_identifier(self.circuit, "circuit")
        check_designator(self.designator, "designator")
        if self.kind not in KINDS:
            raise ValueError(f"kind must be one of {', '.join(map(repr, KINDS))}; got {self.kind!r}")
        if self.unit not in ("", "ohm", "F", "H"):
            raise ValueError(f"unit must be one of '', 'ohm', 'F', 'H'; got {self.unit!r}")
        for name in ("value", "rounded", "trim_min", "trim_max"):
            x = getattr(self, name)
            if x is not None:
                object.__setattr__(self, name, v.positive(name, x, self.unit))
        for name, unit in (("voltage", "V"), ("current", "A"), ("power", "W")):
            x = getattr(self, name)
            if x is not None:
                object.__setattr__(self, name, v.nonnegative(name, x, unit))
        if self.tolerance is not None:
            object.__setattr__(self, "tolerance", v.in_open_interval("tolerance", self.tolerance, 0.0, 1.0))
        if self.series is not None:
            check_series(self.series, "series")
        if not isinstance(self.trimmed, bool | np.bool_):
            raise TypeError(f"trimmed must be a bool; got {self.trimmed!r}")
        object.__setattr__(self, "trimmed", bool(self.trimmed))
        if (self.trim_min is None) != (self.trim_max is None) or (
            self.trim_min is not None and not self.trim_min <= self.trim_max
        ):
            raise ValueError(f"trim_min and trim_max must both be set with trim_min <= trim_max; got "
                             f"{self.trim_min!r}, {self.trim_max!r}")  # fmt: skip
        if self.fixed_part is not None:
            check_designator(self.fixed_part, "fixed_part")
        if self.instance:
            check_designator(self.instance, "instance")
        object.__setattr__(self, "nodes", tuple(str(n) for n in self.nodes))
        for n in self.nodes:
            if not _NODE_RE.match(n):
                raise ValueError(f"nodes must be netlist node names matching {_NODE_RE.pattern}; got {n!r}")
        check_text(self.note, "note")
        check_text(self.dielectric, "dielectric")
        check_text(self.construction, "construction")
        if self.dielectric and self.kind != "capacitor":
            raise ValueError(f"dielectric is for capacitors only; got {self.dielectric!r} on a {self.kind}")
        tc = v.real_scalar("tempco_ppm_per_K", self.tempco_ppm_per_K)
        if not (math.isnan(tc) or 0.0 <= tc < math.inf):
            raise ValueError(f"tempco_ppm_per_K must be >= 0 and finite, ppm/K, or NaN (not applicable); got {tc!r}")
        object.__setattr__(self, "tempco_ppm_per_K", tc)


def _check_ratings(ratings, designators) -> dict[str, dict[str, float | None]]:
    if ratings is None:
        return {}
    if not isinstance(ratings, Mapping):
        raise TypeError(f"ratings must be a mapping designator -> {{'voltage', 'current', 'power'}}; got {ratings!r}")
    out = {}
    for d, entry in ratings.items():
        if d not in designators:
            raise ValueError(
                f"ratings names {d!r}, which is not a designator of the tree; valid: {', '.join(designators)}"
            )
        if entry is None:
            continue
        if not isinstance(entry, Mapping):
            raise TypeError(f"ratings[{d!r}] must be a mapping with keys {RATING_KEYS}; got {entry!r}")
        bad = sorted(set(entry) - set(RATING_KEYS))
        if bad:
            raise ValueError(f"ratings[{d!r}] has unknown keys {bad}; valid: {', '.join(RATING_KEYS)} (V, A, W)")
        out[d] = {
            k: (None if entry.get(k) is None else v.nonnegative(f"ratings[{d!r}][{k!r}]", entry[k], u))
            for k, u in zip(RATING_KEYS, ("V", "A", "W"), strict=True)
        }
    return out


def _part_note(p: Part) -> str:
    if p.kind == "OPAMP":
        owner = p.owner
        model = "ideal in the model" if owner.A0 is None else f"model A0 = {owner.A0:.3g}"
        if owner.GBW is not None:
            model += f", GBW = {si_text(owner.GBW, 'Hz', 3)}"
        if isinstance(owner, NIC):
            ins = "+ input at the port" if owner.orientation == "scs" else "- input at the port"
            return (
                f"op-amp of NIC {owner.name} ({owner.orientation}: {ins}); output referenced to {p.nodes[3]}; {model}"
            )
        return f"op-amp {p.role[-1]} of GIC {owner.name}; output referenced to {p.nodes[3]}; {model}"
    if isinstance(p.owner, NIC):
        what = "gain resistor R1 (divider tap to reference)" if p.role == "R1" else "feedback resistor R2"
        return f"NIC {p.where} {what}; Z_in = -Zn R1/R2"
    if isinstance(p.owner, GIC):
        return f"GIC {p.where} chain {'capacitor C = L/R^2' if p.kind == 'C' else 'resistor'}"
    if p.where:
        return f"in the converted network Zn of NIC {p.where}"
    return ""


def bill_of_materials(
    tree: OnePort,
    name: str,
    options: BomOptions | None = None,
    ratings: Mapping[str, Mapping[str, float | None]] | None = None,
    trims: Iterable = (),
) -> tuple[BomLine, ...]:
    """The bill of materials of the realised shunt, one line per part in netlist order.

    Every passive part (elements, NIC gain resistors ``R1_<U>``/``R2_<U>``, GIC chain parts) is rounded to its
    series; each op-amp gets a line; a trimmed part is listed as its fixed part (``trimmed``, with the trim
    range) followed by its trimmer (``kind = "trimmer"``, ``fixed_part`` = the part).

    Parameters
    ----------
    tree : OnePort
        The shunt (realised first if needed, see :mod:`shuntcircuit.design.parts`).
    name : str
        The netlist name (safe identifier, no ngspice keyword), stored as ``circuit`` on every line.
    options : BomOptions, optional
        Series, tolerances, trim settings.
    ratings : mapping, optional
        ``designator -> {"voltage": V, "current": A, "power": W}`` (any key may be missing or None), computed
        elsewhere; a trimmer gets its fixed part's voltage and current, and for a resistor the power share of
        its largest setting.
    trims : iterable of str or Trim
        Parts to trim: designators (their :func:`~shuntcircuit.design.trims.trim_for` is used) or
        :class:`~shuntcircuit.design.trims.Trim` records.

    Returns
    -------
    tuple of BomLine

    Raises
    ------
    TypeError
        ``tree`` is not a OnePort, ``ratings`` or ``trims`` malformed.
    ValueError
        A bad ``name``, a designator in ``ratings`` or ``trims`` the tree does not have, a Trim made for a
        different value, an unknown rating key or a negative rating.
    """
    check_identifier(name, "name")
    options = as_options(options)
    parts = walk(prepare(tree))
    rat = _check_ratings(ratings, [p.designator for p in parts])
    trim_map = _trim_map(tree, passive(parts), trims, options)
    lines: list[BomLine] = []
    for p in parts:
        r = rat.get(p.designator, {})
        if p.kind == "OPAMP":
            note = _part_note(p)
            lines.append(
                BomLine(
                    circuit=name,
                    designator=p.designator,
                    kind="op-amp",
                    instance=p.instance,
                    nodes=p.nodes,
                    note=note,
                    **r,
                )
            )
        elif p.designator not in trim_map:
            lines.append(_bought_line(name, p, options, r))
        else:
            lines.extend(_trimmed_lines(name, p, trim_map[p.designator], options, r))
    return tuple(lines)


def _trim_map(tree: OnePort, parts: Mapping[str, Part], trims, options: BomOptions) -> dict[str, Trim]:
    """Designator -> Trim of the parts to trim (a designator gets its
    :func:`~shuntcircuit.design.trims.trim_for`; a Trim record must have been made for this tree's value)."""
    out: dict[str, Trim] = {}
    for t in (trims,) if isinstance(trims, str | Trim) else trims:
        d = designators_of(t, "trims")[0]
        check_known([d], parts, "trims")
        if not isinstance(t, Trim):
            t = trim_for(tree, d, options)
        elif not math.isclose(t.target, parts[d].value, rel_tol=1e-9):
            raise ValueError(
                f"trims: Trim {d!r} has target {t.target!r}, the tree's part is {parts[d].value!r}; "
                "it was made for another tree"
            )
        out[d] = t
    return out


def _requirement(p: Part, options: BomOptions, note: str) -> dict:
    """The ``dielectric``, ``tempco_ppm_per_K`` and ``note`` of a passive part's line (the rule of
    :func:`shuntcircuit.design.parts.part_requirement` appended to ``note``)."""
    req = part_requirement(p.kind, p.value, options)
    return {
        "dielectric": req.dielectric,
        "tempco_ppm_per_K": req.tempco_ppm_per_K,
        "construction": req.construction,
        "note": f"{note}; {req.text}" if note and req.text else (note or req.text),
    }


def _bought_line(name: str, p: Part, options: BomOptions, r: dict) -> BomLine:
    """The line of an untrimmed passive part: its series value to buy."""
    series = options.series(p.kind)
    return BomLine(
        circuit=name,
        designator=p.designator,
        kind=_KIND_NAME[p.kind],
        value=p.value,
        rounded=round_to_series(p.value, series),
        unit=UNIT[p.kind],
        series=series,
        tolerance=options.tolerance(p.kind),
        instance=p.instance,
        nodes=p.nodes,
        **_requirement(p, options, _part_note(p)),
        **r,
    )


def _trimmed_lines(name: str, p: Part, t: Trim, options: BomOptions, r: dict) -> tuple[BomLine, BomLine]:
    """The fixed part of a trimmed pair (with the trim range) and its trimmer."""
    unit, note = UNIT[p.kind], _part_note(p)
    fixed = BomLine(
        circuit=name,
        designator=p.designator,
        kind=_KIND_NAME[p.kind],
        value=p.value,
        rounded=t.fixed,
        unit=unit,
        series=t.fixed_series,
        tolerance=t.fixed_tolerance,
        trimmed=True,
        trim_min=t.trim_min,
        trim_max=t.trim_max,
        instance=p.instance,
        nodes=p.nodes,
        **_requirement(
            p,
            options,
            f"fixed part of a trimmed pair with {t.trimmer} ({t.connection})" + (f"; {note}" if note else ""),
        ),
        **r,
    )
    tr = dict(r)
    if tr.get("power") is not None:
        # current-driven: the trimmer's share of I^2 R at its largest setting (resistors only)
        top = t.trim_max - t.fixed * (1 - t.fixed_tolerance)
        tr["power"] = tr["power"] * top / t.target if p.kind == "R" else None
    construction = ""
    if p.kind == "R":
        construction = trimmer_text(
            t.fixed,
            t.trimmer_value,
            t.target,
            t.resolution,
            part_requirement("R", t.fixed, options).tempco_ppm_per_K,
            options.tempco_budget,
        )
    trimmer = BomLine(
        circuit=name,
        designator=t.trimmer,
        kind="trimmer",
        value=t.setting,
        rounded=t.trimmer_value,
        unit=unit,
        series=options.trimmer_series,
        tolerance=t.trimmer_tolerance,
        trimmed=True,
        trim_min=t.trim_min,
        trim_max=t.trim_max,
        fixed_part=p.designator,
        nodes=p.nodes,
        note=f"trimmer {t.connection} with {p.designator}; set the pair to the target (trim procedure)",
        construction=construction,
        **tr,
    )
    return fixed, trimmer


COLUMNS: Mapping[str, str] = MappingProxyType(
    {
        "circuit": "circuit",
        "designator": "designator",
        "instance": "instance",
        "kind": "kind",
        "value": "value",
        "rounded": "rounded",
        "unit": "unit",
        "series": "series",
        "tolerance": "tolerance",
        "dielectric": "dielectric",
        "tempco_ppm_per_K": "tempco_ppm_per_K",
        "voltage": "voltage_V",
        "current": "current_A",
        "power": "power_W",
        "trimmed": "trimmed",
        "trim_min": "trim_min",
        "trim_max": "trim_max",
        "fixed_part": "fixed_part",
        "nodes": "nodes",
        "construction": "construction",
        "note": "note",
    }
)
"""BomLine field -> CSV/JSON column name, in column order (read-only). Columns: ``circuit``; ``designator``;
``instance`` (SPICE instance); ``kind``; ``value`` (exact, SI in ``unit``); ``rounded`` (the part to buy,
SI); ``unit`` (ohm, F, H or empty); ``series``; ``tolerance`` (relative); ``dielectric`` (capacitors);
``tempco_ppm_per_K`` (largest allowed, ppm/K; empty = not applicable); ``voltage_V``, ``current_A``,
``power_W`` (ratings); ``trimmed`` (yes/no); ``trim_min``, ``trim_max`` (SI); ``fixed_part``; ``nodes``
(space separated); ``construction`` (what to buy or make); ``note``. Numbers are written with ``repr`` (they read
back exactly); empty = not given. Files written before ``construction`` (:data:`PRE_CONSTRUCTION_COLUMNS`), or
before ``dielectric`` and ``tempco_ppm_per_K`` too (:data:`LEGACY_COLUMNS`), still read."""

PRE_CONSTRUCTION_COLUMNS = tuple(c for f, c in COLUMNS.items() if f != "construction")
"""The CSV header before the construction column (:func:`read_bom_csv` reads it, with ``""`` for it)."""

LEGACY_COLUMNS = tuple(c for f, c in COLUMNS.items() if f not in ("dielectric", "tempco_ppm_per_K", "construction"))
"""The CSV header before the dielectric, tempco and construction columns (:func:`read_bom_csv` reads it, with
``""``, NaN and ``""``)."""

_FLOAT_FIELDS = (
    "value", "rounded", "tolerance", "tempco_ppm_per_K", "voltage", "current", "power", "trim_min", "trim_max"
)  # fmt: skip
_OPTIONAL_STR = ("series", "fixed_part")


def _lines(lines) -> tuple[BomLine, ...]:
    lines = tuple(lines)
    for ln in lines:
        if not isinstance(ln, BomLine):
            raise TypeError(f"lines must hold BomLine records; got {ln!r} ({type(ln).__name__})")
    return lines


def bom_csv_text(lines: Iterable[BomLine]) -> str:
    """The bill of materials as CSV text (header :data:`COLUMNS`, ``\\n`` line ends, ASCII).

    Parameters
    ----------
    lines : iterable of BomLine

    Returns
    -------
    str

    Raises
    ------
    TypeError
        An item is not a BomLine.
    """
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS.values())
    for ln in _lines(lines):
        row = []
        for f in COLUMNS:
            x = getattr(ln, f)
            if f == "trimmed":
                row.append("yes" if x else "no")
            elif f == "nodes":
                row.append(" ".join(x))
            elif x is None or (f == "tempco_ppm_per_K" and math.isnan(x)):
                row.append("")
            elif f in _FLOAT_FIELDS:
                row.append(repr(float(x)))
            else:
                row.append(str(x))
        w.writerow(row)
    return buf.getvalue()


def write_bom_csv(lines: Iterable[BomLine], path):
    """Write :func:`bom_csv_text` to ``path`` atomically (missing directories are created).

    Parameters
    ----------
    lines : iterable of BomLine
    path : path-like

    Returns
    -------
    pathlib.Path
        ``path``.

    Raises
    ------
    TypeError
        An item is not a BomLine.
    OSError
        The file cannot be written.
    """
    return write_text_atomic(path, bom_csv_text(lines))


def read_bom_csv(path) -> tuple[BomLine, ...]:
    """Read a file written by :func:`write_bom_csv` back into BomLine records.

    Parameters
    ----------
    path : path-like

    Returns
    -------
    tuple of BomLine

    Raises
    ------
    ValueError
        The header is none of :data:`COLUMNS`, :data:`PRE_CONSTRUCTION_COLUMNS` (an older file: ``construction
        = ""``) and :data:`LEGACY_COLUMNS` (older still: also ``dielectric = ""`` and ``tempco_ppm_per_K =
        NaN``), or a row is malformed.
    OSError
        The file cannot be read.
    """
    with open(path, encoding="ascii", newline="") as fh:
        rows = list(csv.reader(fh))
    header = tuple(rows[0]) if rows else ()
    by_column = {c: f for f, c in COLUMNS.items()}
    if header in (tuple(COLUMNS.values()), PRE_CONSTRUCTION_COLUMNS, LEGACY_COLUMNS):
        names = tuple(by_column[c] for c in header)
    else:
        raise ValueError(
            f"path {str(path)!r} is not a bill of materials: header must be {list(COLUMNS.values())} "
            f"(or, from older files, {list(PRE_CONSTRUCTION_COLUMNS)} or {list(LEGACY_COLUMNS)})"
        )
    out = []
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(names):
            raise ValueError(f"path {str(path)!r} line {i}: expected {len(names)} columns; got {len(row)}")
        kw = {}
        for f, text in zip(names, row, strict=True):
            if f == "trimmed":
                if text not in ("yes", "no"):
                    raise ValueError(f"path {str(path)!r} line {i}: trimmed must be 'yes' or 'no'; got {text!r}")
                kw[f] = text == "yes"
            elif f == "nodes":
                kw[f] = tuple(text.split())
            elif f == "tempco_ppm_per_K":
                kw[f] = float(text) if text else math.nan
            elif f in _FLOAT_FIELDS:
                kw[f] = float(text) if text else None
            elif f in _OPTIONAL_STR:
                kw[f] = text or None
            else:
                kw[f] = text
        out.append(BomLine(**kw))
    return tuple(out)


def bom_to_dict(lines: Iterable[BomLine]) -> dict:
    """The bill of materials as JSON-ready data.

    Parameters
    ----------
    lines : iterable of BomLine

    Returns
    -------
    dict
        ``{"columns": [...], "units": {...}, "lines": [{column: value}, ...]}`` with the column names of
        :data:`COLUMNS`, None for values not given, non-finite numbers as :func:`shuntcircuit._io.jsonable`
        writes them.

    Raises
    ------
    TypeError
        An item is not a BomLine.
    """
    rows = [{col: getattr(ln, f) for f, col in COLUMNS.items()} for ln in _lines(lines)]
    return jsonable(
        {
            "columns": list(COLUMNS.values()),
            "units": {
                "value": "unit column (SI)",
                "tempco_ppm_per_K": "ppm/K",
                "voltage_V": "V",
                "current_A": "A",
                "power_W": "W",
            },
            "lines": rows,
        }
    )


def _e96_resistor(circuit: str, designator: str, value: float, nodes, note: str) -> BomLine:
    """A 1 % E96 resistor line of a supervisor or fail-safe (ohm)."""
    return BomLine(
        circuit,
        designator,
        "resistor",
        value=value,
        rounded=float(round_to_series(value, "E96")),
        unit="ohm",
        series="E96",
        tolerance=0.01,
        nodes=nodes,
        note=note,
    )


def _timing_capacitor(circuit: str, designator: str, value: float, nodes, note: str) -> BomLine:
    """A timing capacitor line (F, E6, 10 %) of a supervisor or fail-safe RC."""
    return BomLine(
        circuit, designator, "capacitor", value=value, rounded=value, unit="F", series="E6", tolerance=0.1,
        nodes=nodes, note=note,
    )  # fmt: skip


def supervisor_bom_lines(sup, circuit: str, nics) -> tuple[BomLine, ...]:
    """The parts of the latch supervisor of a netlist for building (docs/hardware.md, the latched state).

    Parameters
    ----------
    sup : shuntcircuit.spice.writer.Supervisor
        The supervisor written into the netlist.
    circuit : str
        The netlist name (``SHUNT_<circuit>``).
    nics : sequence of (str, str)
        (name, orientation) of each NIC it resets, in netlist order.

    Returns
    -------
    tuple of BomLine
        The window comparators, the trigger, the RC (resistor E96 1 %, film capacitor), the switches and one
        series resistor per NIC (E24, 5 %); SI values.
    """
    names = ", ".join(u for u, _ in nics)
    lines = [
        BomLine(
            circuit,
            "SV_WIN",
            "comparator",
            note=(
                f"LM339 quad comparator: window |V(out) - V(ref)| > {sup.v_detect:g} V on the outputs of {names} "
                "(two comparators per op-amp, open-collector wired-OR flag; thresholds from a divider on the supplies)"
            ),
        ),
        BomLine(
            circuit,
            "SV_TRIG",
            "comparator",
            note=(
                "LM393 (one half) with hysteresis resistors: Schmitt trigger on the RC node, trips at 0.65 and "
                "releases at 0.15 of the flag"
            ),
        ),
        _e96_resistor(
            circuit,
            "RSV_t",
            sup.r_timer,
            ("SV_det", "SV_f"),
            f"supervisor RC: {sup.t_detect * 1e3:g} ms on a rail before the reset",
        ),
        _timing_capacitor(circuit, "CSV_t", sup.c_timer, ("SV_f", "b"), "supervisor RC (timing only: film, e.g. PET)"),
        BomLine(
            circuit,
            "SV_SW",
            "analog-switch",
            note=(
                f"DG412 quad SPST analog switch at +/-15 V ({len(nics)} used; {sup.r_on:g} ohm max on): the NIC reset "
                f"(closed for >= {sup.t_reset * 1e3:.0f} ms after a trip)"
            ),
        ),
    ]
    for u, orient in nics:
        r = sup.r_reference if orient == "ocs" else sup.r_discharge
        what = "shorts its reference impedance" if orient == "ocs" else "ties its port to its reference"
        lines.append(
            BomLine(
                circuit,
                f"RSV_{u}",
                "resistor",
                value=r,
                rounded=float(round_to_series(r, "E24")),
                unit="ohm",
                series="E24",
                tolerance=0.05,
                note=f"series resistor of the switch that {what} ({u}) during a reset",
            )
        )
    return tuple(lines)


def failsafe_bom_lines(fs, circuit: str, nics) -> tuple[BomLine, ...]:
    """The parts of the fail-safe of a netlist for building (docs/hardware.md, the fail-safe).

    Parameters
    ----------
    fs : shuntcircuit.spice.writer.FailSafe
        The fail-safe written into the netlist.
    circuit : str
        The netlist name (``SHUNT_<circuit>``).
    nics : sequence of (str, str)
        (name, orientation) of each NIC it makes passive, in netlist order.

    Returns
    -------
    tuple of BomLine
        The window comparators, the latching trigger, the RC and its latch resistor (E96 1 %), the switches and
        the safe-state resistor (E24, 5 %); SI values.
    """
    from shuntcircuit.spice.writer import FS_TRIP

    names = ", ".join(u for u, _ in nics)
    n_sw = 1 + sum(2 if o == "ocs" else 1 for _, o in nics)

    def e96(designator, value, nodes, note):
        return _e96_resistor(circuit, designator, value, nodes, note)

    return (
        BomLine(
            circuit,
            "FS_WIN",
            "comparator",
            note=(
                f"LM339 quad comparator: window |V(out) - V(ref)| > {fs.v_threshold:.3g} V on the outputs of {names} "
                "(the fail-safe's growth detector; open-collector wired-OR flag)"
            ),
        ),
        BomLine(
            circuit,
            "FS_TRIG",
            "comparator",
            note=(
                f"LM393 (one half): the fail-safe's latching trigger, trips at {FS_TRIP:g} of the flag; latched by "
                "RSV_FSl until a power cycle or the reset button (a push button across CSV_FSt)"
            ),
        ),
        e96(
            "RSV_FSt",
            fs.r_timer,
            ("SV_FSdet", "SV_FSf"),
            f"fail-safe RC: trips after {fs.t_hold * 1e3:g} ms on the threshold",
        ),
        e96("RSV_FSl", fs.r_latch, ("SV_FSq", "SV_FSf"), "fail-safe latch: holds the RC node at 1/4 once tripped"),
        _timing_capacitor(
            circuit, "CSV_FSt", fs.c_timer, ("SV_FSf", "b"), "fail-safe RC (timing only: film, e.g. PET)"
        ),
        BomLine(
            circuit,
            "FS_SW",
            "analog-switch",
            note=(
                f"DG412 quad SPST analog switch at +/-15 V ({n_sw} used; {fs.r_on:g} ohm max on): the safe state, "
                "each NIC output held at its reference and the safe resistor across the patch, closed while latched"
            ),
        ),
        BomLine(
            circuit,
            "RSV_FSa",
            "resistor",
            value=fs.r_safe,
            rounded=float(round_to_series(fs.r_safe, "E24")),
            unit="ohm",
            series="E24",
            tolerance=0.05,
            nodes=("SV_FSa", "b"),
            note="the fail-safe's passive shunt across the patch while latched",
        ),
    )


def clamp_bom_lines(clamp, circuit: str, nics) -> tuple[BomLine, ...]:
    """The op-amp input protection of a netlist for building: per NIC a series resistor and a Schottky pair.

    Parameters
    ----------
    clamp : shuntcircuit.spice.writer.InputClamp
        The protection written into the netlist.
    circuit : str
        The netlist name (``SHUNT_<circuit>``).
    nics : sequence of (str, str, str)
        (NIC name, its port node, its op-amp pin node) in netlist order (the ``RIN_<U>`` cards of the netlist).

    Returns
    -------
    tuple of BomLine
        Per NIC: ``RIN_<U>`` (E24, 1 %, thin film) and ``DIN_<U>`` (BAT54S: series pair from the pin to the
        supplies); SI values.
    """
    lines = []
    for u, port, pin in nics:
        lines.append(
            BomLine(
                circuit,
                f"RIN_{u}",
                "resistor",
                value=clamp.r_series,
                rounded=float(round_to_series(clamp.r_series, "E24")),
                unit="ohm",
                series="E24",
                tolerance=0.01,
                nodes=(port, pin),
                note=(
                    f"input protection of {u}: in series with its port-side op-amp input; a 100 V patch drives "
                    f"{(100.0 - clamp.supply) / clamp.r_series * 1e3:.1f} mA into the clamp"
                ),
            )
        )
        lines.append(
            BomLine(
                circuit,
                f"DIN_{u}",
                "diode",
                nodes=(pin, "supplies"),
                note=(
                    f"BAT54S Schottky pair from {pin} to +/-{clamp.supply:g} V: the pin stays within the supply "
                    "+ 0.3 V (the TL07x input range is the supply)"
                ),
            )
        )
    return tuple(lines)
