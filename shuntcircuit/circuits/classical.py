"""Classical single-mode shunts: the optimal resistive and series R-L shunts of one identified mode.

The mode is the one of the model-free modal fit (:mod:`shuntcircuit.measurement.identify`)::

    Y(s) = s C (1 + k2 w^2 / (s^2 + 2 zeta w s + w^2)),    s = j w_, SI units (F, Hz, rad/s)

so ``w`` is the short-circuit natural frequency, ``w_oc = w sqrt(1 + k2)`` the open-circuit one (the zero of
``Y``) and ``k2 = (w_oc^2 - w^2) / w^2`` the effective coupling factor squared of Hagood and von Flotow (1991)
and of Thomas, Ducarne and Deue (2012). ``C`` is the capacitance seen across the mode: ``C_inf`` for a single
mode, with the other modes' contributions at ``w`` added by :func:`mode_capacitance`.

Both optima are the *maximum-damping* (pole-placement) criterion for the undamped mode, exact for the
single-mode model (docs/classical.md derives them and checks them against the closed loop's poles):

* resistive, ``Y_sh = 1 / R``: ``R C w = (1 + k2)^(-3/4)``; the mode's poles then have the damping ratio
  ``zeta_add = (sqrt(1 + k2) - 1) / 2`` (about ``k2 / 4``) at ``|s| = sqrt(w w_oc)``;
* series R-L, ``Z_sh = R + s L``: ``1 / (L C) = w_e^2 = w_oc^4 / w^2`` (``w_e = w (1 + k2)``, about ``w_oc``)
  and ``R C w_oc = 2 k / (1 + k2)``; both pole pairs then coincide at ``|s| = w_oc`` with the damping ratio
  ``zeta_add = k / 2`` (``k = sqrt(k2)``).

``zeta_add`` is the damping ratio of the closed loop with an undamped mode; the mode's own ``zeta`` adds to it
to first order. Dielectric loss (``tan_delta``) is left out.

Beside it, the *equal-peak* series R-L (:func:`resonant_equal_peak`): the fixed-point method of Den Hartog
applied to the shunted mode as in Thomas, Ducarne and Deue (2012), derived in docs/classical.md. The mode's
displacement under a force, ``H = x K_sc / F``, passes through two points whatever ``R`` is; ``1 / (L C) =
w_oc^2`` puts them at equal height ``sqrt(2 / (k2 (1 + k2)))``, and ``R C w = sqrt(3 k2 / ((1 + k2)(2 + k2)))``
(the mean of the two resistances that make each point a maximum; about ``R C w_oc = sqrt(3/2) k``) puts the
two peaks there, equal to within ``~3e-4`` relative for ``k2 <= 0.1``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.gic import GIC
from shuntcircuit.circuits.oneport import L as Inductor
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.oneport import R as Resistor

__all__ = [
    "CONVENTION",
    "SYNTHETIC_INDUCTOR_ABOVE",
    "ClassicalShunt",
    "resistive_optimum",
    "resonant_optimum",
    "resonant_equal_peak",
    "CRITERIA",
    "mode_capacitance",
    "mode_shunts",
    "classical_shunts",
]

#: the convention every result states (also written into identified.json)
CONVENTION = (
    "mode Y = s C (1 + k2 w^2 / (s^2 + 2 zeta w s + w^2)), w the short-circuit and w_oc = w sqrt(1 + k2) the "
    "open-circuit frequency, k2 = (w_oc^2 - w^2) / w^2; C = C_inf plus the other modes' contributions at w; "
    "criterion: maximum damping (pole placement) of the undamped mode, exact in this model; resistive "
    "R C w = (1 + k2)^(-3/4), zeta_add = (sqrt(1 + k2) - 1) / 2; series R-L 1 / (L C) = w^2 (1 + k2)^2, "
    "R C w_oc = 2 k / (1 + k2), zeta_add = k / 2; zeta_add is the closed loop's damping ratio with the mode's "
    "own damping and dielectric loss left out; beside it the equal-peak series R-L (fixed points): "
    "1 / (L C) = w_oc^2, R C w = sqrt(3 k2 / ((1 + k2) (2 + k2))), peak_amplification = max |x K_sc / F| = "
    "sqrt(2 / (k2 (1 + k2))) and zeta_add = 1 / (2 peak_amplification), an equivalent ratio (docs/classical.md)"
)
#: the series R-L's tuning criteria: name -> the text each result states
CRITERIA = {
    "maximum_damping": "maximum damping (pole placement)",
    "equal_peak": "equal peak (fixed points, Den Hartog; Thomas, Ducarne and Deue 2012)",
}
#: inductance (H) above which a wound inductor is impractical and a grounded synthetic inductor is proposed
SYNTHETIC_INDUCTOR_ABOVE = 10.0


def _arrays(f_Hz, k2, capacitance):
    f = v.frequency(f_Hz, "f_Hz")
    k2 = np.asarray(k2, dtype=float)
    C = np.asarray(capacitance, dtype=float)
    if not np.all(np.isfinite(k2) & (k2 > 0)):
        raise ValueError(f"k2 must be finite and > 0 (the mode's coupling, 1); got {k2}")
    if not np.all(np.isfinite(C) & (C > 0)):
        raise ValueError(f"capacitance must be finite and > 0 (F); got {C}")
    return np.broadcast_arrays(2.0 * np.pi * f, k2, C)


def resistive_optimum(f_Hz, k2, capacitance) -> tuple[np.ndarray, np.ndarray]:
    """The maximum-damping resistive shunt of a mode: ``(R, zeta_add)``.

    Parameters
    ----------
    f_Hz : array_like
        Short-circuit natural frequency of the mode, Hz (> 0).
    k2 : array_like
        Effective coupling squared ``(w_oc^2 - w^2) / w^2`` (> 0).
    capacitance : array_like
        Capacitance across the mode, F (> 0).

    Returns
    -------
    R : ndarray
        ``(1 + k2)^(-3/4) / (C w)``, ohm.
    zeta_add : ndarray
        ``(sqrt(1 + k2) - 1) / 2``, the damping ratio of the undamped mode's shunted poles.
    """
    w, k2, C = _arrays(f_Hz, k2, capacitance)
    return (1.0 + k2) ** -0.75 / (C * w), (np.sqrt(1.0 + k2) - 1.0) / 2.0


def resonant_optimum(f_Hz, k2, capacitance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The maximum-damping series R-L shunt of a mode: ``(R, L, zeta_add)``.

    Parameters
    ----------
    f_Hz, k2, capacitance : array_like
        As :func:`resistive_optimum`.

    Returns
    -------
    R : ndarray
        ``2 k / ((1 + k2) C w_oc)``, ohm.
    L : ndarray
        ``1 / (C w^2 (1 + k2)^2)``, H (the electrical frequency ``w (1 + k2) = w_oc^2 / w``).
    zeta_add : ndarray
        ``k / 2``, the damping ratio of both coalesced pole pairs of the undamped mode.
    """
    w, k2, C = _arrays(f_Hz, k2, capacitance)
    k = np.sqrt(k2)
    w_oc = w * np.sqrt(1.0 + k2)
    return 2.0 * k / ((1.0 + k2) * C * w_oc), 1.0 / (C * w**2 * (1.0 + k2) ** 2), k / 2.0


