"""One patch on its plate as a shunt design sees it (:class:`HostModel`): the Norton source, the Eq. (22)
target, the Eq. (6) bound, the efficiency and band-averaged energy reduction of a shunt, the coupled-plate
stability margin and the one-patch as-built check. SI units (F, ohm, H, Hz, 1/s). See ``docs/stable_designs.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.topologies import NO_LEAK, with_leak
from shuntcircuit.config import OpampOptions, SearchOptions, StabilityOptions
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.mechanics.plate import Plate, footprint
from shuntcircuit.stability import coupled
from shuntcircuit.stability.as_built import AsBuiltCheck, _leak_text, _realised, check_over, opamp_models
from shuntcircuit.transducer.piezo import Electromechanics, patch_parameters
from shuntcircuit.transducer.target import absorbed_power_efficiency

#: required absolute decay rate (1/s) of every closed-loop pole (lowest plate mode: ~0.8 1/s)
DEFAULT_MARGIN = 0.1


#: cut-off (Hz) of the cheap coupled model used inside the optimisers (plus residual modes)
PROXY_FCUT = 100.0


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


def required_damping(host: HostModel, zeta_min: float = SearchOptions.zeta_min) -> tuple[float, float]:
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
    drift: float = StabilityOptions.drift,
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
        ``min_damping_ratio``, ``max_re`` (1/s), ``f_max_re`` (Hz, the frequency of the pole of largest real part;
        absent when no scenario has poles), ``scenarios`` (per ``(Cp scale, leak)``: these values, or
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
    model = host.loop_model(f_cut) if patches is None else _patches_model(host, pats, f_cut)
    for r_leak in leak:
        for key, fig in _leak_scenarios(host, model, shunt, len(pats), drift, r_leak, len(leak) == 1):
            out["scenarios"][key] = fig
            if "error" in fig:  # no state-space form: not a usable design
                worst_z, worst_re = -math.inf, math.inf
            else:
                if fig["max_re"] > worst_re:
                    out["f_max_re"] = fig["f_max_re"]
                worst_z, worst_re = min(worst_z, fig["min_damping_ratio"]), max(worst_re, fig["max_re"])
    out["min_damping_ratio"] = worst_z
    out["max_re"] = worst_re
    return out


def _patches_model(host: HostModel, patches: list, f_cut: float) -> coupled.LoopModel:
    """The coupled plate with ``patches`` (each with the host's patch values), modes up to ``f_cut``."""
    return coupled.LoopModel(
        host.plate,
        [footprint(p) for p in patches],
        host.Cp,
        host.gamma,
        stiffness=host.K,
        f_cut=_model_f_cut(host.plate, f_cut),
    )


def _leak_scenarios(host: HostModel, model, shunt: OnePort, n: int, drift: float, r_leak: float, one_leak: bool):
    """``(key, figures)`` at ``Cp (1 - drift)``, ``Cp``, ``Cp (1 + drift)`` with ``r_leak`` across each of the
    ``n`` patches: ``{"min_damping_ratio", "max_re"}`` or ``{"error"}``; the key is the scale (with
    ``one_leak``) or ``(scale, r_leak)``. Raises FloatingPointError on a pole that is not finite."""
    num, den = with_leak(shunt, r_leak).admittance_polynomials()
    try:
        realised, why = model.realise([(num, den)] * n), None  # once for the three scenarios
    except ValueError as exc:  # e.g. improper beyond a capacitor: no state-space form in any scenario
        realised, why = None, exc
    for scale in (1.0 - drift, 1.0, 1.0 + drift):
        key = scale if one_leak else (scale, r_leak)
        try:
            if why is not None:
                raise why
            P = model.poles(realised, Cp=host.Cp * scale)
        except ValueError as exc:  # e.g. Cp + C_inf = 0: no state-space form, not a usable design
            yield key, {"error": str(exc)}
            continue
        if not np.all(np.isfinite(P)):
            raise FloatingPointError(
                f"stability_margin: a closed-loop pole of the coupled plate is not finite at Cp x {scale:g}, "
                f"{_leak_text(r_leak)} ({int(np.sum(~np.isfinite(P)))} of {P.size}): a NaN cannot enter a verdict"
            )
        yield key, _pole_figures(P)


def _pole_figures(P: np.ndarray) -> dict:
    """The worst damping ratio ``-Re(s)/|s|`` and the largest real part (1/s) of the poles ``P``."""
    # a pole at s = 0 (a conserved charge) is marginal: damping ratio 0 (not 0 / 0), real part 0
    scale_s = float(np.max(np.abs(P)))
    Q = np.where(np.abs(P) <= 1e-9 * scale_s, 0.0, P)
    aq = np.abs(Q)
    z = float(np.min(np.divide(-Q.real, aq, out=np.zeros(Q.size), where=aq > 0)))
    k = int(np.argmax(Q.real))
    return {"min_damping_ratio": z, "max_re": float(Q.real[k]), "f_max_re": float(abs(Q.imag[k])) / (2.0 * math.pi)}


#: the NC + R designs keep this much more than ``drift`` from their bounds (more than the default drift margin: the
#: plate's share moves the high-frequency limit by ~2e-4)
NC_MARGIN = 0.003


def as_built_check(
    host: HostModel,
    shunt: OnePort,
    *,
    drift: float = StabilityOptions.drift,
    margin: float = StabilityOptions.drift_margin,
    A0: float = OpampOptions.A0,
    GBW: float = OpampOptions.GBW,
    spread: float = StabilityOptions.gbw_spread,
    leak=NO_LEAK,
    drift_model: str = "cb",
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
    drift_model : {"cb", "whole", "both"}
        How the patch drifts (:func:`~shuntcircuit.stability.nyquist.nyquist_check`): its blocked capacitance
        alone (default), the whole patch, or both.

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
        lambda built, r: nyquist_check(src, with_leak(built, r), 1e9, Cp=host.Cp, drift_model=drift_model),
        drift=drift,
        margin=margin,
        fraction=_ratio_db(host, efficiency(host, nominal)) / host.eq6_db,
    )
