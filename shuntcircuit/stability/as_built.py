"""As-built stability verdicts: shunts realised with NICs on a set of op-amp models, checked by the argument
principle over every leak of the configured range, and the exact range of blocked-capacitance drift they hold.

One patch on a Nyquist source (:func:`check_over` with :func:`shuntcircuit.stability.nyquist.nyquist_check`), or
every patch on the modal plate (:func:`modal_as_built_check`). ``s = 0`` counts as marginal, never stable.
SI units (F, ohm, Hz, 1/s). See ``docs/stable_designs.md`` and ``docs/nyquist_matrix.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.topologies import NO_LEAK, with_leak
from shuntcircuit.config import OpampOptions, StabilityOptions
from shuntcircuit.mechanics.plate import Plate


def _leak_text(r: float) -> str:
    return "no leak" if math.isinf(r) else f"leak {r:.3g} ohm"


def _leak_range_text(leak) -> str:
    vals = sorted(float(r) for r in leak)
    hi = "inf" if math.isinf(vals[-1]) else f"{vals[-1]:.3g}"
    return f"{vals[0]:.3g}" if len(vals) == 1 else f"{vals[0]:.3g}..{hi} ohm"


def opamp_models(
    A0: float = OpampOptions.A0, GBW: float = OpampOptions.GBW, spread: float = StabilityOptions.gbw_spread
) -> tuple:
    """The op-amp models of the as-built checks: ideal ``(None, None)`` and single-pole ``(A0, GBW / spread)``,
    ``(A0, GBW)``, ``(A0, GBW * spread)`` (GBW in Hz). ``spread = 1`` keeps ideal and nominal only.

    Parameters
    ----------
    A0 : float
        Open-loop DC gain (dimensionless, > 0).
    GBW : float
        Gain-bandwidth product, Hz (> 0).
    spread : float
        Factor (>= 1) by which the GBW is spread either way.

    Returns
    -------
    tuple of (float or None, float or None)
        ``(A0, GBW)`` pairs, the ideal model ``(None, None)`` first.

    Raises
    ------
    ValueError
        When ``A0`` or ``GBW`` is not positive or ``spread < 1``.
    """
    A0 = v.positive("A0", A0)
    GBW = v.positive("GBW", GBW, "Hz")
    spread = float(spread)
    if not spread >= 1.0:
        raise ValueError(f"spread must be >= 1; got {spread!r}")
    gbws = (GBW,) if spread == 1.0 else (GBW / spread, GBW, GBW * spread)
    return ((None, None), *((A0, g) for g in gbws))


#: lowest modal cut-off (Hz) of the N-patch as-built check (the residual modes' artefact must sit above the
#: op-amps' action; docs/stable_designs.md, docs/nyquist_matrix.md)
MODAL_FCUT = 48000.0


#: the search's modal cut-off follows the fastest op-amp model: ``GBW_max / MODAL_GBW_RATIO`` (at 48 kHz the
#: strain-clamped model variant showed a false instability with 2 MHz op-amps that 100 kHz and 210 kHz remove
#: with drift ranges equal to 1e-5; docs/piezo.md)
MODAL_GBW_RATIO = 20.0


def modal_cutoff(gbw_max: float) -> float:
    """Modal cut-off (Hz) of the N-patch as-built check for op-amps up to ``gbw_max`` (Hz):
    ``max(MODAL_FCUT, gbw_max / MODAL_GBW_RATIO)``.

    Parameters
    ----------
    gbw_max : float
        The largest gain-bandwidth product of the op-amp models checked, Hz (> 0).

    Returns
    -------
    float
        Cut-off, Hz.
    """
    return max(MODAL_FCUT, v.positive("gbw_max", gbw_max, "Hz") / MODAL_GBW_RATIO)


@dataclass(frozen=True)
class LeakLimit:
    """What a resistance across the patch (an instrument input, a cable, the board) does to the loop's slow DC
    root ``s0 = -(G_leak + G0) / (C_dc + C1)``, from :func:`smallest_leak`.

    ``G0`` and ``C1`` are the shunt's admittance at ``s = 0`` and its slope (``Y_sh = G0 + s C1 + ...``),
    ``C_dc`` the patch's static (bonded, low-frequency) capacitance. The root is stable when ``G_leak + G0`` has
    the sign of ``C_dc + C1``: with a net negative DC capacitance the leak must stay *above* ``1 / |G0|``.

    Attributes
    ----------
    smallest : float
        The smallest leak resistance the DC root holds, ohm (0: any leak; ``inf``: none, the root is unstable
        or marginal without a leak too).
    largest : float
        The largest leak resistance it holds, ohm (``inf``: no upper limit; finite when the circuit needs a
        leak, i.e. a net positive DC capacitance with a negative ``G0``).
    G0 : float
        The shunt's DC conductance, S.
    C_net : float
        ``C_dc + C1``, the loop's net DC capacitance, F.
    checked_from : float
        The smallest leak the band's checks were run with, ohm (0: not stated): below it the DC root may hold
        while nothing else was checked, so the bench advice holds the larger of the two.
    """

    smallest: float
    largest: float
    G0: float
    C_net: float
    checked_from: float = 0.0

    @property
    def bench_minimum(self) -> float:
        """The smallest leak across the patch the circuit is known to hold, ohm: the larger of the DC root's
        :attr:`smallest` and :attr:`checked_from`."""
        return max(self.smallest, self.checked_from)

    def holds(self, r_leak: float) -> bool:
        """Whether the DC root is stable with ``r_leak`` (ohm, ``inf``: no leak) across the patch."""
        g = 0.0 if math.isinf(r_leak) else 1.0 / float(r_leak)
        return self.C_net != 0.0 and (g + self.G0) / self.C_net > 0.0

    def bench_advice(self) -> str:
        """One line for the bench: which instrument inputs the patch terminals take (ASCII)."""
        if self.smallest == 0.0 and math.isinf(self.largest):
            why = "net positive DC capacitance" if self.C_net > 0 else "no slow DC root: the shunt conducts at DC"
            return f"any resistance across the patch keeps the DC root stable ({why})"
        if math.isinf(self.smallest):
            return "the DC root is not stable at any leak: do not build"
        if math.isfinite(self.largest):
            return f"needs a leak below {self.largest:.3g} ohm across the patch (a bleed resistor)"
        lo = self.bench_minimum
        probe = (
            "a 1 Mohm scope or DAQ input is fine"
            if lo < 1e6
            else ("measure with a 10x probe (>= 10 Mohm)" if lo <= 1e7 else "measure with >= 100 Mohm inputs only")
        )
        if self.checked_from > self.smallest:
            return (
                f"checked with leaks from {self.checked_from:.3g} ohm across the patch (the DC root alone holds "
                f"down to {self.smallest:.3g} ohm; below the checked range nothing else is known): {probe}"
            )
        return f"holds any leak above {self.smallest:.3g} ohm across the patch (DC root): {probe}"


def _positive_real_root(p) -> bool:
    """Whether the real polynomial ``p`` (highest power first) has a real root ``> 0``."""
    r = np.roots(np.trim_zeros(np.asarray(p, dtype=float), "f"))
    scale = max(1.0, float(np.max(np.abs(r)))) if r.size else 1.0
    return bool(np.any((np.abs(r.imag) <= 1e-9 * scale) & (r.real > 0)))


def smallest_leak(shunt, C_dc: float) -> LeakLimit:
    """The range of leak resistance across the patch for which the loop's slow DC root stays in the left half
    plane: a closed form in the shunt's admittance polynomials (``Y_sh = G0 + s C1 + O(s^2)``).

    The loop ``s C_dc + G_leak + Y_sh(s)`` has, near ``s = 0``, the root ``-(G_leak + G0) / (C_dc + C1)``, linear in
    ``G_leak``; it crosses at ``G_leak = -G0``. Only the DC root: the band's roots move by ``G_leak / (omega C)``
    and are decided by the argument-principle checks.

    Parameters
    ----------
    shunt : OnePort or (num, den)
        The shunt (realised with its op-amp model) or its admittance polynomials (S, ``s`` in rad/s).
    C_dc : float
        The patch's static (bonded, low-frequency) capacitance, F (> 0).

    Returns
    -------
    LeakLimit

    Raises
    ------
    ValueError
        ``C_dc`` not > 0, or a shunt with a pole at ``s = 0`` (an inductor straight across the patch: no DC
        root to speak of).
    """
    from shuntcircuit.stability.nyquist import shunt_polynomials

    C_dc = v.positive("C_dc", C_dc, "F")
    num, den = shunt_polynomials(shunt)
    n0, d0 = float(num[-1]), float(den[-1])
    n1 = float(num[-2]) if len(num) > 1 else 0.0
    d1 = float(den[-2]) if len(den) > 1 else 0.0
    if d0 == 0.0:
        raise ValueError("the shunt has a pole at s = 0 (a DC short across the patch): no DC root to limit")
    G0 = n0 / d0
    C_net = C_dc + (n1 * d0 - n0 * d1) / d0**2
    if C_net < 0 and G0 > 0 and not _positive_real_root(np.polyadd(np.polymul([C_dc, 0.0], den), num)):
        # no root crosses s = 0 at any leak (G_leak + G0 > 0) and the loop without leak has no positive real root:
        # the first-order root is not slow (e.g. a series R-L: C1 = -L / R^2 holds only for |s| << R / L), there is
        # no DC root to lose; the band's roots are the argument principle's
        return LeakLimit(0.0, math.inf, G0, C_net)
    if C_net < 0:  # needs G_leak + G0 < 0
        lo = math.inf if G0 >= 0 else -1.0 / G0
        return LeakLimit(lo, math.inf, G0, C_net)
    if C_net > 0:  # needs G_leak + G0 > 0
        return LeakLimit(0.0, math.inf if G0 >= 0 else -1.0 / G0, G0, C_net)
    return LeakLimit(math.inf, math.inf, G0, C_net)


@dataclass(frozen=True)
class AsBuiltCheck:
    """Argument-principle check of shunts realised with NICs (:func:`shuntcircuit.circuits.realise`) for each
    op-amp model: on one patch of the undamped infinite plate (:func:`as_built_check`, no modal truncation)
    or with all patches on the modal plate (:func:`modal_as_built_check`). ``drift_range``: the relative
    drifts of ``Cp`` (exact crossing criterion over the whole interval, not sampled) inside which the loop is
    stable for *every* model and leak; ``stable``: that range covers ``[-(drift + margin), drift + margin]``.
    Each result is for one op-amp model with one leakage resistance across each patch (``leaks``, ohm;
    ``inf``: none): a design is stable as built only if it is stable at every leak of the configured range.

    A result holding a NaN (winding, drift bound, or the frequency of a finite bound) is refused at
    construction with FloatingPointError: a NaN is an error, never a reason to reject a design. A result the
    check could not decide ("unconfirmed") makes :attr:`status` "unconfirmed" (:attr:`undecided` says why),
    not "unstable".

    Attributes
    ----------
    models : tuple
        The op-amp models ``(A0, GBW)`` (GBW in Hz; ``(None, None)`` for ideal) of :func:`opamp_models`.
    results : tuple
        One argument-principle result per model (same order).
    drift : float
        Required relative drift of ``Cp`` (dimensionless).
    margin : float
        Extra relative drift the range must cover beyond ``drift`` (dimensionless).
    fraction : float or None
        Band-averaged dB reduction over the Eq. (6) value with the nominal single-pole op-amps.
    host : str
        Description of the host the check ran on.
    leaks : tuple of float
        The leakage resistance (ohm, ``inf``: none) of each result; empty: no leak for every result.

    Raises
    ------
    ValueError
        When ``models``, ``results`` (and ``leaks``) differ in length.
    FloatingPointError
        When a result holds a NaN winding, drift bound, or frequency of a finite bound.
    """

    models: tuple
    results: tuple
    drift: float
    margin: float
    fraction: float | None = None  # band-averaged dB reduction / Eq. (6) with the nominal single-pole op-amps
    host: str = "infinite plate, one patch"
    leaks: tuple = ()

    def __post_init__(self):
        if not self.leaks:
            object.__setattr__(self, "leaks", (math.inf,) * len(self.results))
        if not len(self.models) == len(self.results) == len(self.leaks):
            raise ValueError(
                f"AsBuiltCheck needs one op-amp model and one leak per result; got {len(self.models)} models, "
                f"{len(self.leaks)} leaks and {len(self.results)} results"
            )
        for m, r, lk in zip(self.models, self.results, self.leaks, strict=True):
            where = f"AsBuiltCheck ({self.host}, op-amp {_opamp_text(m)}, {_leak_text(lk)})"
            if math.isnan(float(r.winding)):
                raise FloatingPointError(f"{where}: the winding count is NaN: an error, not a verdict")
            if r.drift_range is None:
                continue
            lo, hi = (float(x) for x in r.drift_range)
            freqs = (math.nan, math.nan) if r.drift_frequencies is None else r.drift_frequencies
            for name, bound, fb in (("lower", lo, freqs[0]), ("upper", hi, freqs[1])):
                if math.isnan(bound):
                    raise FloatingPointError(
                        f"{where}: the {name} drift bound is NaN (at {fb!r} Hz): an error, not a rejection"
                    )
                if math.isfinite(bound) and math.isnan(float(fb)):
                    raise FloatingPointError(
                        f"{where}: the {name} drift bound {bound:+.6g} has no frequency (NaN): an error"
                    )

    @property
    def drift_range(self) -> tuple | None:
        """The drift range common to every op-amp model; None when the loop is not stable (or undecided) for
        one of them.

        Returns
        -------
        (float, float) or None
            ``(lo, hi)`` relative drifts of ``Cp`` (dimensionless).
        """
        if not all(r.stable and r.drift_range is not None for r in self.results):
            return None
        return (max(r.drift_range[0] for r in self.results), min(r.drift_range[1] for r in self.results))

    @property
    def stable(self) -> bool:
        """Whether :attr:`drift_range` covers ``[-(drift + margin), drift + margin]`` (strictly).

        Returns
        -------
        bool
        """
        if self.drift_range is None:
            return False
        lo, hi = self.drift_range
        d = self.drift + self.margin
        return bool(lo < -d and hi > d)

    @property
    def undecided(self) -> tuple:
        """Why the check could not decide: one ``"op-amp <model>: <notes>"`` per "unconfirmed" result.

        Returns
        -------
        tuple of str
        """
        return tuple(
            f"op-amp {_opamp_text(m)}, {_leak_text(lk)}: " + ("; ".join(r.notes) or "unconfirmed")
            for m, r, lk in zip(self.models, self.results, self.leaks, strict=True)
            if r.status == "unconfirmed"
        )

    @property
    def status(self) -> str:
        """ "stable" (:attr:`stable`), "unstable" (a model unstable, or a drift in the interval that is not
        stable), "marginal" (a loop zero on the axis) or "unconfirmed" (a model the check could not decide).

        Returns
        -------
        str
        """
        st = [r.status for r in self.results]
        if "unstable" in st:
            return "unstable"
        if "marginal" in st:
            return "marginal"
        if "unconfirmed" in st:
            return "unconfirmed"
        return "stable" if self.stable else "unstable"

    def to_dict(self) -> dict:
        """JSON-ready summary of the check.

        Returns
        -------
        dict
            ``host``, ``stable``, ``status``, ``undecided``, ``drift``, ``margin``, ``drift_range``,
            ``fraction_of_eq6`` and per model ``opamp`` (GBW in Hz), ``status``, ``drift_range``,
            ``drift_limits_hz`` (Hz) and ``notes``.
        """

        def op(m):
            return "ideal" if m[0] is None else {"A0": m[0], "GBW_Hz": m[1]}

        def limits(r):
            return None if r.drift_frequencies is None else [float(x) for x in r.drift_frequencies]

        def rng(x):
            return None if x is None else list(x)

        rows = zip(self.models, self.results, self.leaks, strict=True)
        return {
            "host": self.host,
            "stable": self.stable,
            "status": self.status,
            "undecided": list(self.undecided),
            "drift": self.drift,
            "margin": self.margin,
            "drift_range": rng(self.drift_range),
            "fraction_of_eq6": self.fraction,
            "models": [
                {
                    "opamp": op(m),
                    "leak_ohm": lk,
                    "status": r.status,
                    "drift_range": rng(r.drift_range),
                    "drift_limits_hz": limits(r),
                    "notes": list(r.notes),
                }
                for m, r, lk in rows
            ],
        }


def check_over(models, leaks, build, check, *, drift: float, margin: float, **fields) -> AsBuiltCheck:
    """One argument-principle result per op-amp model and leak, as an :class:`AsBuiltCheck`: ``check(built, r)``
    for ``built = build(m)`` (once per model ``m``) and every leak ``r`` (ohm; ``inf``: none); models that
    build the same circuit (the same ``repr``: e.g. a passive shunt, which has no op-amp) share its result.

    Parameters
    ----------
    models : iterable of (A0, GBW)
        Op-amp models (GBW in Hz; ``(None, None)`` for ideal).
    leaks : iterable of float
        Leakage resistances, ohm.
    build : callable
        ``build(m)`` -> what ``check`` takes (a realised one-port, or one per patch).
    check : callable
        ``check(built, r_leak)`` -> an argument-principle result.
    drift, margin : float
        Required relative drift and extra margin (dimensionless).
    **fields
        Further :class:`AsBuiltCheck` fields (``fraction``, ``host``).

    Returns
    -------
    AsBuiltCheck
    """
    leaks = tuple(float(r) for r in leaks)
    res, ms, ls = [], [], []
    done: dict = {}  # a circuit the models leave the same (no op-amp in it) is checked once per leak
    for m in models:
        built = build(m)
        for r in leaks:
            key = (repr(built), r)
            if key not in done:
                done[key] = check(built, r)
            res.append(done[key])
            ms.append(m)
            ls.append(r)
    return AsBuiltCheck(
        models=tuple(ms), results=tuple(res), drift=float(drift), margin=float(margin), leaks=tuple(ls), **fields
    )


def _realised(shunt, m):
    from shuntcircuit.circuits import realise

    return realise(shunt) if m[0] is None else realise(shunt, A0=m[0], GBW=m[1])


def _opamp_text(m) -> str:
    return "ideal" if m[0] is None else f"A0 {m[0]:g}, GBW {m[1]:g} Hz"


def modal_as_built_check(
    plate: Plate,
    patches,
    shunts,
    *,
    drift: float = StabilityOptions.drift,
    margin: float = StabilityOptions.drift_margin,
    A0: float = OpampOptions.A0,
    GBW: float = OpampOptions.GBW,
    spread: float = StabilityOptions.gbw_spread,
    f_cut: float = MODAL_FCUT,
    ideal: bool = False,
    source=None,
    leak=NO_LEAK,
    **source_kwargs,
) -> AsBuiltCheck:
    """All ``patches`` (None when ``source`` is given) on the modal simply supported ``plate`` (modes to
    ``f_cut`` Hz plus residual modes, viscous damping), each with its shunt (one OnePort for all, or one per
    patch) realised with NICs on the single-pole op-amps of :func:`opamp_models` (and ideal ones if
    ``ideal``): the matrix argument principle
    of :func:`shuntcircuit.stability.nyquist_matrix.nyquist_check_multi`, with the exact range of a common drift of the
    blocked capacitances. ``source`` reuses a :func:`~shuntcircuit.stability.nyquist_matrix.plate_source_matrix`; other
    keywords go to it. A NaN in a check raises FloatingPointError (never a refusal); a loop the check cannot
    decide makes :attr:`AsBuiltCheck.status` "unconfirmed". SI units.

    Parameters
    ----------
    plate : Plate
        The host plate.
    patches : sequence or None
        The patches; None when ``source`` is given.
    shunts : OnePort or sequence of OnePort
        One shunt for all patches, or one per patch (ideal values).
    drift : float
        Required relative drift of the blocked capacitances (dimensionless).
    margin : float
        Extra relative drift the range must cover beyond ``drift`` (dimensionless).
    A0 : float
        Op-amp open-loop DC gain (dimensionless).
    GBW : float
        Op-amp gain-bandwidth product, Hz.
    spread : float
        GBW spread factor (>= 1) of :func:`opamp_models`.
    f_cut : float
        Modal cut-off of the source matrix, Hz (ignored when ``source`` is given).
    ideal : bool
        Also check with ideal op-amps.
    source : PlateSourceMatrix, optional
        A precomputed source matrix of the patches on the plate.
    leak : sequence of float
        Leakage resistances across each patch (the same on all), ohm (``inf``: none).
    **source_kwargs
        Passed to :func:`~shuntcircuit.stability.nyquist_matrix.plate_source_matrix`.

    Returns
    -------
    AsBuiltCheck

    Raises
    ------
    ValueError
        When neither ``patches`` nor ``source`` is given, or ``shunts`` is neither one OnePort nor one per patch.
    FloatingPointError
        When a check meets a NaN.
    """
    from shuntcircuit.stability.nyquist_matrix import nyquist_check_multi, plate_source_matrix

    if patches is None and source is None:
        raise ValueError("modal_as_built_check needs patches (or a source matrix); got patches=None")
    Ys = plate_source_matrix(plate, list(patches), f_cut=f_cut, **source_kwargs) if source is None else source
    n = len(Ys.Cp)
    shs = list(shunts) if isinstance(shunts, list | tuple) else [shunts] * n
    if len(shs) != n:
        raise ValueError(f"shunts must be one OnePort or one per patch ({n}); got {len(shs)}")
    return check_over(
        (m for m in opamp_models(A0, GBW, spread) if ideal or m[0] is not None),
        leak,
        lambda m: [_realised(sh, m) for sh in shs],
        lambda built, r: nyquist_check_multi(Ys, [with_leak(b, r) for b in built], 1e9),
        drift=drift,
        margin=margin,
        host=f"modal plate, {n} patches, modes to {getattr(getattr(Ys, 'basis', None), 'f_cut', f_cut):g} Hz",
    )