def resonant_equal_peak(f_Hz, k2, capacitance) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The equal-peak (fixed-point) series R-L shunt of a mode: ``(R, L, peak)``.

    Parameters
    ----------
    f_Hz, k2, capacitance : array_like
        As :func:`resistive_optimum`.

    Returns
    -------
    R : ndarray
        ``sqrt(3 k2 / ((1 + k2)(2 + k2))) / (C w)``, ohm.
    L : ndarray
        ``1 / (C w^2 (1 + k2))``, H (the electrical frequency is the open-circuit one, ``w_oc``).
    peak : ndarray
        ``sqrt(2 / (k2 (1 + k2)))``: the height of the two fixed points of the undamped mode's
        force-to-displacement response ``x K_sc / F`` (``K_sc`` the short-circuit modal stiffness), which the
        two peaks reach to within about ``0.14 k2`` relative (docs/classical.md).
    """
    w, k2, C = _arrays(f_Hz, k2, capacitance)
    r = np.sqrt(3.0 * k2 / ((1.0 + k2) * (2.0 + k2)))
    return r / (C * w), 1.0 / (C * w**2 * (1.0 + k2)), np.sqrt(2.0 / (k2 * (1.0 + k2)))


def mode_capacitance(C_inf: float, modes, i: int) -> tuple[float, float]:
    """Capacitance and effective coupling of mode ``i`` with the other modes folded in at its frequency.

    Near ``w_i`` each other undamped mode ``j`` adds ``C_inf k2_j w_j^2 / (w_j^2 - w_i^2)`` to the
    capacitance (its quasi-static share ``C_inf k2_j`` for modes above, a negative share for modes below), so
    mode ``i`` is ``s C_i (1 + k2_eff w_i^2 / (s^2 + ...))`` with ``k2_eff = C_inf k2_i / C_i``.

    Parameters
    ----------
    C_inf : float
        Capacitance above all modes, F (> 0).
    modes : sequence of (f_Hz, zeta, k2) or of objects with ``f_Hz``, ``zeta``, ``k2``
        All the identified modes.
    i : int
        The mode shunted.

    Returns
    -------
    C_i : float
        F.
    k2_eff : float

    Raises
    ------
    ValueError
        Two modes share a frequency, or the folded capacitance is not positive.
    """
    C_inf = v.positive("C_inf", C_inf, "F")
    fs = [float(m.f_Hz if hasattr(m, "f_Hz") else m[0]) for m in modes]
    k2s = [float(m.k2 if hasattr(m, "k2") else m[2]) for m in modes]
    share = 1.0
    for j, (fj, kj) in enumerate(zip(fs, k2s, strict=True)):
        if j == i:
            continue
        if fj == fs[i]:
            raise ValueError(f"modes {i} and {j} share the frequency {fj} Hz; the shunt cannot tell them apart")
        share += kj * fj**2 / (fj**2 - fs[i] ** 2)
    if not share > 0:
        raise ValueError(
            f"mode {i} at {fs[i]:.6g} Hz: the capacitance with the other modes folded in is {C_inf * share:.3g} F "
            "(must be > 0); a single-mode shunt does not describe it"
        )
    return C_inf * share, k2s[i] / share


@dataclass(frozen=True)
class ClassicalShunt:
    """The optimal classical shunt of one mode (:func:`classical_shunts`); SI units.

    Attributes
    ----------
    kind : {"resistive", "series_RL"}
    mode : int
        Index of the mode among the identified modes.
    f_Hz : float
        The mode's short-circuit frequency, Hz.
    k2, capacitance : float
        The effective coupling and capacitance it was tuned for (:func:`mode_capacitance`), 1 and F.
    R : float
        Resistance, ohm.
    L : float
        Inductance, H (0 for the resistive shunt).
    zeta_add : float
        Predicted added damping ratio (:data:`CONVENTION`).
    f_electrical_Hz : float
        ``1 / (2 pi sqrt(L C))`` (0 for the resistive shunt), Hz.
    synthetic_inductor : bool
        ``L`` above :data:`SYNTHETIC_INDUCTOR_ABOVE`: build it as a grounded synthetic inductor (GIC).
    criterion : str
        A text of :data:`CRITERIA`.
    peak_amplification : float or None
        For the equal-peak tuning: the fixed points' height of ``x K_sc / F`` (:func:`resonant_equal_peak`);
        None for the maximum-damping tunings. ``zeta_add`` is then the equivalent damping ratio
        ``1 / (2 peak)``, the one a short-circuit mode alone would need for that peak (not a pole's damping).
    """

    kind: str
    mode: int
    f_Hz: float
    k2: float
    capacitance: float
    R: float
    L: float
    zeta_add: float
    f_electrical_Hz: float
    synthetic_inductor: bool
    criterion: str = CRITERIA["maximum_damping"]
    peak_amplification: float | None = None

    def __post_init__(self):
        if self.kind not in ("resistive", "series_RL"):
            raise ValueError(f"kind must be 'resistive' or 'series_RL'; got {self.kind!r}")
        if self.criterion not in CRITERIA.values():
            raise ValueError(f"criterion must be one of {list(CRITERIA.values())}; got {self.criterion!r}")
        v.positive("R", self.R, "ohm")
        v.nonnegative("L", self.L, "H")

    def oneport(self, synthetic: bool | None = None, gic_resistor: float = 10e3) -> OnePort:
        """The shunt as a one-port: ``R``, ``R + L`` or, for a synthetic inductor, ``R + GIC(L)``.

        Parameters
        ----------
        synthetic : bool or None
            Use the grounded GIC for ``L``; None: :attr:`synthetic_inductor`.
        gic_resistor : float
            The GIC's four equal resistors, ohm (its capacitor is ``L / R^2``).

        Returns
        -------
        OnePort
            Terminal b is ground (the GIC is last in the series chain).
        """
        if self.kind == "resistive":
            return Resistor(self.R)
        synthetic = self.synthetic_inductor if synthetic is None else bool(synthetic)
        return Resistor(self.R) + (GIC(self.L, gic_resistor) if synthetic else Inductor(self.L))

    def as_dict(self) -> dict:
        """JSON-ready fields (SI)."""
        return {
            "kind": self.kind,
            "mode": self.mode,
            "f_Hz": self.f_Hz,
            "k2_effective": self.k2,
            "capacitance_F": self.capacitance,
            "R_ohm": self.R,
            "L_H": self.L,
            "zeta_added": self.zeta_add,
            "f_electrical_Hz": self.f_electrical_Hz,
            "synthetic_inductor": self.synthetic_inductor,
            "criterion": self.criterion,
            "peak_amplification": self.peak_amplification,
        }


def mode_shunts(
    C_inf: float, modes, i: int, criterion: str = "maximum_damping"
) -> tuple[ClassicalShunt, ClassicalShunt]:
    """The optimal resistive and series R-L shunt of mode ``i`` of ``modes``: ``(resistive, series_RL)``.

    Parameters
    ----------
    C_inf : float
        Capacitance above the modes, F (> 0).
    modes : sequence of (f_Hz, zeta, k2) or of :class:`~shuntcircuit.measurement.identify.Mode`
        All the identified modes (the others are folded into the capacitance, :func:`mode_capacitance`).
    i : int
        The mode shunted (its ``k2 > 0``).
    criterion : {"maximum_damping", "equal_peak"}
        The series R-L's tuning (:data:`CRITERIA`): :func:`resonant_optimum` or :func:`resonant_equal_peak`;
        the resistive shunt is always :func:`resistive_optimum`.

    Returns
    -------
    (ClassicalShunt, ClassicalShunt)
        Conventions in :data:`CONVENTION`.

    Raises
    ------
    ValueError
        As :func:`mode_capacitance`, the mode's ``k2`` not > 0, or an unknown ``criterion``.
    """
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {sorted(CRITERIA)}; got {criterion!r}")
    modes = list(modes)
    m = modes[i]
    f = float(m.f_Hz if hasattr(m, "f_Hz") else m[0])
    C_i, k2 = mode_capacitance(C_inf, modes, i)
    if not k2 > 0:
        raise ValueError(f"mode {i} at {f:.6g} Hz: k2 must be > 0 for a shunt to couple to it; got {k2:.3g}")
    R_r, z_r = (float(a) for a in resistive_optimum(f, k2, C_i))
    peak = None
    if criterion == "equal_peak":
        R_l, L_l, peak = (float(a) for a in resonant_equal_peak(f, k2, C_i))
        z_l = 1.0 / (2.0 * peak)
    else:
        R_l, L_l, z_l = (float(a) for a in resonant_optimum(f, k2, C_i))
    common = {"mode": i, "f_Hz": f, "k2": k2, "capacitance": C_i}
    res = ClassicalShunt(
        "resistive", R=R_r, L=0.0, zeta_add=z_r, f_electrical_Hz=0.0, synthetic_inductor=False, **common
    )
    f_e = 1.0 / (2.0 * math.pi * math.sqrt(L_l * C_i))
    synthetic = L_l > SYNTHETIC_INDUCTOR_ABOVE
    rl = ClassicalShunt(
        "series_RL",
        R=R_l,
        L=L_l,
        zeta_add=z_l,
        f_electrical_Hz=f_e,
        synthetic_inductor=synthetic,
        criterion=CRITERIA[criterion],
        peak_amplification=peak,
        **common,
    )
    return res, rl


def classical_shunts(
    C_inf: float, modes, criterion: str = "maximum_damping"
) -> list[tuple[ClassicalShunt, ClassicalShunt]]:
    """:func:`mode_shunts` of every mode: per mode ``(resistive, series_RL)``.

    Parameters
    ----------
    C_inf : float
        Capacitance above the modes, F (> 0).
    modes : sequence of (f_Hz, zeta, k2) or of :class:`~shuntcircuit.measurement.identify.Mode`
        The identified modes.
    criterion : {"maximum_damping", "equal_peak"}
        The series R-L's tuning (:func:`mode_shunts`).

    Returns
    -------
    list of (ClassicalShunt, ClassicalShunt)

    Raises
    ------
    ValueError
        As :func:`mode_shunts`, for any mode.
    """
    modes = list(modes)
    return [mode_shunts(C_inf, modes, i, criterion) for i in range(len(modes))]
