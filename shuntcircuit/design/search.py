"""Stable, realisable shunt designs for the MOF > 2 band.

The paper's Eq. (38) fit to the conjugate target is, on the benchmark, unstable on the actual host. This
module builds stable alternatives and ranks them by what they buy: the band-averaged energy reduction
``E0/Ec = 1 + eff N / (2 pi MOF)`` (dB) relative to Eq. (6), with ``eff`` the absorbed-power efficiency of
the shunt on the patch's Norton source ``Y_s = j omega C_b + Y_bar`` (infinite-plate ``Y_bar``). Stability is
judged on the coupled modal plate of :mod:`shuntcircuit.stability.coupled` (plate modes + residual modes +
shunt), for the nominal blocked capacitance and for ``Cp (1 +/- drift)``. See ``docs/stable_designs.md``.

Candidates: (a) Eq. (38) with every value free (Cn included) and the closed-loop poles constrained to a
minimum damping ratio; (b) the broadband negative-capacitance shunts of Behrens, Fleming & Moheimani (2003):
parallel ``-C | R`` (bound: the blocked capacitance) and series ``R + (-C)`` (bound: the bonded low-frequency
capacitance); (c) a dual negative capacitance ``-C1 | R1 | (R2 + (-C2))``. SI units (F, ohm, H, Hz, 1/s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import C, OnePort, R
from shuntcircuit.circuits.topologies import NO_LEAK, eq38, with_leak
from shuntcircuit.config import HardwareOptions, OpampOptions, SearchOptions, StabilityOptions
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.mechanics.plate import Plate, footprint
from shuntcircuit.stability import coupled
from shuntcircuit.stability.nyquist import format_drift_range
from shuntcircuit.transducer.piezo import Electromechanics, patch_parameters
from shuntcircuit.transducer.target import absorbed_power_efficiency

__all__ = [
    "HostModel",
    "AsBuiltCheck",
    "as_built_check",
    "modal_as_built_check",
    "opamp_models",
    "host_model",
    "efficiency",
    "stability_margin",
    "required_damping",
    "Candidate",
    "DesignReport",
    "evaluate",
    "parallel_nc_design",
    "series_nc_design",
    "eq38_constrained_design",
    "robust_design",
    "recommend_design",
    "with_leak",
    "NO_LEAK",
    "check_over",
]


def _leak_text(r: float) -> str:
    return "no leak" if math.isinf(r) else f"leak {r:.3g} ohm"


def _leak_range_text(leak) -> str:
    vals = sorted(float(r) for r in leak)
    hi = "inf" if math.isinf(vals[-1]) else f"{vals[-1]:.3g}"
    return f"{vals[0]:.3g}" if len(vals) == 1 else f"{vals[0]:.3g}..{hi} ohm"


#: relative drift of the blocked capacitance the design must survive (temperature); defined in config
DEFAULT_DRIFT = StabilityOptions.drift
#: minimum damping ratio -Re(s)/|s| of every closed-loop pole (plate modes have eta/2 = 0.02)
DEFAULT_ZETA_MIN = SearchOptions.zeta_min
#: required absolute decay rate (1/s) of every closed-loop pole (lowest plate mode: ~0.8 1/s)
DEFAULT_MARGIN = 0.1
#: cut-off (Hz) of the cheap coupled model used inside the optimisers (plus residual modes)
PROXY_FCUT = 100.0
#: cut-off (Hz) of the coupled model used for the final verdict of every candidate
VERIFY_FCUT = SearchOptions.verify_f_cut
#: fraction of the Eq. (6) reduction (dB, band-averaged) the recommended design should reach
GOAL = 0.9


@dataclass(frozen=True)
class HostModel:
    """One patch on its plate, as seen by a shunt design (built by :func:`host_model`).

    ``f``: band grid (Hz, linear, MOF >= 2 up to ``f_max``); ``Ys``: Norton source admittance (S) on it;
    ``x = N / (2 pi MOF)``; ``Cp`` the bending-blocked capacitance (F), ``gamma`` (N/V), ``K`` (N/m), ``C_LF``
    the bonded low-frequency capacitance (F), ``n_patches`` the N of Eq. (6).

    Attributes
    ----------
    plate : Plate
        The host plate.
    patch : object
        The patch (a ``piezo.Patch`` or a footprint).
    f : numpy.ndarray
        Band grid, Hz (linear).
    Ys : numpy.ndarray
        Norton source admittance ``j omega C_b + Y_bar`` on ``f``, S.
    x : numpy.ndarray
        ``N / (2 pi MOF)`` on ``f`` (dimensionless).
    Cp : float
        Bending-blocked capacitance, F.
    gamma : float
        Electromechanical coupling, N/V.
    K : float
        Patch stiffness, N/m.
    C_LF : float
        Bonded low-frequency capacitance, F.
    n_patches : int
        The N of Eq. (6).
    """

    plate: Plate
    patch: object
    f: np.ndarray
    Ys: np.ndarray
    x: np.ndarray
    Cp: float
    gamma: float
    K: float
    C_LF: float
    n_patches: int
    _models: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def nyquist_source(self):
        """``f -> Y_s`` (S) of the *undamped* (causal, radiation-only) infinite plate for the argument
        principle (:mod:`shuntcircuit.stability.nyquist`), tabulated once per host from 1e-4 Hz to 1 MHz (800 log
        points, interpolation error < 3e-5 of the plate's share below 100 kHz) and continued as ``f^(-1/2)``
        above 1 MHz, where the plate's share is below 0.2 % of ``j omega C_b``.

        Returns
        -------
        callable
            The tabulated source ``Y_s(f)`` (f in Hz, Y_s in S), memoised on the host.
        """
        if "nyquist" not in self._models:
            from shuntcircuit.stability.nyquist import tabulated_source

            f = np.geomspace(1e-4, 1e6, 800)
            Y_L = line_moment_mobility_infinite(self.plate, footprint(self.patch), f, damped=False)
            Ys = Electromechanics(self.Cp, self.gamma, self.K).source_admittance(f, Y_L)
            self._models["nyquist"] = tabulated_source(f, Ys, self.Cp, tail_exponent=0.5)
        return self._models["nyquist"]

    def loop_model(self, f_cut: float) -> coupled.LoopModel:
        """The coupled plate + patch model with modes up to ``f_cut`` (Hz, at least the fundamental: see
        :func:`_model_f_cut`), built once per host.

        Parameters
        ----------
        f_cut : float
            Modal cut-off, Hz; raised just above the plate's fundamental when it is below it.

        Returns
        -------
        shuntcircuit.stability.coupled.LoopModel
            The coupled model, memoised per effective cut-off.
        """
        key = _model_f_cut(self.plate, f_cut)
        if key not in self._models:
            self._models[key] = coupled.LoopModel(
                self.plate, [footprint(self.patch)], self.Cp, self.gamma, stiffness=self.K, f_cut=key
            )
        return self._models[key]

    @property
    def eq6_db(self) -> float:
        """Band average of Eq. (6) in dB.

        Returns
        -------
        float
            ``mean(10 log10(1 + x))`` over the band grid, dB.
        """
        return float(np.mean(10.0 * np.log10(1.0 + self.x)))

    @property
    def Z_target(self) -> np.ndarray:
        """Eq. (22) target impedance ``1 / conj(Y_s)`` (ohm).

        Returns
        -------
        numpy.ndarray
            Complex target impedance on :attr:`f`, ohm.
        """
        return 1.0 / np.conj(self.Ys)


def _model_f_cut(plate: Plate, f_cut: float) -> float:
    """``f_cut`` (Hz), raised just above the plate's fundamental when it is below it: the cut-offs of the search
    (:data:`PROXY_FCUT` = 100 Hz) are set for the benchmark, whose fundamental is 39 Hz; on a small stiff plate
    (0.4 x 0.3 x 3 mm aluminium: 127 Hz) the modal basis would have no mode and refuses to be built. Unchanged
    otherwise."""
    f_cut = float(f_cut)
    f11 = float(plate.natural_frequencies(1, 1))
    return f_cut if f_cut >= f11 * (1.0 + 1e-9) else f11 * (1.0 + 1e-6)


def host_model(
    plate: Plate,
    patch,
    f_band=None,
    *,
    n_patches: int = 6,
    n_points: int = 600,
    model: str = "spring",
    Cp=None,
    gamma=None,
    stiffness=None,
) -> HostModel:
    """Build the :class:`HostModel` of ``patch`` (a ``piezo.Patch``, or a footprint with ``Cp``/``gamma``)
    on ``plate`` over ``f_band = (f_lo, f_hi)`` Hz (default ``(f(MOF=2), 3000)``).

    Parameters
    ----------
    plate : Plate
        The host plate.
    patch : piezo.Patch or footprint
        The patch; a bare footprint needs ``Cp`` and ``gamma``.
    f_band : (float, float), optional
        Band ``(f_lo, f_hi)``, Hz; default ``(f(MOF=2), 3000)``.
    n_patches : int
        N of Eq. (6), >= 1.
    n_points : int
        Number of points of the linear band grid, >= 8.
    model : str
        Electromechanical model of :func:`~shuntcircuit.transducer.piezo.patch_parameters` (e.g. "spring").
    Cp : float, optional
        Blocked capacitance, F (default: from the patch and the model).
    gamma : float, optional
        Electromechanical coupling, N/V (default: from the patch and the model).
    stiffness : float, optional
        Patch stiffness, N/m (default: from the patch and the model).

    Returns
    -------
    HostModel

    Raises
    ------
    ValueError
        When a band edge is not positive, ``f_lo >= f_hi``, ``n_points < 8`` or ``n_patches < 1``.
    """
    if f_band is None:
        f_band = (plate.frequency_at_mof(2.0), 3000.0)
    lo, hi = (v.positive("f_band[0]", f_band[0], "Hz"), v.positive("f_band[1]", f_band[1], "Hz"))
    if not lo < hi:
        raise ValueError(f"f_band must satisfy f_lo < f_hi; got {f_band!r}")
    n_points = int(n_points)
    if n_points < 8:
        raise ValueError(f"n_points must be >= 8; got {n_points}")
    n_patches = int(n_patches)
    if n_patches < 1:
        raise ValueError(f"n_patches must be >= 1; got {n_patches}")
    Cp_a, g_a, K_a = patch_parameters(plate, [patch], Cp, gamma, stiffness, model)
    f = np.linspace(lo, hi, n_points)
    Y_L = line_moment_mobility_infinite(plate, footprint(patch), f)
    Ys = Electromechanics(Cp_a[0], g_a[0], K_a[0]).source_admittance(f, Y_L)
    # bonded low-frequency capacitance on the static host compliance G = A_p / D
    C_LF = Electromechanics(Cp_a[0], g_a[0], K_a[0]).static_capacitance(footprint(patch).area / plate.D)
    x = n_patches / (2.0 * math.pi * plate.modal_overlap(f))
    return HostModel(
        plate=plate,
        patch=patch,
        f=f,
        Ys=Ys,
        x=x,
        Cp=float(Cp_a[0]),
        gamma=float(g_a[0]),
        K=float(K_a[0]),
        C_LF=C_LF,
        n_patches=n_patches,
    )


def efficiency(host: HostModel, shunt: OnePort) -> np.ndarray:
    """Absorbed-power efficiency ``4 Re(Y_s) Re(Y_sh) / |Y_s + Y_sh|^2`` on the host's band grid.

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        The shunt (ideal values or realised).

    Returns
    -------
    numpy.ndarray
        Efficiency on ``host.f`` (dimensionless; 1 at the conjugate match, negative when the shunt feeds power).
    """
    return absorbed_power_efficiency(host.Ys, shunt.admittance(host.f))


#: the damping requirements never exceed this share of what the bare plate has (its modes that no shunt
#: reaches keep zeta = eta/2 and decay at zeta Omega): a lightly damped plate must not make every design fail
PLATE_SHARE = 0.4


def required_damping(host: HostModel, zeta_min: float = DEFAULT_ZETA_MIN) -> tuple[float, float]:
    """``(zeta, rate)``: the minimum damping ratio and decay rate (1/s) a stable design must give every
    closed-loop pole: ``zeta_min`` and ``DEFAULT_MARGIN``, capped at ``PLATE_SHARE`` of the plate's own
    ``eta / 2`` and ``(eta / 2) Omega_11``.

    Parameters
    ----------
    host : HostModel
    zeta_min : float
        Requested minimum damping ratio ``-Re(s)/|s|`` (dimensionless).

    Returns
    -------
    zeta : float
        Required minimum damping ratio (dimensionless).
    rate : float
        Required decay rate ``-Re(s)``, 1/s.
    """
    z_plate = 0.5 * host.plate.eta
    w11 = 2.0 * math.pi * float(host.plate.natural_frequencies(1, 1))
    return min(float(zeta_min), PLATE_SHARE * z_plate), min(DEFAULT_MARGIN, PLATE_SHARE * z_plate * w11)


def _ratio_db(host: HostModel, eff: np.ndarray) -> float:
    # an active shunt can feed power (eff < 0); clip the ratio at a tiny positive value for the log
    return float(np.mean(10.0 * np.log10(np.maximum(1.0 + eff * host.x, 1e-6))))


def stability_margin(
    host: HostModel,
    shunt: OnePort,
    *,
    drift: float = DEFAULT_DRIFT,
    f_cut: float = PROXY_FCUT,
    n_patches: int = 1,
    patches=None,
    leak=NO_LEAK,
) -> dict:
    """Closed-loop poles of the shunted patch(es) on the coupled modal plate, for ``Cp (1 - drift)``,
    ``Cp`` and ``Cp (1 + drift)``, each with every leakage resistance of ``leak`` across each patch.

    Returns a dict: ``min_damping_ratio`` (worst ``-Re(s)/|s|`` over the scenarios), ``max_re`` (1/s, worst
    real part), per-scenario values, and ``neutral`` (0: a pole at s = 0, e.g. the conserved charge of a
    shunt with ``Y_sh(0) = 0`` and no leak, counts with damping ratio 0 and real part 0: marginal, never
    stable). Raises FloatingPointError when a pole is NaN.

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        The shunt on every patch (ideal op-amps).
    drift : float
        Relative drift of the blocked capacitance (dimensionless).
    f_cut : float
        Modal cut-off of the coupled model, Hz.
    n_patches : int
        Not used by the computation (the patches are ``patches``, or the host's one patch).
    patches : sequence, optional
        Patches on the plate, each carrying ``shunt``; default the host's one patch.
    leak : sequence of float
        Leakage resistances across each patch, ohm (``inf``: none); every one is a scenario.

    Returns
    -------
    dict
        ``min_damping_ratio``, ``max_re`` (1/s), ``scenarios`` (per ``(Cp scale, leak)``: the same two values, or
        ``error`` when the loop has no state-space form: then worst values ``-inf`` / ``inf``), ``neutral`` and
        ``f_cut`` (Hz).

    Raises
    ------
    FloatingPointError
        When a closed-loop pole is not finite.
    """
    pats = [host.patch] if patches is None else list(patches)
    out = {"scenarios": {}, "neutral": 0, "f_cut": f_cut}
    worst_z, worst_re = math.inf, -math.inf
    if patches is None:
        model = host.loop_model(f_cut)
    else:
        model = coupled.LoopModel(
            host.plate,
            [footprint(p) for p in pats],
            host.Cp,
            host.gamma,
            stiffness=host.K,
            f_cut=_model_f_cut(host.plate, f_cut),
        )
    for r_leak in leak:
        num, den = with_leak(shunt, r_leak).admittance_polynomials()
        try:
            realised, why = model.realise([(num, den)] * len(pats)), None  # once for the three scenarios
        except ValueError as exc:  # e.g. improper beyond a capacitor: no state-space form in any scenario
            realised, why = None, exc
        for scale in (1.0 - drift, 1.0, 1.0 + drift):
            key = scale if len(leak) == 1 else (scale, r_leak)
            try:
                if why is not None:
                    raise why
                P = model.poles(realised, Cp=host.Cp * scale)
            except ValueError as exc:  # e.g. Cp + C_inf = 0: no state-space form, not a usable design
                out["scenarios"][key] = {"error": str(exc)}
                worst_z, worst_re = -math.inf, math.inf
                continue
            if not np.all(np.isfinite(P)):
                raise FloatingPointError(
                    f"stability_margin: a closed-loop pole of the coupled plate is not finite at Cp x {scale:g}, "
                    f"{_leak_text(r_leak)} ({int(np.sum(~np.isfinite(P)))} of {P.size}): a NaN cannot enter a verdict"
                )
            # a pole at s = 0 (a conserved charge) is marginal: damping ratio 0 (not 0 / 0), real part 0
            scale_s = float(np.max(np.abs(P)))
            Q = np.where(np.abs(P) <= 1e-9 * scale_s, 0.0, P)
            aq = np.abs(Q)
            z = float(np.min(np.divide(-Q.real, aq, out=np.zeros(Q.size), where=aq > 0)))
            re = float(np.max(Q.real))
            out["scenarios"][key] = {"min_damping_ratio": z, "max_re": re}
            worst_z, worst_re = min(worst_z, z), max(worst_re, re)
    out["min_damping_ratio"] = worst_z
    out["max_re"] = worst_re
    return out


#: single-pole op-amp of the as-built checks (flat gain, gain-bandwidth product in Hz), as config.OpAmp
DEFAULT_A0, DEFAULT_GBW = OpampOptions.A0, OpampOptions.GBW
#: the gain-bandwidth spread (factor either way) an as-built design must tolerate, besides ideal op-amps
GBW_SPREAD = StabilityOptions.gbw_spread
#: extra relative drift beyond ``drift`` the as-built drift range must cover, so that no design is accepted
#: on the edge (the finite plate's modal scatter moves the bounds by a few 1e-3; docs/stable_designs.md)
DRIFT_MARGIN = StabilityOptions.drift_margin
#: the NC + R designs keep this much more than ``drift`` from their bounds (> DRIFT_MARGIN: the plate's share
#: moves the high-frequency limit by ~2e-4)
NC_MARGIN = 0.003


def opamp_models(A0: float = DEFAULT_A0, GBW: float = DEFAULT_GBW, spread: float = GBW_SPREAD) -> tuple:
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
    for ``built = build(m)`` (once per model ``m``) and every leak ``r`` (ohm; ``inf``: none).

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
    for m in models:
        built = build(m)
        for r in leaks:
            res.append(check(built, r))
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


def as_built_check(
    host: HostModel,
    shunt: OnePort,
    *,
    drift: float = DEFAULT_DRIFT,
    margin: float = DRIFT_MARGIN,
    A0: float = DEFAULT_A0,
    GBW: float = DEFAULT_GBW,
    spread: float = GBW_SPREAD,
    leak=NO_LEAK,
) -> AsBuiltCheck:
    """Check ``shunt`` (ideal values) as built with each op-amp model of :func:`opamp_models` ``(A0, GBW,
    spread)`` and each leakage resistance of ``leak`` (ohm) across the patch, on the host's undamped infinite
    plate; see :class:`AsBuiltCheck`. ``fraction`` is computed with the nominal ``(A0, GBW)`` realisation
    without leak.

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        The shunt with ideal element values.
    drift : float
        Required relative drift of ``Cp`` (dimensionless).
    margin : float
        Extra relative drift the range must cover beyond ``drift`` (dimensionless).
    A0 : float
        Op-amp open-loop DC gain (dimensionless).
    GBW : float
        Op-amp gain-bandwidth product, Hz.
    spread : float
        GBW spread factor (>= 1) of :func:`opamp_models`.
    leak : sequence of float
        Leakage resistances across the patch, ohm (``inf``: none).

    Returns
    -------
    AsBuiltCheck

    Raises
    ------
    ValueError
        On invalid op-amp parameters (:func:`opamp_models`) or a shunt that cannot be realised or checked
        (e.g. no capacitive high-frequency limit).
    FloatingPointError
        When a result holds a NaN (see :class:`AsBuiltCheck`).
    """
    from shuntcircuit.circuits import realise
    from shuntcircuit.stability.nyquist import nyquist_check

    src = host.nyquist_source()
    nominal = realise(shunt, A0=A0, GBW=GBW)
    return check_over(
        opamp_models(A0, GBW, spread),
        leak,
        lambda m: _realised(shunt, m),
        lambda built, r: nyquist_check(src, with_leak(built, r), 1e9, Cp=host.Cp),
        drift=drift,
        margin=margin,
        fraction=_ratio_db(host, efficiency(host, nominal)) / host.eq6_db,
    )


def modal_as_built_check(
    plate: Plate,
    patches,
    shunts,
    *,
    drift: float = DEFAULT_DRIFT,
    margin: float = DRIFT_MARGIN,
    A0: float = DEFAULT_A0,
    GBW: float = DEFAULT_GBW,
    spread: float = GBW_SPREAD,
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


@dataclass(frozen=True)
class Candidate:
    """One design with its figures of merit.

    ``stable``: every closed-loop pole (a pole at s = 0 included: damping ratio 0) has damping ratio
    ``>= zeta_min`` and real part ``<= -DEFAULT_MARGIN`` for nominal ``Cp`` and ``Cp (1 +/- drift)``, at every leak.
    ``fit_error``: RMS relative error of ``Z_sh`` against the Eq. (22) target on the band.
    ``efficiency``: band mean of eff. ``ratio_db``:
    band-averaged ``10 log10(1 + eff N / (2 pi MOF))``; ``fraction``: ``ratio_db / eq6_db``.
    ``not_checked``: why a check the recommendation needs could not be run or could not decide (a NaN, an
    "unconfirmed" verdict); such a candidate is reported, never recommended, and never counted as rejected
    by a check.

    Attributes
    ----------
    name : str
        Label of the design.
    shunt : OnePort or None
        The design (ideal values); None when no design was built.
    stable : bool
        Coupled-plate verdict with ideal op-amps (see above).
    min_damping_ratio : float
        Worst closed-loop damping ratio ``-Re(s)/|s|`` (dimensionless; NaN when not checked).
    max_re : float
        Worst closed-loop real part, 1/s.
    fit_error : float
        RMS relative error against the Eq. (22) target (dimensionless).
    efficiency : float
        Band mean of the absorbed-power efficiency (dimensionless).
    ratio_db : float
        Band-averaged ``E0/Ec``, dB.
    eq6_db : float
        Band-averaged Eq. (6) value, dB.
    notes : str
        Free-text notes (origin, checks not possible).
    stability : dict
        Output of :func:`stability_margin`.
    as_built : AsBuiltCheck or None
        As-built check, or None when skipped or not possible.
    not_checked : str
        Why a needed check could not run or decide; empty when all ran.
    variants : dict
        Model variant name -> its :class:`AsBuiltCheck` (one patch, infinite plate, drift relative to that
        variant's own blocked capacitance); empty when no variants are required.
    """

    name: str
    shunt: OnePort
    stable: bool
    min_damping_ratio: float
    max_re: float
    fit_error: float
    efficiency: float
    ratio_db: float
    eq6_db: float
    notes: str = ""
    stability: dict = field(default_factory=dict, repr=False)
    as_built: AsBuiltCheck | None = field(default=None, repr=False)
    not_checked: str = ""
    variants: dict = field(default_factory=dict, repr=False)

    @property
    def fraction(self) -> float:
        """``ratio_db / eq6_db``: the share of the Eq. (6) reduction (in dB) reached.

        Returns
        -------
        float
        """
        return self.ratio_db / self.eq6_db

    @property
    def recommendable(self) -> bool:
        """Stable with ideal op-amps on the coupled modal plate (``stable``) *and* as built over the op-amp
        models and the whole drift interval (``as_built``, argument principle on the infinite plate), the same
        under every model variant (``variants``), and no check left undone (``not_checked``).

        Returns
        -------
        bool
        """
        return bool(
            self.stable
            and self.as_built is not None
            and self.as_built.stable
            and all(c.stable for c in self.variants.values())
            and not self.not_checked
        )

    def to_dict(self) -> dict:
        """JSON-ready summary of the candidate.

        Returns
        -------
        dict
            The fields (element values in SI units under ``values``), ``fraction_of_eq6``, the as-built check as a
            dict and ``recommendable``.
        """
        return {
            "name": self.name,
            "values": None if self.shunt is None else self.shunt.values(),
            "stable": self.stable,
            "min_damping_ratio": self.min_damping_ratio,
            "max_re": self.max_re,
            "fit_error": self.fit_error,
            "efficiency": self.efficiency,
            "ratio_db": self.ratio_db,
            "eq6_db": self.eq6_db,
            "fraction_of_eq6": self.fraction,
            "notes": self.notes,
            "as_built": None if self.as_built is None else self.as_built.to_dict(),
            "not_checked": self.not_checked or None,
            "model_variants": {k: c.to_dict() for k, c in self.variants.items()},
            "recommendable": self.recommendable,
        }


def evaluate(
    host: HostModel,
    shunt: OnePort,
    name: str,
    *,
    drift: float = DEFAULT_DRIFT,
    zeta_min: float = DEFAULT_ZETA_MIN,
    f_cut: float = VERIFY_FCUT,
    notes: str = "",
    as_built: dict | bool = True,
    leak=NO_LEAK,
    variants=(),
) -> Candidate:
    """Figures of merit of ``shunt`` on ``host``: stability with ideal op-amps on the coupled model with modes
    up to ``f_cut``; ``as_built`` (True, or keywords of :func:`as_built_check`; False to skip) adds the
    as-built argument-principle check. A check that meets a NaN or cannot decide leaves the candidate in the
    report with :attr:`Candidate.not_checked` saying why (never recommended, never "unstable" for it).

    Parameters
    ----------
    host : HostModel
    shunt : OnePort
        The design (ideal values).
    name : str
        Label of the candidate.
    drift : float
        Relative drift of ``Cp`` the design must survive (dimensionless).
    zeta_min : float
        Requested minimum closed-loop damping ratio (dimensionless; capped by :func:`required_damping`).
    f_cut : float
        Modal cut-off of the coupled model, Hz.
    notes : str
        Notes carried into the candidate.
    as_built : bool or dict
        True, keywords of :func:`as_built_check`, or False to skip the as-built check.
    leak : sequence of float
        Leakage resistances across the patch, ohm (``inf``: none): every check runs at each.
    variants : sequence of (str, HostModel)
        The model variants the as-built check must also pass on (their own blocked capacitance each).

    Returns
    -------
    Candidate
    """
    eff = efficiency(host, shunt)
    Z = shunt.impedance(host.f)
    rel = np.abs(Z - host.Z_target) / np.abs(host.Z_target)
    unchecked = []
    try:
        st = stability_margin(host, shunt, drift=drift, f_cut=f_cut, leak=leak)
    except FloatingPointError as exc:  # no verdict from NaN poles: the candidate is not checked, not unstable
        st = {"min_damping_ratio": math.nan, "max_re": math.nan, "error": str(exc)}
        unchecked.append(f"coupled plate: {exc}")
    ab = None
    if as_built is not False:
        try:
            ab = as_built_check(host, shunt, drift=drift, leak=leak, **({} if as_built is True else dict(as_built)))
        except ValueError as exc:  # e.g. no capacitive high-frequency limit: no as-built verdict
            notes = f"{notes}; as-built check not possible: {exc}" if notes else f"as-built check not possible: {exc}"
        except FloatingPointError as exc:  # a NaN in the check: an error, reported, never a rejection
            unchecked.append(f"as built: {exc}")
        else:
            if ab.status == "unconfirmed":
                unchecked.append("as built, undecided: " + " | ".join(ab.undecided))
    checks = {}
    if ab is not None:
        kw = {} if as_built is True else dict(as_built)
        for vname, vhost in variants:
            try:
                checks[vname] = as_built_check(vhost, shunt, drift=drift, leak=leak, **kw)
            except FloatingPointError as exc:
                unchecked.append(f"as built, model variant {vname}: {exc}")
                break
            if checks[vname].status == "unconfirmed":
                unchecked.append(f"as built, model variant {vname}, undecided: " + " | ".join(checks[vname].undecided))
            if not checks[vname].stable:
                break  # one failing variant decides; the others are not needed
    if unchecked:
        why = "; ".join(unchecked)
        notes = f"{notes}; not checked: {why}" if notes else f"not checked: {why}"
    z_req, m_req = required_damping(host, zeta_min)
    return Candidate(
        name=name,
        shunt=shunt,
        stable=bool(st["min_damping_ratio"] >= z_req and st["max_re"] <= -m_req),
        min_damping_ratio=st["min_damping_ratio"],
        max_re=st["max_re"],
        fit_error=float(np.sqrt(np.mean(rel**2))),
        efficiency=float(np.mean(eff)),
        ratio_db=_ratio_db(host, eff),
        eq6_db=host.eq6_db,
        notes=notes,
        stability=st,
        as_built=ab,
        not_checked="; ".join(unchecked),
        variants=checks,
    )


# --------------------------------------------------------------------------------------- optimiser


def _match_residuals(host, shunt):
    """Efficiency-weighted mismatch: ``sqrt(w) (Y_sh - conj(Y_s)) / (2 Re Y_s)`` (Re and Im), with
    ``1 - eff ~ |.|^2`` for small mismatch and ``w`` the dB sensitivity ``x / (1 + x)`` (normalised)."""
    Ysh = shunt.admittance(host.f)
    r = (Ysh - np.conj(host.Ys)) / (2.0 * host.Ys.real)
    w = host.x / (1.0 + host.x)
    w = np.sqrt(w / w.sum())
    return np.concatenate([w * r.real, w * r.imag])


def _optimise(host, build, starts, *, drift, zeta_min, f_cut=PROXY_FCUT, max_nfev=60, weight=30.0):
    """Minimise the efficiency-weighted mismatch over the parameters ``x`` of ``build`` plus a continuous
    penalty on the constraint violation of the closed-loop poles of the coupled proxy model (``Cp (1 +/-
    drift)``): damping ratio ``>= 1.5 zeta_min`` and real part ``<= -2 DEFAULT_MARGIN`` (stricter than the
    final verdict, so that a penalty optimum that creeps over the wall is still feasible). Least squares from
    each start (feasible or not); returns the evaluated point with the largest band-averaged dB reduction
    that meets the final constraint, (shunt, x), or None."""
    from scipy.optimize import least_squares

    n_res = 2 * host.f.size
    z_fin, m_fin = required_damping(host, zeta_min)
    z_req, m_req = 1.5 * z_fin, 2.0 * m_fin
    re_scale = 2.0 * math.pi * float(host.f[0])

    def violation(sh):
        try:
            st = stability_margin(host, sh, drift=drift, f_cut=f_cut)
        except FloatingPointError:  # no verdict for this point: the search steers away (never returned)
            return 10.0, {"min_damping_ratio": -math.inf, "max_re": math.inf}
        z, re = st["min_damping_ratio"], st["max_re"]
        if not (np.isfinite(z) and np.isfinite(re)):
            return 10.0, st
        return max(z_req - z, 0.0) + max(re + m_req, 0.0) / re_scale, st

    seen: list = []  # best evaluated point meeting the final constraint: (cost, shunt, x)

    def resid(x):
        try:
            sh = build(x)
            r = _match_residuals(host, sh)
        except (ValueError, OverflowError, ZeroDivisionError, FloatingPointError):
            return np.full(n_res + 1, 1e3)
        if not np.all(np.isfinite(r)):
            return np.full(n_res + 1, 1e3)
        viol, st = violation(sh)
        if st["min_damping_ratio"] >= z_fin and st["max_re"] <= -m_fin:
            cost = -_ratio_db(host, efficiency(host, sh))  # keep the feasible point with the most dB
            if not seen or cost < seen[0][0]:
                seen[:] = [(cost, sh, np.array(x, float))]
        return np.append(r, weight * min(viol, 10.0))

    for x0 in starts:
        least_squares(resid, np.asarray(x0, float), method="trf", diff_step=1e-4, max_nfev=max_nfev)
    return None if not seen else (seen[0][1], seen[0][2])


def _grid_best(host, make, grid):
    """The one-port of ``make(p)`` with the highest band-averaged dB reduction over the 1-D ``grid``."""
    scores = [_ratio_db(host, efficiency(host, make(p))) for p in grid]
    return make(grid[int(np.argmax(scores))])


def parallel_nc_design(
    host: HostModel,
    *,
    drift: float = DEFAULT_DRIFT,
    nc_margin: float = NC_MARGIN,
    cp_floor: float | None = None,
    **_,
) -> OnePort:
    """Parallel ``C(-a Cp) | R``: stable for any ``R > 0`` iff ``a < 1`` (blocked-capacitance bound:
    ``s (Cp - a Cp) + Y_bar + 1/R`` is positive real), so ``a = 1 - drift - nc_margin`` keeps the bound
    under the drift; ``R`` is the best of a log grid for the band-averaged dB reduction.

    Parameters
    ----------
    host : HostModel
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    nc_margin : float
        Extra relative distance from the bound (dimensionless).
    cp_floor : float, optional
        The smallest blocked capacitance the design must hold on (F; e.g. over model variants), default
        ``host.Cp``.
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    OnePort
        ``Cn | R`` with ``Cn`` in F and ``R`` in ohm.
    """
    a = 1.0 - drift - nc_margin
    cp = host.Cp if cp_floor is None else min(host.Cp, v.positive("cp_floor", cp_floor, "F"))
    G0 = float(np.mean(host.Ys.real))
    grid = np.geomspace(0.02 / G0, 50.0 / G0, 400)
    return _grid_best(host, lambda r: C(-a * cp, "Cn") | R(float(r), "R"), grid)


def series_nc_design(
    host: HostModel,
    *,
    drift: float = DEFAULT_DRIFT,
    nc_margin: float = NC_MARGIN,
    dc_resistance: float | None = None,
    **_,
) -> OnePort:
    """Series ``R + C(-b C_LF)``: stable iff ``b > 1`` (bonded low-frequency capacitance bound, Routh-
    Hurwitz), so ``|Cn| = C_LF + (drift + nc_margin) Cp``; ``R`` from a log grid.

    The net DC capacitance of the loop, ``C_LF - |Cn|``, is negative, so the loop is stable at DC only with
    a negative net DC conductance: ``dc_resistance`` (ohm) puts ``-(R + dc_resistance)`` across ``Cn``
    (a resistor across its NIC's reference capacitor), giving ``Y(0) = -1 / dc_resistance``. Without it the
    shunt has no DC path: a pole at s = 0 (marginal), which any leak makes unstable.

    Parameters
    ----------
    host : HostModel
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    nc_margin : float
        Extra relative distance from the bound, in units of ``Cp`` (dimensionless).
    dc_resistance : float, optional
        Magnitude of the net negative DC resistance, ohm (> 0); None: no DC path.
    **_
        Ignored (so that every builder takes the same keywords).

    Returns
    -------
    OnePort
        ``R + Cn`` (or ``R + (Cn | Rn)``) with ``R``, ``Rn`` in ohm and ``Cn`` in F.
    """
    Cn = -(host.C_LF + (drift + nc_margin) * host.Cp)
    w = 2.0 * math.pi * float(np.mean(host.f))
    R0 = float(np.mean(host.Ys.real)) / (w * host.C_LF) ** 2
    grid = np.geomspace(R0 / 50.0, R0 * 50.0, 400)
    if dc_resistance is None:
        return _grid_best(host, lambda r: R(float(r), "R") + C(Cn, "Cn"), grid)
    rdc = v.positive("dc_resistance", dc_resistance, "ohm")
    return _grid_best(host, lambda r: R(float(r), "R") + (C(Cn, "Cn") | R(-(float(r) + rdc), "Rn")), grid)


def eq38_constrained_design(
    host: HostModel,
    start: dict | None = None,
    *,
    drift: float = DEFAULT_DRIFT,
    zeta_min: float = DEFAULT_ZETA_MIN,
    max_nfev: int = 60,
    continuation: int = 5,
    proxy_f_cut: float = PROXY_FCUT,
    dc_resistance: float | None = None,
) -> OnePort:
    """Eq. (38) ``Cn | ((Ro | Lo1) + Co + Lo2)`` (with ``dc_resistance``: ``Cn | Rn | (...)``,
    ``Rn = -dc_resistance``, the DC path of :func:`~shuntcircuit.circuits.topologies.eq38`), values free,
    fitted to the conjugate target in the efficiency-weighted sense subject to every closed-loop pole of the coupled
    proxy model having damping ratio ``>= zeta_min`` (and real part ``<= -DEFAULT_MARGIN``) for ``Cp (1 +/-
    drift)``.

    Stability structure (Routh-Hurwitz on a host of capacitance C, docs/stable_designs.md): ``Cn`` inside
    the parallel bound ``|Cn| < (1 - drift) Cp``, and the branch a *series* negative capacitance across what
    is left, ``Co < -(C + Cn)``, with ``Lo2 > 0`` (the paper's sign ``Lo2 < 0`` is unstable for any values
    on such a host). The negative capacitance then falls from about ``|Cn| + |Co|`` at low frequency to
    ``|Cn|`` above the branch's corner, tracking ``Im(Y_s)/omega``. The drift is reached by continuation
    (``continuation`` steps from 0), each step starting from the previous optimum. ``start`` adds a start.

    Parameters
    ----------
    host : HostModel
    start : dict, optional
        Eq. (38) values ``Ro`` (ohm), ``Lo1``, ``Lo2`` (H), ``Co``, ``Cn`` (F) of an extra start.
    drift : float
        Relative drift of ``Cp`` (dimensionless).
    zeta_min : float
        Requested minimum closed-loop damping ratio (dimensionless).
    max_nfev : int
        Function-evaluation limit of each least-squares run.
    continuation : int
        Number of drift steps from 0 to ``drift`` (<= 1: the full drift at once).
    proxy_f_cut : float
        Modal cut-off of the proxy coupled model, Hz.
    dc_resistance : float, optional
        Magnitude (ohm, > 0) of the negative resistance across the terminals; None: no DC path.

    Returns
    -------
    OnePort
        The Eq. (38) one-port (F, ohm, H).

    Raises
    ------
    RuntimeError
        When no start leads to a stable design.
    """
    keys = ("Ro", "Lo1", "Co", "Lo2")
    Rn = None if dc_resistance is None else -v.positive("dc_resistance", dc_resistance, "ohm")

    def builder(sg, a_max):
        def build(x):
            vals = {k: sg[k] * math.exp(xi) for k, xi in zip(keys, x[:4], strict=True)}
            return eq38(**vals, Cn=-a_max * host.Cp / (1.0 + math.exp(-x[4])), Rn=Rn)

        return build

    def encode(vals, a_max):
        cn = min(abs(vals["Cn"]) / host.Cp, 0.999 * a_max)
        return [math.log(abs(vals[k])) for k in keys] + [math.log(cn / (a_max - cn))]

    physics = {"Ro": 1.0, "Lo1": 1.0, "Co": -1.0, "Lo2": 1.0}
    G0 = float(np.mean(host.Ys.real))
    w_hi = 2.0 * math.pi * float(host.f[-1])
    seeds = []
    for cn_frac in (0.98, 0.94):
        co = 1.3 * (host.C_LF - cn_frac * host.Cp)
        for ro in (0.3 / G0, 3.0 / G0):
            seeds.append(
                (
                    physics,
                    {"Ro": ro, "Lo1": ro / w_hi, "Co": -co, "Lo2": 0.2 / (w_hi**2 * co), "Cn": -cn_frac * host.Cp},
                )
            )
    if start is not None:
        seeds.append(({k: math.copysign(1.0, start[k]) for k in keys}, dict(start)))
    # the series NC + R is an Eq. (38) circuit (Cn -> 0-, Lo1 -> oo, Lo2 -> 0+): a start that is feasible
    # at the full drift, refined without continuation
    ser = series_nc_design(host, drift=drift).values()  # its values only (the DC path is Rn here)
    w_lo = 2.0 * math.pi * float(host.f[0])
    series_seed = {
        "Ro": ser["R"],
        "Lo1": 1e3 * ser["R"] / w_lo,
        "Co": ser["Cn"],
        "Lo2": 1e-3 / (w_hi**2 * host.Cp),
        "Cn": -1e-3 * host.Cp,
    }
    steps_all = [drift] if continuation <= 1 else list(np.linspace(0.0, drift, int(continuation)))
    best = None
    for i, (sg, vals) in enumerate([*seeds, (physics, series_seed)]):
        cur = vals
        steps = [drift] if i == len(seeds) else steps_all
        for d in steps:
            a_max = (1.0 - d) * (1.0 - 1e-3)
            out = _optimise(
                host,
                builder(sg, a_max),
                [encode(cur, a_max)],
                drift=d,
                zeta_min=zeta_min,
                max_nfev=max_nfev,
                f_cut=proxy_f_cut,
            )
            if out is None:
                cur = None
                break
            cur = out[0].values()
        if cur is not None:
            sh = eq38(**{k: cur[k] for k in (*keys, "Cn")}, Rn=Rn)
            cost = -_ratio_db(host, efficiency(host, sh))
            if best is None or cost < best[1]:
                best = (sh, cost)
    if best is None:
        raise RuntimeError("no stable Eq. (38) design found from the starts")
    return best[0]


# ------------------------------------------------------------------- drift-robust design as built


#: Eq. (38) search box of :func:`robust_design` (absolute values; signs Cn < 0, Co < 0, the rest > 0), in
#: units of the host: capacitances in Cp, Ro in 1 / (omega_lo Cp), inductances in 1 / (omega_lo^2 Cp)
EQ38_BOX = {"Cn": (0.80, 0.995), "Ro": (0.01, 10.0), "Lo1": (1e-3, 10.0), "Co": (0.008, 0.5), "Lo2": (1e-6, 1.0)}
EQ38_SIGNS = {"Cn": -1.0, "Ro": 1.0, "Lo1": 1.0, "Co": -1.0, "Lo2": 1.0}
#: grid (Hz) of the slab clearance inside the search (the verdict uses the adaptive Nyquist grid)
ROBUST_GRID = (1e-2, 1e9, 1500)
#: candidates of the search verified on the modal plate before giving up (each ~2 s with 12 000 modes)
MODAL_TRIES = 4


def _eq38_as_built(vals: dict, A0: float, GBW: float, R1: float = 10e3, R2: float = 10e3) -> OnePort:
    """Eq. (38) with ``Cn < 0``, ``Co < 0`` (and ``Rn < 0`` when in ``vals``) realised as
    :func:`shuntcircuit.circuits.realise` does it (Fig. 13: NIC U1 on ``|Co|`` last in the series branch,
    open-circuit stable; NIC U2 on ``|Cn|`` (``| |Rn|``), short-circuit stable), single-pole op-amps
    ``(A0, GBW)``, without realise's tree search (for inner loops)."""
    from shuntcircuit.circuits.nic import NIC
    from shuntcircuit.circuits.oneport import L

    branch = (
        (R(vals["Ro"], "Ro") | L(vals["Lo1"], "Lo1"))
        + L(vals["Lo2"], "Lo2")
        + NIC(C(-vals["Co"], "Co"), R1=R1, R2=R2, name="U1", A0=A0, GBW=GBW, orientation="ocs")
    )
    zn = C(-vals["Cn"], "Cn") if vals.get("Rn") is None else C(-vals["Cn"], "Cn") | R(-vals["Rn"], "Rn")
    return branch | NIC(zn, R1=R1, R2=R2, name="U2", A0=A0, GBW=GBW, orientation="scs")


def _slab_violation(Phi: np.ndarray, phi_0: complex, phi_inf: float, D: float, eps: float) -> float:
    """How far ``Phi = (Y_s + Y_sh) / (j omega Cp)`` comes into the forbidden set: the real segment
    ``[-D, D]`` widened by ``eps`` (a loop zero crosses the ``j omega`` axis at drift ``delta`` exactly where
    ``Phi = -delta``), plus the DC and high-frequency limits. Zero when the drift range covers
    ``[-D - eps, D + eps]`` on the grid; continuous in the shunt's values (a penalty for the search)."""
    d = np.abs(Phi - np.clip(Phi.real, -D, D))
    out = float(np.sum(np.maximum(eps - d, 0.0)))
    out += max(0.0, D + eps - phi_inf)
    if abs(phi_0.imag) < 1e-3:  # a real DC limit (charge-conserving shunt)
        out += max(0.0, D + eps - abs(phi_0.real))
    return out


def robust_design(
    host: HostModel,
    *,
    drift: float = DEFAULT_DRIFT,
    margin: float = DRIFT_MARGIN,
    clearance: float = 0.004,
    A0: float = DEFAULT_A0,
    GBW: float = DEFAULT_GBW,
    spread: float = GBW_SPREAD,
    start: dict | None = None,
    seed=0,
    popsize: int = 8,
    maxiter: int = 40,
    polish_iter: int = 600,
    modal_source=None,
    dc_resistance: float | None = None,
    leak=NO_LEAK,
    variants=(),
    modal_check=None,
) -> OnePort:
    """Eq. (38) designed *as built*: the best band-averaged dB reduction with NICs on single-pole op-amps
    ``(A0, GBW)`` subject to stability for every op-amp model of :func:`opamp_models` ``(A0, GBW, spread)``
    (ideal, GBW / spread, GBW, GBW * spread) and every drift of ``Cp`` in ``[-drift, drift]``.

    The constraint is the exact crossing criterion of :func:`shuntcircuit.stability.nyquist.drift_crossings` on the
    host's undamped infinite plate: the curve ``Phi = (Y_s + Y_sh) / (j omega Cp)`` keeps a distance
    ``clearance`` from the real segment ``[-drift, drift]`` (and the DC and high-frequency limits lie
    outside it by ``clearance``), so that no loop zero reaches the ``j omega`` axis for any drift in the
    interval; nominal stability (winding number) is checked by :func:`~shuntcircuit.stability.nyquist.nyquist_check`
    for every model at every feasible point, with the drift range covering ``drift + margin``. Search:
    differential evolution (``scipy``; reproducible: ``seed`` is an int or a ``numpy.random.Generator``) over
    log-values in :data:`EQ38_BOX`, then Nelder-Mead from the best point; ``start`` (Eq. 38 values, e.g.
    the pole-constrained design) joins the initial population.

    ``modal_source`` (a :func:`shuntcircuit.stability.nyquist_matrix.plate_source_matrix` of patches with the host's
    blocked capacitance, all to carry this shunt) adds the same clearance on the modal plate: with one shunt
    ``Y_sh`` on every patch, the drift crossings are where an eigenvalue of ``Y_s / (j omega Cp)`` plus
    ``Y_sh / (j omega Cp)`` is real, so the eigenvalues of the source matrix are computed once on a grid that
    resolves the plate's resonances (ratio ``1 + zeta/3`` from half the first plate mode, at most 100 Hz, to
    50 kHz) and each eigenvalue branch is held off the segment.
    :func:`modal_as_built_check` verifies the answer exactly.

    Returns the ideal-valued Eq. (38) one-port; :func:`as_built_check` verifies it. Raises RuntimeError
    when no feasible point is found, FloatingPointError when a verification meets a NaN (an error, not a
    refusal). SI units (F, ohm, H, Hz).

    Parameters
    ----------
    host : HostModel
    drift : float
        Relative drift of ``Cp`` the design must survive (dimensionless, >= 0).
    margin : float
        Extra relative drift the verified range must cover beyond ``drift`` (dimensionless, >= 0).
    clearance : float
        Distance kept from the segment ``[-drift, drift]`` in the search (dimensionless, > 0, >= ``margin``).
    A0 : float
        Op-amp open-loop DC gain (dimensionless).
    GBW : float
        Op-amp gain-bandwidth product, Hz.
    spread : float
        GBW spread factor (>= 1) of :func:`opamp_models`.
    start : dict, optional
        Eq. (38) values ``Cn``, ``Co`` (F), ``Ro`` (ohm), ``Lo1``, ``Lo2`` (H) joining the initial population.
    seed : int or numpy.random.Generator
        Random seed or generator of the search.
    popsize : int
        Population size multiplier of the differential evolution (>= 1).
    maxiter : int
        Generations of the differential evolution (>= 1).
    polish_iter : int
        Iteration limit of the Nelder-Mead polish (>= 1).
    modal_source : PlateSourceMatrix, optional
        Source matrix of the patches on the modal plate (blocked capacitance equal to ``host.Cp``).
    dc_resistance : float, optional
        Magnitude (ohm, > 0) of the DC path ``Rn = -dc_resistance`` across the terminals
        (:func:`~shuntcircuit.circuits.topologies.eq38`); None: the paper's circuit, no DC path.
    leak : sequence of float
        Leakage resistances across the patch (ohm, ``inf``: none) at which every verification runs (the
        search's penalty, a band criterion, runs without leak: a leak of >= 1e7 ohm moves the band's loop
        zeros by less than the clearance; the verdicts are exact).
    variants : sequence of (str, HostModel, PlateSourceMatrix or None)
        Other electromechanical models of the same patch (name, host, and the modal source matrix of all
        patches under it, or None): the penalty and the verification hold on each too, the drift relative to
        each one's own blocked capacitance. The objective stays the one of ``host``.
    modal_check : callable, optional
        ``modal_check(shunt) -> bool``: the exact all-patches modal-plate verdict under the host's model (e.g. a
        caller's memoised check, so that its acceptance does not redo it); default
        :func:`modal_as_built_check` on ``modal_source``.

    Returns
    -------
    OnePort
        The ideal-valued Eq. (38) one-port (F, ohm, H).

    Raises
    ------
    ValueError
        When ``drift`` or ``margin`` is negative, ``clearance`` is not positive or below ``margin``, an
        iteration count is below 1, or ``modal_source`` holds another blocked capacitance.
    RuntimeError
        When no feasible point is found.
    FloatingPointError
        When a verification meets a NaN.
    """
    from scipy.optimize import differential_evolution, minimize

    drift = v.nonnegative("drift", drift)
    margin = v.nonnegative("margin", margin)
    clearance = v.positive("clearance", clearance)
    if not clearance >= margin:
        raise ValueError(f"clearance must be >= margin; got clearance={clearance!r}, margin={margin!r}")
    popsize, maxiter, polish_iter = (int(x) for x in (popsize, maxiter, polish_iter))
    for name, val in (("popsize", popsize), ("maxiter", maxiter), ("polish_iter", polish_iter)):
        if val < 1:
            raise ValueError(f"{name} must be an integer >= 1; got {val}")
    Rn = None if dc_resistance is None else -v.positive("dc_resistance", dc_resistance, "ohm")
    prob = _RobustProblem(
        host, drift, margin, clearance, (A0, GBW, spread), modal_source, Rn=Rn, leak=tuple(leak), variants=variants
    )
    prob.modal_check = modal_check
    bounds = [(math.log(EQ38_BOX[k][0]), math.log(EQ38_BOX[k][1])) for k in prob.keys]
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    init = rng.uniform([b[0] for b in bounds], [b[1] for b in bounds], size=(popsize * len(prob.keys), len(prob.keys)))
    if start is not None:
        init[0] = [math.log(min(max(abs(start[k]) / prob.unit[k], EQ38_BOX[k][0]), EQ38_BOX[k][1])) for k in prob.keys]
    # the verdicts (best_verified) run with numpy's warnings on: a NaN there raises FloatingPointError (the
    # checks refuse it), which propagates: a point that cannot be checked is an error, not a refused point
    differential_evolution(prob.cost, bounds, init=init, maxiter=maxiter, tol=1e-8, polish=False, rng=rng)
    # the modal-plate check (seconds) runs on the polished answer first; the DE points are its fallback
    de_feasible = list(prob.feasible)
    x = prob.best_verified(modal=False)
    if x is not None:
        x_de = x
        prob.feasible.clear()
        prob.cost(x)  # the verified point is a candidate of the polish too
        opts = {"maxiter": polish_iter, "xatol": 1e-7, "fatol": 1e-8}
        minimize(prob.cost, x, method="Nelder-Mead", options=opts)
        x = prob.best_verified()
        if x is None and prob.modal_source is not None:  # none of the polish passed: the DE's best that does
            prob.feasible[:] = de_feasible
            x = prob.best_verified()
        elif x is None:  # more than 50 better points, none verified: keep the verified one
            x = x_de
    if x is None:
        raise RuntimeError("no Eq. (38) design is stable as built for every op-amp model and drift in the box")
    return prob.build(x)


class _RobustProblem:
    """The search problem of :func:`robust_design`: the penalised cost over log-values in :data:`EQ38_BOX`
    (slab clearance on the infinite plate and, with ``modal_source``, on every eigenvalue branch of the modal
    plate) and the exact verification of the feasible points it collects."""

    def __init__(
        self, host: HostModel, drift, margin, clearance, opamp, modal_source, Rn=None, leak=NO_LEAK, variants=()
    ):
        A0, GBW, spread = opamp
        self.Rn, self.leak = Rn, tuple(leak)
        self.host, self.drift, self.margin, self.clearance = host, drift, margin, clearance
        self.A0, self.GBW, self.spread = A0, GBW, spread
        self.models = opamp_models(A0, GBW, spread)
        self.nominal = (float(A0), float(GBW))
        self.keys = tuple(EQ38_BOX)
        w0 = 2.0 * math.pi * float(host.f[0])
        Cp = host.Cp
        self.unit = {"Cn": Cp, "Co": Cp, "Ro": 1.0 / (w0 * Cp), "Lo1": 1.0 / (w0**2 * Cp), "Lo2": 1.0 / (w0**2 * Cp)}
        self.fg = np.geomspace(*ROBUST_GRID[:2], int(ROBUST_GRID[2]))
        self.sg = 2j * np.pi * self.fg
        self.modal_source = modal_source
        self.fm = self.sm = None
        if modal_source is not None:
            zeta = max(float(getattr(modal_source, "zeta", 0.0)), 1e-4)
            # from below the first plate mode: with a DC path the net DC conductance acts on the lowest modes
            f_lo = min(100.0, 0.5 * float(host.plate.natural_frequencies(1, 1)))
            self.fm = np.geomspace(f_lo, 5e4, int(math.log(5e4 / f_lo) / math.log1p(zeta / 3.0)) + 1)
            self.sm = 2j * np.pi * self.fm
        # the host and every model variant: (name, host, source on fg, Cp, modal eigenvalues on fm or None)
        self.hosts = [self._prepared("default", host, modal_source)]
        self.hosts += [self._prepared(name, h, ms) for name, h, ms in variants]
        self.variants = [(name, h, ms) for name, h, ms in variants]
        self.feasible: list = []  # slab-feasible points (cost, x); the answer is the best one that passes verified()

    def _prepared(self, name, host, modal_source):
        Cp = host.Cp
        lam = None
        if modal_source is not None:
            if self.fm is None:
                raise ValueError(f"model variant {name}: a modal source needs the default model's modal source too")
            Cb = np.asarray(modal_source.Cp, dtype=float)
            if not np.allclose(Cb, Cp, rtol=1e-9):
                raise ValueError(
                    f"modal_source must hold patches with the host's blocked capacitance {Cp:.6g} F; got {Cb}"
                )
            lam = np.linalg.eigvals(np.asarray(modal_source(self.fm))) / (self.sm[:, None] * Cp)
        return (name, host, host.nyquist_source()(self.fg), Cp, lam)

    def values(self, x) -> dict:
        vals = {k: EQ38_SIGNS[k] * self.unit[k] * math.exp(xi) for k, xi in zip(self.keys, x, strict=True)}
        return vals if self.Rn is None else {**vals, "Rn": self.Rn}

    def build(self, x) -> OnePort:
        return eq38(**self.values(x))

    @staticmethod
    def built(sh, m):
        return sh if m[0] is None else _realised(sh, m)  # ideal NICs: the same admittance

    def built_fast(self, x, m):  # what realise() builds for these signs (checked in tests), 80 times faster
        if m[0] is None:
            return self.build(x)
        return _eq38_as_built(self.values(x), A0=m[0], GBW=m[1])

    def cost(self, x) -> float:
        with np.errstate(all="ignore"):  # extreme trial values overflow: penalised below, never a verdict
            return self._cost(x)

    def _penalty(self, t) -> float:
        Yt = t.admittance(self.fg)
        Ytm = None if self.fm is None else t.admittance(self.fm)
        pen = 0.0
        for _, _, Ysg, Cp, lam in self.hosts:
            Phi = (Ysg + Yt) / (self.sg * Cp)
            if not np.all(np.isfinite(Phi)):
                return math.inf
            # 1 GHz stands for infinity here (three decades above the op-amps); the verdict is exact
            pen += _slab_violation(Phi, Phi[0], float(Phi[-1].real), self.drift, self.clearance)
            if lam is not None:  # every eigenvalue branch of the modal plate
                Pm = lam + (Ytm / (self.sm * Cp))[:, None]
                d = np.abs(Pm - np.clip(Pm.real, -self.drift, self.drift))
                pen += float(np.sum(np.maximum(self.clearance - d, 0.0)))
        return pen

    def _cost(self, x) -> float:
        try:
            pen = 0.0
            for m in self.models:
                p = self._penalty(self.built_fast(x, m))
                if math.isinf(p):
                    return 10.0
                pen += p
        except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError):
            return 10.0
        if pen > 0.0:
            return 2.0 + pen
        val = -_ratio_db(self.host, efficiency(self.host, self.built_fast(x, self.nominal))) / self.host.eq6_db
        self.feasible.append((val, np.array(x, dtype=float)))
        return val

    def verified(self, x) -> bool:
        """Winding number (nominal stability) and the exact drift range, every op-amp model and leak, on the
        host and every model variant."""
        from shuntcircuit.stability.nyquist import nyquist_check

        sh = self.build(x)
        return all(
            nyquist_check(
                h.nyquist_source(), with_leak(self.built(sh, m), r_leak), 1e9, Cp=h.Cp, n_points=1500
            ).stable_for(self.drift, self.margin)
            for _, h, _, _, _ in self.hosts
            for m in self.models
            for r_leak in self.leak
        )

    def verified_modal(self, x) -> bool:
        """The same with every patch on the modal plate (its winding is not in the penalty), the host's model
        (the variants' modal checks are the caller's ``accept``: they cost seconds each)."""
        if getattr(self, "modal_check", None) is not None:
            return bool(self.modal_check(self.build(x)))
        return modal_as_built_check(
            self.host.plate,
            None,
            self.build(x),
            drift=self.drift,
            margin=self.margin,
            A0=self.A0,
            GBW=self.GBW,
            spread=self.spread,
            source=self.modal_source,
            leak=self.leak,
        ).stable

    def best_verified(self, modal: bool = True):
        """The best feasible point that passes the exact checks (None if none of the best 50 does); ``modal``:
        the modal-plate check too (when there is a modal source)."""
        self.feasible.sort(key=lambda e: e[0])
        tries = 0
        for k, (_, x) in enumerate(self.feasible[:50]):
            if self.verified(x):
                if modal and self.modal_source is not None:
                    if tries == MODAL_TRIES:
                        return None
                    tries += 1
                    if not self.verified_modal(x):
                        continue
                del self.feasible[:k]
                return x
        return None


# ----------------------------------------------------------------------------------------- report


@dataclass(frozen=True)
class DesignReport:
    """Candidates (stable and unstable), the recommended one (best stable, or None) and the goal check.

    Attributes
    ----------
    candidates : tuple of Candidate
        Every candidate, in the order built.
    recommended : Candidate or None
        The recommended candidate; None when none is recommendable.
    host : HostModel
        The host the candidates were evaluated on.
    goal : float
        Fraction of the Eq. (6) reduction (dB, band-averaged) the recommended design should reach.
    variant_hosts : tuple of (str, HostModel)
        The hosts of the other model variants the candidates were also checked on.
    """

    candidates: tuple
    recommended: Candidate | None
    host: HostModel
    goal: float = GOAL
    variant_hosts: tuple = ()

    @property
    def goal_met(self) -> bool:
        """Whether a design is recommended and reaches :attr:`goal` of the Eq. (6) reduction.

        Returns
        -------
        bool
        """
        return self.recommended is not None and self.recommended.fraction >= self.goal

    def summary(self) -> str:
        """Plain-text table of the candidates and the recommendation (undefined figures of merit print as "--").

        Returns
        -------
        str
        """
        lines = [
            f"band {self.host.f[0]:.1f}-{self.host.f[-1]:.0f} Hz, N = {self.host.n_patches}, "
            f"Eq. (6) band-averaged {self.host.eq6_db:.3f} dB",
            f"{'design':<28} {'stable':>6} {'zeta_min':>9} {'max Re':>10} {'fit err':>8} {'eff':>6} "
            f"{'E0/Ec dB':>9} {'of Eq.6':>7} {'as built':>9} {'drift range (as built)':>23}",
        ]
        for c in self.candidates:
            if c.shunt is None:  # no design: its figures of merit do not exist (never printed as nan / inf)
                lines.append(f"{c.name:<28} {c.notes}")
                continue
            ab = c.as_built
            if ab is None:
                built, dr = ("not checked" if c.not_checked else "--"), "--"
            elif ab.status == "unconfirmed":
                built, dr = "undecided", "undecided"
            else:
                built, dr = ("yes" if ab.stable else "NO"), format_drift_range(ab.drift_range)
            checked = not math.isnan(c.min_damping_ratio)  # NaN: the coupled-plate check could not run
            lines.append(
                f"{c.name:<28} {(('yes' if c.stable else 'NO') if checked else '--'):>6} "
                f"{_num(c.min_damping_ratio, '9.4f')} {_num(c.max_re, '10.4g')} {_num(c.fit_error, '8.3f')} "
                f"{_num(c.efficiency, '6.3f')} {_num(c.ratio_db, '9.3f')} {_num(100 * c.fraction, '6.1f')}% "
                f"{built:>9} {dr:>23}"
            )
            if c.not_checked:
                lines.append(f"{'':<28} not checked: {c.not_checked}")
        lines.append(
            "stable: coupled modal plate, ideal op-amps, Cp and Cp (1 +/- drift); as built: ideal and "
            "single-pole op-amps (GBW spread), argument principle over the whole drift interval"
        )
        if self.recommended is None:
            lines.append("no stable design found: nothing recommended")
        else:
            lines.append(
                f"recommended: {self.recommended.name} ({100 * self.recommended.fraction:.1f} % of the "
                f"Eq. (6) reduction; goal {100 * self.goal:.0f} %: "
                f"{'met' if self.goal_met else 'NOT met'})"
            )
        return "\n".join(lines)

    def to_dict(self) -> dict:
        """JSON-ready summary of the report.

        Returns
        -------
        dict
            ``candidates`` (:meth:`Candidate.to_dict`), ``recommended`` (name or None), ``goal``, ``goal_met``,
            ``eq6_db`` (dB) and ``band_hz`` (Hz).
        """
        return {
            "candidates": [c.to_dict() for c in self.candidates],
            "recommended": None if self.recommended is None else self.recommended.name,
            "goal": self.goal,
            "goal_met": self.goal_met,
            "eq6_db": self.host.eq6_db,
            "band_hz": [float(self.host.f[0]), float(self.host.f[-1])],
        }


def recommend_design(
    plate: Plate,
    patch,
    f_band=None,
    *,
    n_patches: int = 6,
    stability: StabilityOptions = StabilityOptions(),
    opamp: OpampOptions = OpampOptions(),
    search: SearchOptions = SearchOptions(),
    hardware: HardwareOptions = HardwareOptions(),
    extra: dict | None = None,
    eq38_start: dict | None = None,
    accept=None,
    modal_source=None,
    variants=(),
    modal_check=None,
    **host_kwargs,
) -> DesignReport:
    """Build, evaluate and rank stable shunt designs for ``patch`` on ``plate``.

    Parameters
    ----------
    plate : Plate
    patch : piezo.Patch (or footprint with ``Cp=``, ``gamma=`` in ``host_kwargs``)
    f_band : (f_lo, f_hi), Hz
        Default ``(f(MOF=2), 3000)``.
    n_patches : int
        N of Eq. (6) (the benchmark has six identical patches).
    stability : StabilityOptions
        What the design must survive: the relative ``drift`` of ``Cp``, the op-amps' ``gbw_spread`` and the
        ``drift_margin`` every as-built check must cover beyond ``drift`` (the NC + R designs keep
        ``max(NC_MARGIN, drift_margin + 0.001)`` from their bounds).
    opamp : OpampOptions
        Single-pole op-amp (``A0``, ``GBW`` in Hz) of the as-built checks and of the "eq38-robust" search;
        its GBW is spread by ``stability.gbw_spread`` either way.
    search : SearchOptions
        Which candidates to build and how (damping requirement, verdict cut-off, iteration limits, drift
        continuation, seed, clearance steps).
    hardware : HardwareOptions
        The leakage range every check runs over and the DC path (``dc_resistance``) given to the shunts
        whose net DC capacitance is negative (series NC + R, Eq. 38).
    extra : dict, optional
        Further named one-ports to evaluate (e.g. a user's design).
    eq38_start : dict, optional
        Start values for the constrained Eq. (38) design (default: the unconstrained fit, if fitted).
    accept : callable, optional
        ``accept(shunt) -> bool``, an extra verdict on each "eq38-robust" design (e.g.
        :func:`modal_as_built_check` with all patches); None accepts the first.
    modal_source : PlateSourceMatrix, optional
        All patches on the modal plate, each to carry the design: the "eq38-robust" search keeps its clearance
        there too (:func:`robust_design`).
    variants : sequence of (str, dict, PlateSourceMatrix or None)
        Other electromechanical models of the patch a recommendable design must also hold on: name, the
        patch's ``Cp`` (F), ``gamma`` (N/V) and ``stiffness`` (N/m) under it (keywords of :func:`host_model`),
        and the modal source matrix of all patches under it (or None). Every candidate's as-built check runs on
        each; the "eq38-robust" search keeps its clearance on each.
    modal_check : callable, optional
        ``modal_check(shunt) -> bool``, the exact modal-plate verdict the "eq38-robust" search uses (see
        :func:`robust_design`), e.g. the memoised check behind ``accept``.
    **host_kwargs
        Passed to :func:`host_model` (e.g. ``n_points``).

    Returns
    -------
    DesignReport
        The recommended design is the best :attr:`Candidate.recommendable` one (stable with ideal op-amps
        on the coupled plate and as built for every op-amp model over the whole drift interval); within one
        percentage point of the best, the one with the fewest elements.

    Raises
    ------
    ValueError
        On an invalid band or host parameters (:func:`host_model`).
    """
    drift, margin, seed = stability.required_drift, stability.drift_margin, search.seed
    A0, GBW, spread = opamp.A0, opamp.GBW, stability.gbw_spread
    zeta_min, verify_f_cut, include = search.zeta_min, search.verify_f_cut, search.include
    max_nfev, eq38_continuation, clearance_steps = search.max_nfev, search.eq38_continuation, search.clearance_steps
    host = host_model(plate, patch, f_band, n_patches=n_patches, **host_kwargs)
    base = {k: x for k, x in host_kwargs.items() if k not in ("Cp", "gamma", "stiffness")}
    vhosts = [
        (name, host_model(plate, patch, f_band, n_patches=n_patches, **base, **vals), ms) for name, vals, ms in variants
    ]
    kw = {"drift": drift, "zeta_min": zeta_min}
    opamp = {"A0": A0, "GBW": GBW, "spread": spread}
    it = {} if max_nfev is None else {"max_nfev": int(max_nfev)}
    leak, rdc = hardware.leak_values, hardware.dc_resistance
    cands = []

    def add(name, shunt, notes=""):
        cands.append(
            evaluate(
                host,
                shunt,
                name,
                f_cut=verify_f_cut,
                notes=notes,
                as_built={**opamp, "margin": margin},
                leak=leak,
                variants=[(n, h) for n, h, _ in vhosts],
                **kw,
            )
        )

    start = eq38_start
    if start is None and "eq38-constrained" in include:  # a caller without the job's own fit
        from shuntcircuit.circuits.fitting import default_cn, fit_eq38

        step = max(1, host.f.size // 200)
        start = dict(fit_eq38(host.f[::step], host.Z_target[::step], default_cn(host.Cp)).values)
    builders = {
        "parallel-nc": ("parallel NC + R", parallel_nc_design, "Behrens et al. 2003 family; bound: blocked Cp"),
        "series-nc": (
            "series NC + R",
            series_nc_design,
            f"bound: bonded low-frequency capacitance; DC path: net -{rdc:.3g} ohm across the patch",
        ),
    }
    for key, (name, fn, notes) in builders.items():
        if key in include:
            try:
                nc = {"nc_margin": max(NC_MARGIN, margin + 0.001)}
                if key == "parallel-nc":
                    nc["cp_floor"] = min([host.Cp] + [h.Cp for _, h, _ in vhosts])
                if key == "series-nc":
                    nc["dc_resistance"] = rdc
                add(name, fn(host, **kw, **nc), notes)
            except RuntimeError as exc:
                cands.append(_failed(host, name, str(exc)))
    if "eq38-constrained" in include:
        try:
            add(
                "eq38 constrained",
                eq38_constrained_design(host, start, **kw, **it, continuation=eq38_continuation, dc_resistance=rdc),
                f"all five values free, poles constrained; DC path Rn = -{rdc:.3g} ohm",
            )
        except RuntimeError as exc:
            cands.append(_failed(host, "eq38 constrained", str(exc)))
    if "eq38-robust" in include:
        name = "eq38 robust as built"
        why, done, unchecked = "no clearance tried", False, None
        for step in clearance_steps:
            clr = margin + float(step)
            try:
                sh = robust_design(
                    host,
                    drift=drift,
                    margin=margin,
                    seed=seed,
                    clearance=clr,
                    modal_source=modal_source,
                    dc_resistance=rdc,
                    leak=leak,
                    variants=[(n, h, ms if modal_source is not None else None) for n, h, ms in vhosts],
                    modal_check=modal_check,
                    **opamp,
                )
            except RuntimeError as exc:  # a wider clearance cannot do better
                why = str(exc)
                break
            except FloatingPointError as exc:  # a NaN in a verification: the search could not check its points
                unchecked = (None, clr, f"the search could not verify its designs: {exc}")
                break
            try:
                ok = accept is None or accept(sh)
            except FloatingPointError as exc:  # the caller's check met a NaN: not a refusal; try a wider one
                if unchecked is None:
                    unchecked = (sh, clr, f"the caller's check failed on a NaN: {exc}")
                continue
            if ok:
                done = True
                add(
                    name,
                    sh,
                    f"designed as built: stable for ideal and single-pole op-amps (A0 {A0:g}, GBW {GBW:g} Hz "
                    f"x/ {spread:g}) over Cp +/-{drift:.0%} (exact drift range, infinite plate, clearance "
                    f"{clr:g}), DC path Rn = -{rdc:.3g} ohm, leak {_leak_range_text(leak)}"
                    + ("" if accept is None else "; accepted by the caller's check")
                    + ("" if unchecked is None else f"; clearance {unchecked[1]:g} not checked: {unchecked[2]}"),
                )
                break
            why = f"the caller's check refused the designs up to clearance {clr:g}"
        if not done and unchecked is not None:
            # reported as "not checked" (and never recommended), with the design when there is one: an error in
            # a check is not a reason to drop the candidate from the report
            sh, clr, reason = unchecked
            if sh is None:
                cands.append(_failed(host, name, reason, kind="not checked"))
            else:
                c = evaluate(
                    host,
                    sh,
                    name,
                    f_cut=verify_f_cut,
                    notes=f"designed as built (clearance {clr:g}); not checked: {reason}",
                    as_built={**opamp, "margin": margin},
                    leak=leak,
                    variants=[(n, h) for n, h, _ in vhosts],
                    **kw,
                )
                cands.append(replace(c, not_checked="; ".join(x for x in (c.not_checked, reason) if x)))
        elif not done:
            cands.append(_failed(host, name, why))
    for name, shunt in (extra or {}).items():
        add(name, shunt, "user design")
    ok = [c for c in cands if c.recommendable and c.shunt is not None]
    rec = None
    if ok:
        top = max(c.fraction for c in ok)
        # within one percentage point of the best, the circuit with the fewest elements wins
        near = [c for c in ok if c.fraction >= top - 0.01]
        rec = min(near, key=lambda c: (len(c.shunt.elements()), -c.fraction))
    return DesignReport(
        candidates=tuple(cands), recommended=rec, host=host, variant_hosts=tuple((n, h) for n, h, _ in vhosts)
    )


def _num(x: float, fmt: str) -> str:
    """``x`` formatted, or "--" right-aligned in the same width when it is NaN (never "nan" in a report)."""
    width = int(fmt.split(".")[0])
    return f"{'--':>{width}}" if math.isnan(x) else f"{x:{fmt}}"


def _failed(host, name, why, kind: str = "not built") -> Candidate:
    """A candidate that has no design (``kind`` "not built": its search found none) or whose search could not
    check its designs (``kind`` "not checked"): reported with the reason, never recommended. Its figures of merit
    are undefined (NaN in the fields, "--" in :meth:`DesignReport.summary`)."""
    return Candidate(
        name=name,
        shunt=None,
        stable=False,
        min_damping_ratio=-math.inf,
        max_re=math.inf,
        fit_error=math.nan,
        efficiency=math.nan,
        ratio_db=math.nan,
        eq6_db=host.eq6_db,
        notes=f"{kind}: {why}",
        not_checked=why if kind == "not checked" else "",
    )
