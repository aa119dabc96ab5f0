"""The shunts as a bench would build them: catalogue op-amps, standard values, trims, inductor limits, part ratings.

From the recommended ideal-valued shunt of each patch stage 5 makes the circuit that would be soldered and
checks *that* circuit (docs/hardware.md); this module holds the circuit and what it is made of, the stage and its
checks are :mod:`shuntcircuit.design.built_checks` (:func:`~shuntcircuit.design.built_checks.build_shunts`):

1. **Realisation** with NICs on the configured catalogue op-amp (:mod:`shuntcircuit.circuits.opamps`); the
   linear checks model it as single-pole ``(A0, GBW)`` with the configured GBW spread (:func:`with_opamp`), the
   ngspice netlist "for building" carries its full macro-model (rails, slew, current limit, bias, offset).
2. **Standard values** (:func:`shuntcircuit.design.trims.rounded_tree`: E96 resistors, E24 capacitors by default)
   and **trims**: the gain resistor ``R2`` of every NIC is a trimmer set so that the NIC's converted element
   (``C_ref R2 / R1``) equals its design value; it absorbs the tolerance and rounding of the reference
   capacitor and of ``R1`` (:func:`nic_trims`, :func:`compensate`, :func:`trim_targets`); the procedure's last
   step says which measurement of the bonded patch removes which uncertainty (:func:`uncertainty_step`).
3. **Part ratings** at the stated level (:func:`element_ratings`) for the BOM.
4. **Inductors**: the largest series resistance and the lowest self-resonance each inductor may have with
   the design still stable over the drift range and within one percentage point of its reduction
   (:func:`inductor_specs`).
5. **The result** of one patch, the circuit with its checks: :class:`BuiltShunt`.

SI units throughout (ohm, F, H, Hz, V, A, W).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.circuits.oneport import C, Element, OnePort, Parallel, R, Series
from shuntcircuit.circuits.values import ceil_to_series, floor_to_series
from shuntcircuit.design import bom as bom_mod
from shuntcircuit.design.parts import BomOptions, inductor_construction, si_text
from shuntcircuit.design.potentiometers import trimmer_end_resistance
from shuntcircuit.design.trims import trim_for
from shuntcircuit.stability.as_built import LeakLimit
from shuntcircuit.transducer import piezo

__all__ = [
    "with_opamp",
    "nic_trims",
    "compensate",
    "InductorSpec",
    "inductor_specs",
    "with_inductor_specs",
    "element_ratings",
    "BuiltShunt",
    "MODEL_VARIANTS",
    "uncertainty_step",
]


def _map(node: OnePort, fn: Callable[[OnePort], OnePort | None]) -> OnePort:
    """The tree with ``fn`` applied to every node (children first); ``fn`` returns a replacement or None."""
    if isinstance(node, Series | Parallel):
        node = type(node)(tuple(_map(p, fn) for p in node.parts))
    elif isinstance(node, NIC):
        node = dataclasses.replace(node, Zn=_map(node.Zn, fn))
    out = fn(node)
    return node if out is None else out


def with_opamp(tree: OnePort, A0: float | None, GBW: float | None) -> OnePort:
    """``tree`` with every NIC's and GIC's op-amp set to ``(A0, GBW)`` (None, None: ideal; GBW in Hz).

    Parameters
    ----------
    tree : OnePort
        A realised shunt (NIC form).
    A0 : float or None
        Open-loop DC gain (dimensionless).
    GBW : float or None
        Gain-bandwidth product, Hz.

    Returns
    -------
    OnePort
    """

    def fn(node):
        if isinstance(node, NIC | GIC):
            return dataclasses.replace(node, A0=A0, GBW=GBW)
        return None

    return _map(tree, fn)


def _reference_capacitor(nic: NIC) -> Element | None:
    caps = [e for e in nic.Zn.elements() if e.kind == "C"]
    return caps[0] if len(caps) == 1 else None


def nic_trims(tree: OnePort, options: BomOptions, spread: float | None = None, check_f: float = 1e3) -> tuple:
    """One trim per NIC with a single reference capacitor: its gain resistor ``R2_<U>`` (fixed E-series part
    in series with a trimmer), with a range that covers the reference capacitor's and ``R1``'s tolerance and
    rounding, and the bench procedure. The fixed part at ``+tolerance`` plus the trimmer's end resistance
    (Bourns 3296: 1 % of its value or 2 ohm, :func:`shuntcircuit.design.potentiometers.trimmer_end_resistance`)
    stays at or below the bottom of the range.

    The NIC converts ``Zn`` into ``-Zn R1 / R2``: a reference capacitor ``C_ref`` becomes ``-C_ref R2 / R1``.
    Setting ``R2 = C_target R1 / C_ref`` with the *measured* ``C_ref`` and ``R1`` makes the negative
    capacitance exact to the trim resolution whatever the capacitor's tolerance.

    Parameters
    ----------
    tree : OnePort
        The realised shunt (exact values).
    options : BomOptions
        Series, tolerances and trim resolution.
    spread : float, optional
        Relative range the trim must cover either way; default: capacitor tolerance + its largest rounding
        error + resistor tolerance, plus 20 %.
    check_f : float
        Frequency (Hz) of the final check: the shunt's impedance there, stated in the procedure.

    Returns
    -------
    tuple of Trim
    """
    out = []
    rounding = 0.5 * (max(_series_steps(options.capacitor_series)) - 1.0)
    need = (
        spread
        if spread is not None
        else 1.2 * (options.capacitor_tolerance + rounding + options.resistor_tolerance + options.trim_resolution)
    )
    z = complex(tree.impedance(np.array([float(check_f)]))[0])
    phase = math.degrees(math.atan2(z.imag, z.real))
    zt = f"|Z| = {_eng(abs(z), 'ohm')}, phase {phase:+.1f} deg at {_eng(check_f, 'Hz')}"
    for nic in tree.nics():
        cref = _reference_capacitor(nic)
        if cref is None:
            continue
        base = trim_for(tree, f"R2_{nic.name}", options)
        lo, hi = nic.R2 * (1.0 - need), nic.R2 * (1.0 + need)
        tol = base.fixed_tolerance
        end = 0.0  # the trimmer's end resistance: the pair's bottom is fixed + end
        for _ in range(3):
            fixed = float(floor_to_series((lo - end) / (1.0 + tol), base.fixed_series))
            span = (hi - fixed * (1.0 - tol)) / (1.0 - base.trimmer_tolerance)
            trimmer = float(ceil_to_series(span, "1-2-5"))
            if trimmer_end_resistance(trimmer) <= end:
                break
            end = trimmer_end_resistance(trimmer)
        c_target = abs(cref.value) * nic.R2 / nic.R1
        measure = (
            f"C_ref = {cref.name} (reference capacitor of NIC {nic.name}) with an LCR meter at 1 kHz, and "
            f"R1_{nic.name} with an ohmmeter, before assembly"
        )
        adjust = f"trimmer {base.trimmer} in series with {base.designator} ({_eng(fixed, 'ohm')})"
        procedure = (
            f"measure {measure}; set R2_{nic.name} = {base.trimmer} + {base.designator} to "
            f"{_eng(c_target, 'F')} x R1_{nic.name} / C_ref (nominal {_eng(nic.R2, 'ohm')}) within "
            f"{options.trim_resolution:.1%}, so that NIC {nic.name} presents -{_eng(c_target, 'F')}; after assembly, "
            f"powered, patch disconnected, with every trim set: the shunt's small-signal impedance must read {zt} "
            f"within 1 % (0.1 V drive)"
        )
        out.append(
            dataclasses.replace(
                base,
                trim_min=lo,
                trim_max=hi,
                fixed=fixed,
                trimmer_value=trimmer,
                measure=measure,
                adjust=adjust,
                procedure=procedure,
            )
        )
    return tuple(out)


def uncertainty_step(measured, cp_uncertainty: float = 0.0) -> str:
    """The step of the trim procedure that says which measurement of the bonded patch removes which uncertainty of
    the design (docs/piezo.md, "Measured capacitances").

    ``C_blocked`` (impedance analyser at the top of the band or above, minus the model's small plate part) removes
    the membrane-term spread: the high-frequency bound of a parallel negative capacitance, the lower drift bound.
    ``C_lowfreq`` (quasi-static charge measurement well below the first plate mode) removes the moment-arm spread:
    the coupling, the upper drift bound and the DC end. The NIC trims themselves remove the reference capacitors'
    and ``R1``'s tolerance.

    Parameters
    ----------
    measured : iterable of str
        The capacitances given as measured (``"C_blocked"``, ``"C_lowfreq"``), or ``"admittance"``: the patch
        was identified from its measured admittance.
    cp_uncertainty : float
        Relative uncertainty of the blocked capacitance the design holds.

    Returns
    -------
    str
    """
    measured = set(measured)
    if "admittance" in measured:
        held = f"; it holds +/-{cp_uncertainty:.1%} on C_b" if cp_uncertainty else ""
        return (
            "the design stands on the patch identified from its measured admittance (C_b, gamma, K"
            + held
            + " and the fit's gamma uncertainty); re-measure it if the patch is re-bonded or replaced, and rerun "
            "the design"
        )
    what = {
        "C_blocked": "C_blocked (impedance analyser at the top of the band or above, minus the model's plate part; "
        "removes the membrane-term spread: the lower drift bound)",
        "C_lowfreq": "C_lowfreq (quasi-static charge measurement below the first plate mode; removes the moment-arm "
        "spread: the upper drift bound and the DC end)",
    }
    todo = [what[k] for k in ("C_blocked", "C_lowfreq") if k not in measured]
    done = [k for k in ("C_blocked", "C_lowfreq") if k in measured]
    held = f"the design holds +/-{cp_uncertainty:.1%} on the blocked capacitance" if cp_uncertainty else ""
    if not todo:
        return (
            "the design stands on the measured C_blocked and C_lowfreq"
            + (f" ({held})" if held else "")
            + "; re-measure both if the patch is re-bonded or replaced, and rerun the design"
        )
    return (
        ("the design stands on the measured " + " and ".join(done) + " and " if done else "the design stands on ")
        + "the model's "
        + " and ".join(k for k in ("C_blocked", "C_lowfreq") if k not in measured)
        + " (it holds across the model variants"
        + (f" and {held}" if held else "")
        + "); to remove that spread, measure on the bonded patch (shunt disconnected) "
        + " and ".join(todo)
        + ", give them in [[patches]] and rerun the design: the trim targets follow"
    )


def _series_steps(series: str) -> list[float]:
    from shuntcircuit.circuits.values import E_SERIES

    v = list(E_SERIES[series]) + [10.0 * E_SERIES[series][0]]
    return [b / a for a, b in zip(v[:-1], v[1:], strict=True)]


def _eng(x: float, unit: str) -> str:
    return si_text(x, unit)


def compensate(tree: OnePort, targets: dict, resolution: float = 0.0, rng=None) -> OnePort:
    """``tree`` with each trimmed NIC's ``R2`` set so that ``C_ref R2 / R1`` equals its target.

    Parameters
    ----------
    tree : OnePort
        A realised shunt whose parts may be off their design values (rounded, or drawn within tolerance).
    targets : dict
        NIC name -> the converted capacitance ``C_ref R2 / R1`` of the design, F.
    resolution : float
        Relative trim resolution; with ``rng`` the setting is off by a uniform draw within it.
    rng : numpy.random.Generator, optional
        Draws the trim error (None: exact setting).

    Returns
    -------
    OnePort
    """

    def fn(node):
        if isinstance(node, NIC) and node.name in targets:
            cref = _reference_capacitor(node)
            err = 1.0 if rng is None else 1.0 + resolution * float(rng.uniform(-1.0, 1.0))
            return dataclasses.replace(node, R2=targets[node.name] * node.R1 / abs(cref.value) * err)
        return None

    return _map(tree, fn)


def trim_targets(tree: OnePort, trims) -> dict:
    """NIC name -> ``C_ref R2 / R1`` (F) of the design, for the NICs whose ``R2`` is trimmed."""
    names = {t.designator for t in trims}
    out = {}
    for nic in tree.nics():
        cref = _reference_capacitor(nic)
        if cref is not None and f"R2_{nic.name}" in names:
            out[nic.name] = abs(cref.value) * nic.R2 / nic.R1
    return out


# ----------------------------------------------------------------------------------------------- inductors
@dataclass(frozen=True)
class InductorSpec:
    """What a passive inductor of the design must meet.

    Attributes
    ----------
    designator : str
        Element name in the netlist.
    inductance : float
        Design value, H.
    current_rms, current_peak : float
        Current at the stated excitation level, A (NaN if not computed).
    esr_max : float
        Largest series resistance (DC resistance + losses in the band) with which the design stays stable
        over the drift range and within ``tolerance_points`` of its reduction, ohm (``inf``: not limiting up
        to 1e6 ohm).
    srf_min : float
        Lowest self-resonant frequency (parallel winding capacitance) allowed by the same criterion, Hz.
    tolerance_points : float
        Loss of the % of the Eq. (6) reduction allowed (fraction, e.g. 0.01).
    construction : str
        How it is made: a catalogue signal inductor up to 10 mH, else a wound gapped ferrite pot core with its
        winding spec checked against ``esr_max``, ``srf_min`` and the flux at ``current_peak``
        (:func:`shuntcircuit.design.parts.inductor_construction`); default: that rule for these fields.
    """

    designator: str
    inductance: float
    current_rms: float
    current_peak: float
    esr_max: float
    srf_min: float
    tolerance_points: float
    construction: str = ""

    def __post_init__(self):
        if not self.construction:
            c = inductor_construction(self.inductance, self.esr_max, self.srf_min, self.current_peak)
            object.__setattr__(self, "construction", c)

    def text(self) -> str:
        esr = "any" if math.isinf(self.esr_max) else f"<= {_eng(self.esr_max, 'ohm')}"
        srf = "any" if self.srf_min <= 0 else f">= {_eng(self.srf_min, 'Hz')}"
        cur = "" if math.isnan(self.current_peak) else f", peak current {_eng(self.current_peak, 'A')}"
        return (
            f"{self.designator}: {_eng(self.inductance, 'H')}{cur}, series resistance {esr}, self-resonance {srf}, "
            f"construction: {self.construction}"
        )

    def to_dict(self) -> dict:
        from shuntcircuit._io import jsonable

        return jsonable(dataclasses.asdict(self))


def _with_inductor(tree: OnePort, name: str, esr: float = 0.0, cpar: float = 0.0) -> OnePort:
    def fn(node):
        if isinstance(node, Element) and node.kind == "L" and node.name == name:
            out = node
            if esr > 0:
                out = out + R(esr, f"{name}_esr")
            if cpar > 0:
                out = out | C(cpar, f"{name}_cw")
            return out
        return None

    return _map(tree, fn)


def inductor_specs(
    tree: OnePort,
    ok: Callable[[OnePort], bool],
    fraction: Callable[[OnePort], float],
    *,
    currents: dict | None = None,
    tolerance_points: float = 0.01,
    steps: int = 14,
) -> tuple[InductorSpec, ...]:
    """The series-resistance and self-resonance limits of every passive inductor of ``tree``.

    Bisection (``steps`` halvings on a log scale) of the largest series resistance ``R_s`` and of the largest
    winding capacitance ``C_w`` (self-resonance ``1 / (2 pi sqrt(L C_w))``) for which ``ok(tree')`` holds and
    ``fraction(tree')`` stays within ``tolerance_points`` of ``fraction(tree)``; each is searched with the other
    at zero. ``ok`` is the caller's as-built check (e.g. drift range on the plate at every leak).

    Parameters
    ----------
    tree : OnePort
        The built shunt.
    ok : callable
        ``ok(tree) -> bool``.
    fraction : callable
        ``fraction(tree) -> float``: the % of the Eq. (6) reduction (as a fraction).
    currents : dict, optional
        Designator -> (rms, peak) current, A.
    tolerance_points : float
        Allowed loss of the fraction (e.g. 0.01 = one percentage point).
    steps : int
        Bisection steps.

    Returns
    -------
    tuple of InductorSpec
    """
    base = fraction(tree)
    out = []
    for e in tree.elements():
        if e.kind != "L" or e.value <= 0:
            continue

        def good(t):
            return ok(t) and fraction(t) >= base - tolerance_points

        def largest(make, lo, hi):
            if good(make(hi)):
                return hi
            if not good(make(lo)):
                return 0.0
            for _ in range(steps):
                mid = math.sqrt(lo * hi)
                lo, hi = (mid, hi) if good(make(mid)) else (lo, mid)
            return lo

        esr = largest(lambda r, n=e.name: _with_inductor(tree, n, esr=r), 1e-3, 1e6)
        cw = largest(lambda c, n=e.name: _with_inductor(tree, n, cpar=c), 1e-15, 1e-6)
        srf = 0.0 if cw >= 1e-6 else (math.inf if cw <= 0 else 1.0 / (2 * math.pi * math.sqrt(e.value * cw)))
        cur = (currents or {}).get(e.name, (math.nan, math.nan))
        out.append(
            InductorSpec(
                e.name,
                float(e.value),
                float(cur[0]),
                float(cur[1]),
                math.inf if esr >= 1e6 else esr,
                srf,
                tolerance_points,
            )
        )
    return tuple(out)


def with_inductor_specs(lines, specs) -> tuple:
    """The BOM ``lines`` with each inductor's ``construction`` taken from its :class:`InductorSpec` in ``specs``
    (the winding spec checked against the limits the circuit allows); other lines unchanged."""
    by_name = {s.designator: s for s in specs}
    return tuple(
        dataclasses.replace(ln, construction=by_name[ln.designator].construction)
        if ln.kind == "inductor" and ln.designator in by_name
        else ln
        for ln in lines
    )


# ------------------------------------------------------------------------------------------------ ratings
def element_ratings(tree: OnePort, f, S_V, crest_factor: float) -> dict:
    """Voltage, current and power of every passive part of ``tree`` with the patch voltage PSD ``S_V``.

    Parameters
    ----------
    tree : OnePort
        The built shunt (NIC form).
    f : ndarray
        Frequencies of ``S_V``, Hz.
    S_V : ndarray
        One-sided PSD of the terminal (patch) voltage, V^2/Hz.
    crest_factor : float
        Peak-to-rms ratio of the peak estimates.

    Returns
    -------
    dict
        Designator -> ``{"voltage": peak V, "current": peak A, "power": mean W, "current_rms": A}``.
    """
    from shuntcircuit.stability.mna import oneport_response

    f = np.asarray(f, dtype=float)
    resp = oneport_response(tree, f)
    lines = bom_mod.bill_of_materials(tree, "X")
    out = {}
    for ln in lines:
        if ln.kind not in ("resistor", "capacitor", "inductor") or len(ln.nodes) != 2:
            continue
        na, nb = ln.nodes
        va = resp.nodes.get(na, 0.0) if na != "b" else 0.0
        vb = resp.nodes.get(nb, 0.0) if nb != "b" else 0.0
        H = np.asarray(va) - np.asarray(vb)
        w = 2 * np.pi * f
        Y = {"resistor": 1.0 / ln.value, "capacitor": 1j * w * ln.value, "inductor": 1.0 / (1j * w * ln.value)}[ln.kind]
        v_ms = float(np.trapezoid(np.abs(H) ** 2 * S_V, f))
        i_ms = float(np.trapezoid(np.abs(H * Y) ** 2 * S_V, f))
        p = v_ms / ln.value if ln.kind == "resistor" else 0.0
        out[ln.designator] = {
            "voltage": crest_factor * math.sqrt(v_ms),
            "current": crest_factor * math.sqrt(i_ms),
            "power": p,
            "current_rms": math.sqrt(i_ms),
        }
    return out


# ---------------------------------------------------------------------------------------------- the result
@dataclass(frozen=True)
class BuiltShunt:
    """One patch's shunt as it would be built, with the checks of that circuit.

    Attributes
    ----------
    name : str
        Patch name.
    part : str
        The catalogue op-amp.
    supply : float
        Symmetric supply, V (+/-).
    realised : OnePort
        The NIC realisation with exact values.
    built : OnePort
        Rounded values, trimmed ``R2`` set to compensate (what the "for building" netlist holds).
    trims : tuple of Trim
    bom : tuple of BomLine
    check : object
        The as-built check of ``built`` on the infinite plate (:class:`shuntcircuit.stability.as_built.AsBuiltCheck`).
    fraction : float
        % of the Eq. (6) reduction of ``built`` with the part's nominal single-pole model (fraction).
    headroom : object
        :class:`shuntcircuit.experiment.headroom.PatchHeadroom` at the stated level (or None).
    monte_carlo : object
        :class:`shuntcircuit.stability.tolerance.MonteCarloResult` (or None). Draw ``k`` is checked under model
        ``monte_carlo_models[k mod len(monte_carlo_models)]``.
    inductors : tuple of InductorSpec
    notes : tuple of str
    variants : dict
        Model variant name -> the one-patch check as built under it.
    monte_carlo_models : tuple of str
        The electromechanical models the Monte Carlo's draws cycle over (the default model first).
    leak_limit : LeakLimit or None
        The leak resistances across the patch the built circuit's DC root holds, for every op-amp model of the
        checks (:func:`shuntcircuit.stability.as_built.smallest_leak` on the patch's static capacitance).
    """

    name: str
    part: str
    supply: float
    realised: OnePort
    built: OnePort
    trims: tuple
    bom: tuple
    check: object
    fraction: float
    headroom: object = None
    monte_carlo: object = None
    inductors: tuple = ()
    notes: tuple = ()
    variants: dict = dataclasses.field(default_factory=dict)
    monte_carlo_models: tuple = ()
    leak_limit: LeakLimit | None = None

    @property
    def clips(self) -> bool:
        """Whether an op-amp clips (peak estimate beyond swing or current limit) at the stated level."""
        return self.headroom is not None and self.headroom.headroom < 1.0

    @property
    def stable(self) -> bool:
        """The one-patch check as built holds under the default model and every model variant."""
        return bool(self.check.stable and all(c.stable for c in self.variants.values()))

    def to_dict(self) -> dict:
        from shuntcircuit._io import jsonable

        return jsonable(
            {
                "patch": self.name,
                "opamp": {"part": self.part, "supply_V": self.supply},
                "fraction_of_eq6": self.fraction,
                "as_built": self.check.to_dict() if self.check is not None else None,
                "as_built_model_variants": {k: c.to_dict() for k, c in self.variants.items()},
                "headroom": None if self.headroom is None else self.headroom.to_dict(),
                "clips_at_stated_level": self.clips,
                "trims": [
                    {
                        "designator": t.designator,
                        "trimmer": t.trimmer,
                        "fixed": t.fixed,
                        "trimmer_value": t.trimmer_value,
                        "range": [t.trim_min, t.trim_max],
                        "procedure": t.procedure,
                    }
                    for t in self.trims
                ],
                "bom": bom_mod.bom_to_dict(self.bom),
                "monte_carlo": None if self.monte_carlo is None else self.monte_carlo.to_dict(),
                "monte_carlo_models": list(self.monte_carlo_models),
                "inductors": [i.to_dict() for i in self.inductors],
                "notes": list(self.notes),
                "leak_limit": None
                if self.leak_limit is None
                else {
                    "smallest_ohm": self.leak_limit.smallest,
                    "checked_from_ohm": self.leak_limit.checked_from,
                    "bench_minimum_ohm": self.leak_limit.bench_minimum,
                    "largest_ohm": self.leak_limit.largest,
                    "dc_conductance_S": self.leak_limit.G0,
                    "net_dc_capacitance_F": self.leak_limit.C_net,
                    "bench": self.leak_limit.bench_advice(),
                },
            }
        )


#: the electromechanical model variants (one place: :data:`shuntcircuit.transducer.piezo.MODEL_VARIANTS`)
MODEL_VARIANTS = piezo.MODEL_VARIANTS


#: the fail-safe's threshold over the largest op-amp output peak at the stated level (its crest-factor peak)
FAILSAFE_MARGIN = 1.6


def opamp_swing_of(b) -> float:
    """The output swing of a built circuit's catalogue op-amp at its supply, V."""
    from shuntcircuit.circuits.opamps import opamp_by_name

    return float(opamp_by_name(b.part).swing_at(b.supply))


def failsafe_for(b):
    """The fail-safe of a scheduled built circuit: its threshold :data:`FAILSAFE_MARGIN` times the largest op-amp
    output peak at the stated level (``b.headroom``), at most 2 V inside the swing (the latch supervisor watches
    the last volt), at least the writer's 2.8 V; half the swing when the swing was not computed.

    Parameters
    ----------
    b : BuiltShunt
        The built circuit (``part``, ``supply``, ``headroom``).

    Returns
    -------
    shuntcircuit.spice.writer.FailSafe
    """
    from shuntcircuit.spice.writer import FailSafe

    swing = opamp_swing_of(b)
    peaks = [] if b.headroom is None else [o.v_peak for o in b.headroom.opamps]
    level = FAILSAFE_MARGIN * max(peaks) if peaks else 0.5 * swing
    return FailSafe(v_threshold=float(max(2.8, min(level, swing - 2.0))))
