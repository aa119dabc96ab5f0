"""The shunts as a bench would build them: catalogue op-amps, standard values, trims, leakage, signal swing.

From the recommended ideal-valued shunt of each patch this stage makes the circuit that would be soldered and
checks *that* circuit (docs/hardware.md):

1. **Realisation** with NICs on the configured catalogue op-amp (:mod:`shuntcircuit.circuits.opamps`); the
   linear checks model it as single-pole ``(A0, GBW)`` with the configured GBW spread, the ngspice netlist
   "for building" carries its full macro-model (rails, slew, current limit, bias, offset).
2. **Standard values** (:func:`shuntcircuit.design.trims.rounded_tree`: E96 resistors, E24 capacitors by default)
   and **trims**: the gain resistor ``R2`` of every NIC is a trimmer set so that the NIC's converted element
   (``C_ref R2 / R1``) equals its design value; it absorbs the tolerance and rounding of the reference
   capacitor and of ``R1`` (:func:`nic_trims`, :func:`compensate`).
3. **Checks of the built circuit** at every leak of ``[hardware] leak_resistance`` and op-amp model: the
   drift range on the infinite plate (one patch) and with all patches on the modal plate, the blocked loop.
4. **Signal swing** at ``[excitation]`` (:mod:`shuntcircuit.experiment.headroom`): patch voltage, op-amp output
   voltages and currents, headroom, the largest level before clipping; the part ratings of the BOM.
5. **Tolerance Monte Carlo** (seeded): the share of draws that pass the as-built check with the trims set
   (the draws cycle over the default electromechanical model and the model variants, so the yield covers the
   model spread and the tolerances together), and the spread of the % of the Eq. (6) reduction (default model).
6. **Inductors**: the largest series resistance and the lowest self-resonance each inductor may have with
   the design still stable over the drift range and within one percentage point of its reduction.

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
from shuntcircuit.circuits.topologies import with_leak
from shuntcircuit.circuits.values import ceil_to_series, floor_to_series
from shuntcircuit.design import bom as bom_mod
from shuntcircuit.design.parts import BomOptions, si_text
from shuntcircuit.design.trims import part_draws, rounded_tree, trim_for
from shuntcircuit.stability.tolerance import tolerance_monte_carlo
from shuntcircuit.transducer import piezo

__all__ = [
    "with_opamp",
    "nic_trims",
    "compensate",
    "InductorSpec",
    "inductor_specs",
    "element_ratings",
    "BuiltShunt",
    "build_shunts",
    "MODEL_VARIANTS",
    "uncertainty_step",
    "CyclingCheck",
    "variant_checks",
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
    rounding, and the bench procedure.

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
        fixed = float(floor_to_series(lo / (1.0 + tol), base.fixed_series))
        span = (hi - fixed * (1.0 - tol)) / (1.0 - base.trimmer_tolerance)
        trimmer = float(ceil_to_series(span, "1-2-5"))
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
        The capacitances given as measured (``"C_blocked"``, ``"C_lowfreq"``).
    cp_uncertainty : float
        Relative uncertainty of the blocked capacitance the design holds.

    Returns
    -------
    str
    """
    measured = set(measured)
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
    """

    designator: str
    inductance: float
    current_rms: float
    current_peak: float
    esr_max: float
    srf_min: float
    tolerance_points: float

    def text(self) -> str:
        esr = "any" if math.isinf(self.esr_max) else f"<= {_eng(self.esr_max, 'ohm')}"
        srf = "any" if self.srf_min <= 0 else f">= {_eng(self.srf_min, 'Hz')}"
        cur = "" if math.isnan(self.current_peak) else f", peak current {_eng(self.current_peak, 'A')}"
        return f"{self.designator}: {_eng(self.inductance, 'H')}{cur}, series resistance {esr}, self-resonance {srf}"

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
            }
        )


def _check_models(part, spread: float) -> tuple:
    """The op-amp models of the built circuit's checks: ideal and the part's single pole, GBW x/ ``spread``."""
    from shuntcircuit.stability.as_built import opamp_models

    return opamp_models(part.A0, part.GBW, spread)


def built_check(host, tree: OnePort, models, leaks, drift: float, margin: float, n_points: int = 4000):
    """The argument-principle check of a built tree on the host's infinite plate (one patch), every op-amp
    model and leak; an :class:`~shuntcircuit.stability.as_built.AsBuiltCheck`."""
    from shuntcircuit.stability.as_built import check_over
    from shuntcircuit.stability.nyquist import nyquist_check

    src = host.nyquist_source()
    return check_over(
        models,
        leaks,
        lambda m: with_opamp(tree, *m),
        lambda t, r: nyquist_check(src, with_leak(t, r), 1e9, Cp=host.Cp, n_points=n_points),
        drift=drift,
        margin=margin,
        host="infinite plate, one patch, as built (standard values, trimmed)",
    )


def built_modal_check(source, trees, models, leaks, drift: float, margin: float):
    """All built trees on the modal plate (:func:`~shuntcircuit.stability.nyquist_matrix.nyquist_check_multi`),
    every op-amp model but the ideal one, and every leak; an :class:`~shuntcircuit.stability.as_built.AsBuiltCheck`."""
    from shuntcircuit.stability.as_built import check_over
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi

    return check_over(
        (m for m in models if m[0] is not None),
        leaks,
        lambda m: [with_opamp(t, *m) for t in trees],
        lambda ts, r: nyquist_check_multi(source, [with_leak(t, r) for t in ts], 1e9),
        drift=drift,
        margin=margin,
        host=f"modal plate, {len(trees)} patches, as built (standard values, trimmed)",
    )


class CyclingCheck:
    """``check(tree)`` of the tolerance Monte Carlo: draw ``k`` is checked as ``check(hosts[k mod len(hosts)],
    tree)`` (e.g. the default model first, then the model variants), so the draws cover the electromechanical model
    spread together with the parts' tolerances at the cost of one check per draw. The Monte Carlo calls it once per
    draw, in draw order."""

    def __init__(self, hosts, check):
        self.hosts, self.check, self.k = tuple(hosts), check, 0

    def __call__(self, tree) -> bool:
        host = self.hosts[self.k % len(self.hosts)]
        self.k += 1
        return self.check(host, tree)


def _one_patch_checks(
    i, bt, host, targets, models, leaks, drift, margin, options, hardware, fraction, currents, variant_hosts=()
):
    """The one-patch as-built check, the fraction, the tolerance Monte Carlo (its draws cycling over the default
    model and ``variant_hosts``) and the inductor limits of a built tree (see :func:`build_shunts`)."""
    chk = built_check(host, bt, models, leaks, drift, margin)
    frac = float(fraction(i, bt))
    nominal = models[2] if len(models) > 2 else models[-1]

    def quick_on(h, t, _rng=None):
        t = compensate(t, targets, options.trim_resolution, _rng)
        return built_check(h, t, (nominal,), leaks, drift, margin, n_points=1500).stable

    def quick(t, _rng=None):
        return quick_on(host, t, _rng)

    mc = None
    if hardware.tolerance_draws:
        rng_trim = np.random.default_rng(hardware.seed + 1 + i)
        cycling = CyclingCheck((host, *(h for _, h in variant_hosts)), lambda h, t: quick_on(h, t, _rng=rng_trim))
        mc = tolerance_monte_carlo(
            part_draws(bt, options),
            cycling,
            lambda t: float(fraction(i, compensate(t, targets))),
            n=hardware.tolerance_draws,
            rng=hardware.seed + i,
        )
    inductors = inductor_specs(bt, quick, lambda t: float(fraction(i, t)), currents=currents, steps=8)
    return chk, frac, mc, inductors


def build_shunts(
    names,
    shunts,
    hosts,
    *,
    plate,
    patches,
    band,
    opamp,
    stability,
    hardware,
    excitation,
    modal_source,
    fraction: Callable[[int, OnePort], float],
    values: dict | None = None,
    variant_hosts=None,
    variant_values=(),
    measured=None,
    cp_uncertainty: float = 0.0,
    say=None,
):
    """Stage 5: each recommended shunt as it would be built (module docstring), checked as built.

    Parameters
    ----------
    names : sequence of str
        Patch names.
    shunts : sequence of OnePort or None
        The recommended ideal-valued shunt of each patch (None: nothing to build).
    hosts : sequence of HostModel
        Each patch's host model of the search (infinite plate).
    plate : Plate
    patches : sequence
        The piezo patches (as the modal source was built from).
    band : (float, float)
        The fit band, Hz.
    opamp, stability, hardware, excitation : config options
        ``opamp.part``/``supply``; ``stability.drift``/``drift_margin``/``gbw_spread``; ``hardware`` leak,
        series, Monte Carlo; ``excitation`` level.
    modal_source : PlateSourceMatrix
        All patches on the modal plate.
    fraction : callable
        ``fraction(i, tree)``: % of the Eq. (6) reduction (fraction) of patch ``i`` with ``tree``.
    values : dict, optional
        ``Cp`` (F), ``gamma`` (N/V), ``stiffness`` (N/m) per patch, as the job computed them (measured
        capacitances included); None: from the patches.
    variant_hosts : sequence of sequence of (str, HostModel), optional
        Per patch, the hosts of the other electromechanical model variants: the one-patch check as built runs on
        each too (:attr:`BuiltShunt.variants`).
    variant_values : sequence of (str, dict)
        The other model variants' patch values (as ``values``): all built shunts on the modal plate under each
        (the same basis, so the modal sum is shared).
    measured : sequence of tuple of str, optional
        Per patch, the capacitances the config gives as measured (``PatchSpec.measured``); the trim procedure
        says which measurement of the bonded patch removes which uncertainty (:func:`uncertainty_step`).
    cp_uncertainty : float
        The blocked capacitance's relative uncertainty the design holds (``[uncertainty] capacitance``).
    say : callable, optional
        Progress lines.

    Returns
    -------
    built : tuple of BuiltShunt or None
        One per patch.
    modal : AsBuiltCheck or None
        All built shunts on the modal plate.
    modal_variants : dict
        Variant name -> the same check under that variant.
    """
    from shuntcircuit.circuits import realise
    from shuntcircuit.circuits.opamps import opamp_by_name
    from shuntcircuit.experiment.headroom import ExcitationLevel, patch_headroom
    from shuntcircuit.stability.as_built import MODAL_FCUT
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    say = say or (lambda _m: None)
    if any(sh is None for sh in shunts):
        return (None,) * len(shunts), None, {}
    part = opamp_by_name(opamp.part)
    supply = part.supply if opamp.supply is None else float(opamp.supply)
    options = BomOptions(resistor_series=hardware.resistor_series, capacitor_series=hardware.capacitor_series)
    leaks = hardware.leak_values
    models = _check_models(part, stability.gbw_spread)
    drift, margin = stability.required_drift, stability.drift_margin
    realised, built, trims_all, targets_all = [], [], [], []
    for sh in shunts:
        rz = realise(sh, R1=10e3, R2=10e3 * hardware.nic_ratio, A0=part.A0, GBW=part.GBW)
        keep = [f"R2_{n.name}" for n in rz.nics() if _reference_capacitor(n) is not None]
        targets = trim_targets(rz, [trim_for(rz, d, options) for d in keep])
        bt = compensate(rounded_tree(rz, options, keep=keep), targets)
        # the trims as set on the built tree: R2 at the value that compensates the rounded C_ref and R1
        realised.append(rz)
        built.append(bt)
        trims_all.append(nic_trims(bt, options))
        targets_all.append(targets)
    if measured is not None:
        trims_all = [
            tuple(
                dataclasses.replace(t, procedure=t.procedure + "; " + uncertainty_step(m, cp_uncertainty)) for t in ts
            )
            for ts, m in zip(trims_all, measured, strict=True)
        ]
    # signal swing at the stated level, all built shunts on the plate at once
    level = ExcitationLevel.velocity(excitation.velocity_rms, band, excitation.crest_factor)
    try:
        heads = patch_headroom(
            plate, list(patches), built, level, part, names=list(names), supply=supply, **(values or {})
        )
    except (ValueError, np.linalg.LinAlgError) as exc:
        heads = (None,) * len(built)
        say(f"  signal swing not computed: {exc}")
    # the modal model's static residual misrepresents the plate above its cut-off, where fast op-amps act:
    # the cut-off follows the fastest op-amp model (docs/hardware.md: converged at GBW / 50 for the TL072)
    f_cut = max(MODAL_FCUT, max(m[1] for m in models if m[1] is not None) / 50.0)
    src = (
        plate_source_matrix(plate, list(patches), f_cut=f_cut, **(values or {}))
        if f_cut > modal_source.basis.f_cut
        else modal_source
    )
    modal = built_modal_check(src, built, models, leaks, drift, margin)
    modal_variants = {
        name: built_modal_check(
            plate_source_matrix(plate, list(patches), f_cut=None, basis=src.basis, **vals),
            built,
            models,
            leaks,
            drift,
            margin,
        )
        for name, vals in variant_values
    }
    say(
        f"  as built with {part.name} at +/-{supply:g} V, standard values and trimmed NIC gains, all patches on the "
        f"modal plate, leak {min(leaks):.3g}..{max(leaks):.3g} ohm: {modal.status}; Cp drift range "
        + ("none" if modal.drift_range is None else "{:+.2%} .. {:+.2%}".format(*modal.drift_range))
        + "".join(
            f"; model variant {n}: {c.status}, "
            + ("none" if c.drift_range is None else "{:+.2%} .. {:+.2%}".format(*c.drift_range))
            for n, c in modal_variants.items()
        )
    )
    out = []
    # patches that shared one search (same host: same size, thickness, material, infinite-plate target) and got the
    # same built tree share the one-patch checks, the Monte Carlo and the inductor limits: computed once
    memo: dict = {}
    for i, (name, rz, bt, trims, targets, host) in enumerate(
        zip(names, realised, built, trims_all, targets_all, hosts, strict=True)
    ):
        head = heads[i]
        key = (id(host), repr(bt))
        ratings = None
        if head is not None:
            ratings = element_ratings(bt, head.f, head.patch_voltage_psd, excitation.crest_factor)
        bom_ratings = (
            None
            if ratings is None
            else {k: {q: r_[q] for q in ("voltage", "current", "power")} for k, r_ in ratings.items()}
        )
        lines = bom_mod.bill_of_materials(bt, name, options, ratings=bom_ratings, trims=trims)
        notes = []
        currents = {k: (v_["current_rms"], v_["current"]) for k, v_ in (ratings or {}).items()}
        if key not in memo:
            vh = () if variant_hosts is None else tuple(variant_hosts[i])
            memo[key] = (
                *_one_patch_checks(
                    i, bt, host, targets, models, leaks, drift, margin, options, hardware, fraction, currents, vh
                ),
                {n: built_check(h, bt, models, leaks, drift, margin) for n, h in vh},
            )
        chk, frac, mc, inductors, vchecks = memo[key]

        if head is not None and head.headroom < 1.0:
            notes.append(
                f"clips at the stated level ({level.describe()}): headroom {head.headroom:.2f}; largest level "
                f"{head.clipping_level.describe() if head.clipping_level else '--'}"
            )
        res = BuiltShunt(
            name,
            part.name,
            supply,
            rz,
            bt,
            tuple(trims),
            lines,
            chk,
            frac,
            head,
            mc,
            inductors,
            tuple(notes),
            vchecks,
            (piezo.MODEL_VARIANTS[0][0], *vchecks) if mc is not None else (),
        )
        out.append(res)
        say(
            f"  built {name}: {chk.status} on the infinite plate (drift "
            + ("none" if chk.drift_range is None else "{:+.2%} .. {:+.2%}".format(*chk.drift_range))
            + f"), {frac:.0%} of the Eq. (6) reduction"
            + ("" if head is None else f"; headroom {head.headroom:.2f} at {level.describe()}")
            + ("" if mc is None else f"; tolerance yield {mc.yield_fraction:.0%} of {mc.n}")
            + "".join(
                f"; model variant {n}: {c.status} (drift "
                + ("none" if c.drift_range is None else "{:+.2%} .. {:+.2%}".format(*c.drift_range))
                + ")"
                for n, c in vchecks.items()
            )
        )
    return tuple(out), modal, modal_variants


#: the electromechanical model variants (one place: :data:`shuntcircuit.transducer.piezo.MODEL_VARIANTS`)
MODEL_VARIANTS = piezo.MODEL_VARIANTS


def variant_checks(
    plate,
    patch,
    shunt,
    band,
    *,
    values,
    A0: float,
    GBW: float,
    spread: float,
    leaks,
    drift: float,
    margin: float,
    n_patches: int,
    known=None,
):
    """The shunt (ideal values) on one patch of the infinite plate under each electromechanical model of
    ``values``: one :func:`~shuntcircuit.design.host.as_built_check` per variant (ideal and single-pole
    op-amps ``(A0, GBW)`` x/ ``spread``, every leak), each drift range relative to that variant's own blocked
    capacitance, and the fraction of the Eq. (6) reduction under that model.

    Parameters
    ----------
    plate : Plate
    patch : piezo.Patch
    shunt : OnePort
        The ideal-valued shunt.
    band : (float, float)
        The fit band, Hz.
    values : sequence of (str, dict)
        Variant name and the patch's ``Cp`` (F), ``gamma`` (N/V), ``stiffness`` (N/m) under it (the job's
        values, calibrated to measured capacitances; :data:`MODEL_VARIANTS` names them).
    A0 : float
        Op-amp DC gain.
    GBW : float
        Op-amp gain-bandwidth product, Hz.
    spread : float
        GBW spread factor.
    leaks : sequence of float
        Leak resistances, ohm.
    drift, margin : float
        Required relative drift and extra margin.
    n_patches : int
        N of Eq. (6).
    known : dict, optional
        Variant name -> an :class:`~shuntcircuit.stability.as_built.AsBuiltCheck` already made with the same
        arguments (e.g. by the search): reused, not redone.

    Returns
    -------
    dict
        Variant name -> ``(values, AsBuiltCheck)``.
    """
    from shuntcircuit.design.host import as_built_check, host_model

    out = {}
    for name, vals in values:
        chk = (known or {}).get(name)
        if chk is None:
            host = host_model(plate, patch, band, n_patches=n_patches, **vals)
            chk = as_built_check(host, shunt, drift=drift, margin=margin, A0=A0, GBW=GBW, spread=spread, leak=leaks)
        out[name] = (dict(vals), chk)
    return out
