"""Least-squares fits of a parametrised one-port to a target impedance (the paper's Section 4.2).

The general tool is :func:`fit_oneport`: it fits the free parameters of any :class:`OnePortModel`
(a function from named element values to a :class:`~shuntcircuit.circuits.OnePort`, plus an optional fast
numpy impedance and analytic Jacobian) to a complex target ``Z_target(f)``. :func:`fit_eq38` is a thin
wrapper for the paper's Eq. (38) circuit ``Cn | ((Ro | Lo1) + Co + Lo2)`` with ``Cn`` fixed.

Method (derivation and choices in ``docs/fitting.md``):

* residuals are relative and split into real and imaginary parts,
  ``r = [Re, Im]((Z_fit - Z_t) / |Z_t|)`` (times ``sqrt(weight)`` if weights are given), so that every
  frequency counts by its relative error whatever the magnitude of ``Z_t``;
* each fitted parameter is ``p = sign * exp(theta)``: the optimiser works on ``theta = ln|p|`` (scaling:
  a henry and a nanofarad move alike) with the sign fixed during one local fit;
* a sign is either constrained by the user or *free*; a free sign is explored by the multistart, which
  starts every initial guess with both signs of each free parameter;
* :func:`scipy.optimize.least_squares` (trust-region reflective, the open counterpart of MATLAB's
  ``lsqnonlin``) from every start; the lowest cost wins (among equal costs, the fewest negative values);
* parameters the target does not determine (e.g. ``Lo1 -> inf``) are reported, and optionally ``tidy``-ed
  back to moderate values within a misfit tolerance; every result also reports the power-matching
  efficiency against the source ``conj(Z_t)``.

SI units throughout: Hz, ohm, H, F.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
from scipy.optimize import least_squares

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.circuits.topologies import PAPER_TABLE1, eq38

__all__ = [
    "OnePortModel",
    "FitProblem",
    "FitResult",
    "StartOutcome",
    "EQ38",
    "EQ38_NAMES",
    "PAPER_TABLE1",
    "PAPER_TABLE1_P1",
    "PAPER_SIGNS",
    "default_cn",
    "eq38_initial_guesses",
    "fit_oneport",
    "fit_eq38",
    "relative_error",
    "match_efficiency",
]

# Table 1 lives in circuits.topologies (one copy); re-exported here, with its P1 row as the paper's fit start
PAPER_TABLE1_P1: Mapping[str, float] = PAPER_TABLE1["P1"]

# the signs of the paper's Table 1 (all six patches)
PAPER_SIGNS: Mapping[str, int] = MappingProxyType({"Ro": 1, "Lo1": 1, "Co": -1, "Lo2": -1})

_R_CAP = 1e8  # cap on one relative residual
# every fitted |value| is kept in [1e-30, 1e30] (SI): no real element lies outside, and exp() cannot overflow
_LOG_MIN, _LOG_MAX = math.log(1e-30), math.log(1e30)


# ----------------------------------------------------------------------------------------------------------
# models
# ----------------------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class OnePortModel:
    """A one-port whose element values are named parameters.

    Parameters
    ----------
    names : tuple of str
        Parameter names, in the order used by ``impedance_s`` and ``jacobian_s``.
    build : callable
        ``build(values: Mapping[str, float]) -> OnePort``: the circuit for given values (SI).
    units : mapping, optional
        Unit of each parameter (``"ohm"``, ``"H"``, ``"F"``), for messages and docs.
    impedance_s : callable, optional
        ``impedance_s(p, s) -> complex ndarray``: fast numpy impedance for the parameter vector ``p``
        (ordered as ``names``) at complex frequencies ``s`` (rad/s). Default: ``build(p).impedance_s(s)``.
    jacobian_s : callable, optional
        ``jacobian_s(p, s) -> complex ndarray (len(names), len(s))``: ``dZ/dp_k``. Default: finite
        differences (by :func:`scipy.optimize.least_squares`).
    guess : callable, optional
        ``guess(f, Z_target, fixed) -> list of dict``: physically reasoned initial values (signed) of the
        parameters not in ``fixed``. Used by :func:`fit_oneport` when no ``starts`` are given.

    Raises
    ------
    TypeError
        ``build`` is not callable.
    ValueError
        ``names`` is empty, has duplicates or non-strings.
    """

    names: tuple[str, ...]
    build: Callable[[Mapping[str, float]], OnePort]
    units: Mapping[str, str] = field(default_factory=dict)
    impedance_s: Callable | None = None
    jacobian_s: Callable | None = None
    guess: Callable | None = None

    def __post_init__(self):
        names = tuple(self.names)
        if not names or len(set(names)) != len(names) or not all(isinstance(n, str) for n in names):
            raise ValueError(f"names must be a non-empty tuple of distinct strings; got {self.names!r}")
        object.__setattr__(self, "names", names)
        if not callable(self.build):
            raise TypeError(f"build must be callable; got {self.build!r}")
        object.__setattr__(self, "units", MappingProxyType(dict(self.units)))

    def z(self, p: np.ndarray, s: np.ndarray) -> np.ndarray:
        """Impedance for parameter vector ``p`` at complex frequencies ``s``.

        Parameters
        ----------
        p : ndarray
            Parameter values (SI), ordered as ``names``.
        s : ndarray of complex
            Laplace variable, rad/s.

        Returns
        -------
        ndarray of complex
            Impedance, ohm, shape of ``s``.
        """
        if self.impedance_s is not None:
            return self.impedance_s(p, s)
        return np.asarray(self.build(dict(zip(self.names, p, strict=True))).impedance_s(s), dtype=complex)


def _eq38_z(p, s):
    Ro, Lo1, Co, Lo2, Cn = p
    zb = s * Ro * Lo1 / (Ro + s * Lo1) + 1.0 / (s * Co) + s * Lo2
    return zb / (1.0 + s * Cn * zb)


def _eq38_jac(p, s):
    Ro, Lo1, Co, Lo2, Cn = p
    den = Ro + s * Lo1
    zb = s * Ro * Lo1 / den + 1.0 / (s * Co) + s * Lo2
    z = zb / (1.0 + s * Cn * zb)
    dz_dzb = (z / zb) ** 2  # d/dzb of zb / (1 + s Cn zb)
    return np.stack(
        [
            dz_dzb * (s * Lo1) ** 2 / den**2,  # Ro
            dz_dzb * s * Ro**2 / den**2,  # Lo1
            dz_dzb * (-1.0 / (s * Co**2)),  # Co
            dz_dzb * s,  # Lo2
            -s * z**2,  # Cn
        ]
    )


EQ38_NAMES: tuple[str, ...] = ("Ro", "Lo1", "Co", "Lo2", "Cn")


def eq38_initial_guesses(f, Z_target, fixed: Mapping[str, float], include_paper_start: bool = True) -> list:
    """Physically reasoned initial values of ``Ro, Lo1, Co, Lo2`` for Eq. (38), from the target itself.

    With ``Cn`` known, the series branch must carry ``Z_b = 1 / (1/Z_target - s Cn)``, and
    ``Z_b = Ro || Lo1 + 1/(s Co) + s Lo2``. Its real part is that of ``Ro || Lo1`` alone,
    ``Re Z_b = Ro w^2 tau^2 / (1 + w^2 tau^2)`` (``tau = Lo1/Ro``), i.e.
    ``1/Re Z_b = 1/Ro + (1/(Ro tau^2)) w^-2``: linear in ``w^-2``. Once ``Ro, Lo1`` are known, what is left
    of ``Im Z_b`` is ``-1/(w Co) + w Lo2``: linear in ``(1/Co, Lo2)``. Starts:

    1. the two linear least-squares fits above (all frequencies);
    2. asymptotes: ``Ro`` from ``Re Z_b`` at the top of the band, ``tau`` from ``Re Z_b`` at the bottom,
       ``Co`` and ``Lo2`` from ``Im`` at the two band edges (low-frequency ``1/(w Co)`` and high-frequency
       slope ``Lo2``);
    3. the paper's Table 1 P1 values (if ``include_paper_start``).

    If ``Cn`` is not in ``fixed`` it is started at 1.02 times the (negative) capacitance the target shows at
    the top of the band (``Im(1/Z_t)/w``).

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (1-D).
    Z_target : array_like of complex
        Target impedance at ``f``, ohm.
    fixed : mapping
        Parameters held fixed (SI); ``Cn`` (F) is used when present.
    include_paper_start : bool
        Append the paper's Table 1 P1 values as a start.

    Returns
    -------
    list of dict
        Starts: signed values (SI: ohm, H, F) keyed by the names of :data:`EQ38_NAMES` not in ``fixed``.
    """
    f = np.asarray(f, dtype=float)
    zt = np.asarray(Z_target, dtype=complex)
    order = np.argsort(f)
    f, zt = f[order], zt[order]
    w = 2.0 * np.pi * f
    s = 1j * w
    if "Cn" in fixed:
        Cn = fixed["Cn"]
    else:  # Cn free: -1.02 times the capacitance the target shows at the top of the band (Y_t ~ -s Cp)
        Cn = 1.02 * float((1.0 / zt[-1]).imag / w[-1])
        Cn = Cn if Cn != 0 else -1e-9
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        zb = 1.0 / (1.0 / zt - s * Cn)
    ok = np.isfinite(zb)
    w, zb = w[ok], zb[ok]
    guesses = []
    if w.size >= 2:
        scale = float(np.median(np.abs(zb)))
        for ro, lo1 in (_ro_lo1_linear(w, zb.real, scale), _ro_lo1_edges(w, zb.real, scale)):
            co, lo2 = _co_lo2(w, zb, ro, lo1)
            guesses.append({"Ro": ro, "Lo1": lo1, "Co": co, "Lo2": lo2})
        co, lo2 = _co_lo2_edges(w, zb, *_ro_lo1_edges(w, zb.real, scale))
        guesses.append({**guesses[-1], "Co": co, "Lo2": lo2})
    if include_paper_start:
        guesses.append({k: PAPER_TABLE1_P1[k] for k in ("Ro", "Lo1", "Co", "Lo2")})
    for g in guesses:
        g["Cn"] = Cn
    return [{k: g[k] for k in g if k not in fixed} for g in guesses]


def _ro_lo1_linear(w, re, scale):
    pos = re > 0
    if pos.sum() >= 2:
        A = np.column_stack([np.ones(pos.sum()), w[pos] ** -2])
        # rows scaled by Re make the misfit of 1/Re relative
        wt = re[pos]
        a, b = np.linalg.lstsq(A * wt[:, None], wt / re[pos], rcond=None)[0]
        if a > 0 and b > 0:
            ro = 1.0 / a
            return ro, ro * math.sqrt(a / b)
    return _ro_lo1_edges(w, re, scale)


def _ro_lo1_edges(w, re, scale):
    ro = float(re[-1]) if re[-1] != 0 else scale
    x = re[0] / (ro - re[0]) if ro != re[0] else -1.0
    if x > 0:
        tau = math.sqrt(x) / w[0]
    else:  # Re Z_b flat or falling: put the Ro || Lo1 corner a decade below the band
        tau = 10.0 / w[0]
    return ro, abs(ro) * tau


def _co_lo2(w, zb, ro, lo1):
    s = 1j * w
    rest = (zb - s * ro * lo1 / (ro + s * lo1)).imag
    A = np.column_stack([-1.0 / w, w])
    wt = 1.0 / np.abs(zb)
    S, lo2 = np.linalg.lstsq(A * wt[:, None], rest * wt, rcond=None)[0]
    return _co_from_elastance(S, w, zb), _nonzero_or(lo2, float(np.median(np.abs(zb))) / w[-1] * 1e-3)


def _co_lo2_edges(w, zb, ro, lo1):
    s = 1j * w
    rest = (zb - s * ro * lo1 / (ro + s * lo1)).imag
    A = np.array([[-1.0 / w[0], w[0]], [-1.0 / w[-1], w[-1]]])
    try:
        S, lo2 = np.linalg.solve(A, rest[[0, -1]])
    except np.linalg.LinAlgError:
        return _co_lo2(w, zb, ro, lo1)
    return _co_from_elastance(S, w, zb), _nonzero_or(lo2, float(np.median(np.abs(zb))) / w[-1] * 1e-3)


def _co_from_elastance(S, w, zb):
    # an elastance ~0 means Co is a short in the band: cap it at a capacitor whose reactance is 1e-3 |Z_b|
    s_min = 1e-3 * float(np.median(np.abs(zb))) * w[0]
    if not np.isfinite(S) or abs(S) < s_min:
        S = math.copysign(s_min, S if np.isfinite(S) and S != 0 else -1.0)
    return 1.0 / S


def _nonzero_or(x, small):
    if not np.isfinite(x) or abs(x) < small:
        return math.copysign(small, x if np.isfinite(x) and x != 0 else -1.0)
    return float(x)


EQ38 = OnePortModel(
    names=EQ38_NAMES,
    build=lambda p: eq38(**{k: p[k] for k in EQ38_NAMES}),
    units={"Ro": "ohm", "Lo1": "H", "Co": "F", "Lo2": "H", "Cn": "F"},
    impedance_s=_eq38_z,
    jacobian_s=_eq38_jac,
    guess=eq38_initial_guesses,
)
"""The Eq. (38) circuit as an :class:`OnePortModel`: parameters ``Ro, Lo1, Co, Lo2, Cn`` (ohm, H, F, H, F)."""


# ----------------------------------------------------------------------------------------------------------
# problem and result
# ----------------------------------------------------------------------------------------------------------
def match_efficiency(Z_shunt, Z_target) -> np.ndarray:
    """Fraction of the available power a shunt ``Z_shunt`` absorbs from a source ``Z_s = conj(Z_target)``.

    ``1 - |Z_shunt - Z_target|^2 / |Z_shunt + conj(Z_target)|^2``, which equals
    ``4 Re Z_s Re Z_shunt / |Z_s + Z_shunt|^2``; 1 at the conjugate match.

    Parameters
    ----------
    Z_shunt : complex or array_like
        Shunt impedance, ohm.
    Z_target : complex or array_like
        Target (conjugate-match) impedance, ohm, broadcast against ``Z_shunt``.

    Returns
    -------
    ndarray
        Efficiency (dimensionless, <= 1); NaN where ``Re Z_target <= 0`` (no power available).
    """
    zl = np.asarray(Z_shunt, dtype=complex)
    zt = np.asarray(Z_target, dtype=complex)
    with np.errstate(divide="ignore", invalid="ignore"):
        eff = 1.0 - np.abs(zl - zt) ** 2 / np.abs(zl + np.conj(zt)) ** 2
    return np.where(zt.real > 0, eff, np.nan)


def relative_error(Z_fit, Z_target) -> np.ndarray:
    """Per-frequency relative error ``|Z_fit - Z_target| / |Z_target|``.

    Parameters
    ----------
    Z_fit, Z_target : complex or array_like
        Fitted and target impedances, ohm (broadcast against each other).

    Returns
    -------
    ndarray
        Relative error (dimensionless).
    """
    Z_fit = np.asarray(Z_fit, dtype=complex)
    Z_target = np.asarray(Z_target, dtype=complex)
    return np.abs(Z_fit - Z_target) / np.abs(Z_target)


@dataclass(frozen=True, eq=False)
class FitProblem:
    """A validated fit problem: target, fixed values, which parameters are fitted, weights, extra residuals.

    Build with :meth:`create`. The optimisation variable of one local fit is ``theta = ln|p|`` of the
    fitted parameters (in ``fitted`` order) with a sign vector held fixed; :meth:`residuals` and
    :meth:`jacobian` are what :func:`scipy.optimize.least_squares` sees. A caller can add its own
    residual rows (e.g. a stability penalty) through ``penalty``.

    Attributes
    ----------
    model : OnePortModel
        The parametrised circuit.
    f : ndarray
        Frequencies, Hz (read-only).
    Z_target : ndarray of complex
        Target impedance at ``f``, ohm (read-only).
    fixed : mapping
        Fixed parameter values (SI).
    fitted : tuple of str
        Names of the fitted parameters, in ``model.names`` order.
    weights : ndarray or None
        Per-frequency weights of the squared residuals.
    penalty : callable or None
        Extra residual rows ``penalty(values) -> array``.
    residual : {"abs", "match"}
        Residual normalisation.
    """

    model: OnePortModel
    f: np.ndarray
    Z_target: np.ndarray
    fixed: Mapping[str, float]
    fitted: tuple[str, ...]
    weights: np.ndarray | None = None
    penalty: Callable[[dict], np.ndarray] | None = None
    residual: str = "abs"
    _s: np.ndarray = field(default=None, repr=False)
    _inv_scale: np.ndarray = field(default=None, repr=False)
    _index: np.ndarray = field(default=None, repr=False)

    @classmethod
    def create(
        cls,
        f,
        Z_target,
        model: OnePortModel,
        fixed: Mapping[str, float] | None = None,
        weights=None,
        penalty: Callable[[dict], np.ndarray] | None = None,
        residual: str = "abs",
    ) -> FitProblem:
        """Validate the inputs and build the problem.

        Parameters
        ----------
        f : array_like
            Frequencies, Hz (1-D, > 0, at least as many as fitted parameters).
        Z_target : array_like of complex
            Target impedance at ``f``, ohm (finite, non-zero; ``Re > 0`` for ``residual="match"``).
        model : OnePortModel
            The parametrised circuit.
        fixed : mapping, optional
            Parameters held at given values (SI, non-zero).
        weights : array_like, optional
            Non-negative per-frequency weights (not all zero).
        penalty : callable, optional
            ``penalty(values) -> array`` of extra residual rows.
        residual : {"abs", "match"}
            Residual normalisation, see :func:`fit_oneport`.

        Returns
        -------
        FitProblem

        Raises
        ------
        TypeError
            ``model`` is not an OnePortModel, ``Z_target`` not numeric, or ``penalty`` not callable.
        ValueError
            Invalid frequencies, shapes that differ from ``f``, non-finite or zero targets, an unknown or
            zero fixed parameter, nothing to fit, too few frequencies, an unknown ``residual`` (or
            ``"match"`` with ``Re Z_target <= 0``), or invalid weights.
        """
        if not isinstance(model, OnePortModel):
            raise TypeError(f"model must be an OnePortModel; got {type(model).__name__}")
        f = v.frequency(f)
        if f.ndim != 1:
            raise ValueError(f"f must be a 1-D array of frequencies (Hz); got shape {f.shape}")
        try:
            zt = np.asarray(Z_target, dtype=complex)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"Z_target must be an array of complex impedances (ohm); got {Z_target!r}") from exc
        if zt.shape != f.shape:
            raise ValueError(f"Z_target must have the shape of f {f.shape}; got shape {zt.shape}")
        if not np.all(np.isfinite(zt)):
            i = int(np.flatnonzero(~np.isfinite(zt))[0])
            raise ValueError(f"Z_target must be finite (ohm); got {zt[i]!r} at f={f[i]!r} Hz (index {i})")
        if np.any(zt == 0):
            i = int(np.flatnonzero(zt == 0)[0])
            raise ValueError(f"Z_target must be non-zero for relative residuals; got 0 at f={f[i]!r} Hz (index {i})")
        fixed = dict(fixed or {})
        for k, val in fixed.items():
            if k not in model.names:
                raise ValueError(f"fixed has an unknown parameter {k!r}; valid names are {model.names}")
            fixed[k] = v.nonzero(k, val, model.units.get(k, ""))
        fitted = tuple(n for n in model.names if n not in fixed)
        if not fitted:
            raise ValueError("every parameter is fixed: nothing to fit")
        if f.size < len(fitted):
            raise ValueError(
                f"f must have at least as many frequencies as fitted parameters ({len(fitted)}: "
                f"{', '.join(fitted)}); got {f.size}"
            )
        wts = None
        if residual == "abs":
            inv_scale = 1.0 / np.abs(zt)
        elif residual == "match":
            if np.any(zt.real <= 0):
                i = int(np.flatnonzero(zt.real <= 0)[0])
                raise ValueError(
                    f"residual='match' needs Re(Z_target) > 0 (a conjugate-matching target); "
                    f"got {zt[i]!r} ohm at f={f[i]!r} Hz"
                )
            inv_scale = 0.5 / zt.real
        else:
            raise ValueError(
                f"residual must be 'abs' ((Z - Z_t)/|Z_t|) or 'match' ((Z - Z_t)/(2 Re Z_t)); got {residual!r}"
            )
        if weights is not None:
            wts = np.asarray(weights, dtype=float)
            if wts.shape != f.shape:
                raise ValueError(f"weights must have the shape of f {f.shape}; got shape {wts.shape}")
            if not np.all(np.isfinite(wts)) or np.any(wts < 0) or not np.any(wts > 0):
                raise ValueError("weights must be finite, >= 0 and not all zero")
            inv_scale = inv_scale * np.sqrt(wts)
            wts = v.readonly(wts)
        if penalty is not None and not callable(penalty):
            raise TypeError(f"penalty must be callable or None; got {penalty!r}")
        index = np.array([model.names.index(n) for n in fitted])
        return cls(
            model,
            v.readonly(f),
            v.readonly(zt),
            MappingProxyType(fixed),
            fitted,
            wts,
            penalty,
            residual,
            v.readonly(2j * np.pi * f),
            v.readonly(inv_scale),
            index,
        )

    # --- parameter vectors -----------------------------------------------------------------------
    def full(self, theta, sign) -> np.ndarray:
        """Full parameter vector (``model.names`` order) for log-magnitudes ``theta`` and signs ``sign``.

        Parameters
        ----------
        theta : array_like
            ``ln|p|`` of the fitted parameters (``fitted`` order; p in SI units).
        sign : array_like
            Signs (+1 or -1) of the fitted parameters.

        Returns
        -------
        ndarray
            All parameter values (fixed and fitted), SI.
        """
        p = np.empty(len(self.model.names))
        for i, n in enumerate(self.model.names):
            if n in self.fixed:
                p[i] = self.fixed[n]
        p[self._index] = np.asarray(sign, dtype=float) * np.exp(theta)
        return p

    def values(self, theta, sign) -> dict:
        """Mapping name -> value for ``theta`` and ``sign``.

        Parameters
        ----------
        theta : array_like
            ``ln|p|`` of the fitted parameters (``fitted`` order; p in SI units).
        sign : array_like
            Signs (+1 or -1) of the fitted parameters.

        Returns
        -------
        dict of str to float
            All parameter values (fixed and fitted), SI.
        """
        return dict(zip(self.model.names, self.full(theta, sign).tolist(), strict=True))

    def impedance(self, values: Mapping[str, float]) -> np.ndarray:
        """Model impedance on the problem's frequencies for a full set of values.

        Parameters
        ----------
        values : mapping
            Every parameter of ``model.names`` (SI).

        Returns
        -------
        ndarray of complex
            Impedance, ohm, shape of ``f``.
        """
        p = np.array([values[n] for n in self.model.names], dtype=float)
        return self.model.z(p, self._s)

    # --- what least_squares sees -------------------------------------------------------------------
    def residuals(self, theta, sign) -> np.ndarray:
        """``[Re, Im]((Z_fit - Z_t) / |Z_t|)`` (``residual='abs'``) or
        ``[Re, Im]((Z_fit - Z_t) / (2 Re Z_t))`` (``'match'``), times ``sqrt(weights)``; then penalty rows.

        Parameters
        ----------
        theta : array_like
            ``ln|p|`` of the fitted parameters (``fitted`` order; p in SI units).
        sign : array_like
            Signs (+1 or -1) of the fitted parameters.

        Returns
        -------
        ndarray
            Residual vector (dimensionless), length ``2 len(f)`` plus the penalty rows; non-finite entries
            are replaced by a large finite cap so that the optimiser keeps going.
        """
        with np.errstate(all="ignore"):
            z = self.model.z(self.full(theta, sign), self._s)
            e = (z - self.Z_target) * self._inv_scale
            r = np.concatenate([e.real, e.imag])
            if self.penalty is not None:
                pen = np.atleast_1d(np.asarray(self.penalty(self.values(theta, sign)), float))
                r = np.concatenate([r, pen])
        # a singular trial point (e.g. a pole exactly on a grid frequency) must not stop the optimiser;
        # the cap keeps 0.5 sum(r^2) far from overflow
        return np.clip(np.nan_to_num(r, nan=_R_CAP, posinf=_R_CAP, neginf=-_R_CAP), -_R_CAP, _R_CAP)

    def jacobian(self, theta, sign) -> np.ndarray:
        """Analytic Jacobian of :meth:`residuals` w.r.t. ``theta`` (needs ``model.jacobian_s``).

        Parameters
        ----------
        theta : array_like
            ``ln|p|`` of the fitted parameters (``fitted`` order; p in SI units).
        sign : array_like
            Signs (+1 or -1) of the fitted parameters.

        Returns
        -------
        ndarray, shape (n_residuals, len(theta))
            Penalty rows by finite differences; non-finite entries set to 0.
        """
        with np.errstate(all="ignore"):
            p = self.full(theta, sign)
            dz = self.model.jacobian_s(p, self._s)[self._index]  # (k, n)
            dz = dz * p[self._index][:, None] * self._inv_scale  # dp/dtheta = p
        J = np.concatenate([dz.real, dz.imag], axis=1).T
        if self.penalty is not None:
            J = np.vstack(
                [J, _fd_jac(lambda t: np.atleast_1d(np.asarray(self.penalty(self.values(t, sign)), float)), theta)]
            )
        return np.where(np.isfinite(J), J, 0.0)


def _fd_jac(fun, x, h=1e-7):
    f0 = fun(x)
    J = np.empty((f0.size, x.size))
    for k in range(x.size):
        xk = x.copy()
        xk[k] += h
        J[:, k] = (fun(xk) - f0) / h
    return J


@dataclass(frozen=True)
class StartOutcome:
    """One local fit of the multistart: its start (signed, SI), its end point, cost and status.

    Attributes
    ----------
    start, values : mapping
        All parameter values (SI) at the start and at the end point.
    cost : float
        Final ``0.5 * sum(r^2)``.
    success : bool
        A least_squares termination test was met with finite values.
    nfev : int
        Function evaluations used.
    label : str
        Which start it was (e.g. ``"guess 0 (signs flipped)"``, ``"random 2"``).
    """

    start: Mapping[str, float]
    values: Mapping[str, float]
    cost: float
    success: bool
    nfev: int
    label: str


@dataclass(frozen=True, eq=False)
class FitResult:
    """Outcome of a fit (frozen). Values SI: ohm, H, F; frequencies Hz.

    Attributes
    ----------
    values : dict
        All parameters (fitted and fixed) of the best fit; a fresh dict on every access.
    oneport : OnePort
        The fitted circuit.
    rms_relative_error : float
        ``sqrt(mean(|Z_fit - Z_t|^2 / |Z_t|^2))`` over the fitted frequencies (unweighted).
    max_relative_error : float
        Largest per-frequency relative error.
    relative_error : ndarray
        Per-frequency ``|Z_fit - Z_t| / |Z_t|`` (read-only).
    band : (float, float)
        Lowest and highest fitted frequency, Hz.
    cost : float
        Final ``0.5 * sum(r^2)`` of the winning local fit (with weights and penalty rows).
    n_starts : int
        Number of local fits run.
    success : bool
        True if the winning local fit converged (a least_squares termination test was met) to finite values.
    message : str
        least_squares' message for the winning local fit.
    fitted : tuple of str
        Names of the fitted (not fixed) parameters.
    f, Z_target, Z_fit : ndarray
        Fitted frequencies, target and fitted impedance (read-only).
    outcomes : tuple of StartOutcome
        Every local fit, best first (among fits equal in cost to 1e-6, the one with the fewest negative
        fitted values comes first and is the result).
    sensitivity : dict
        See the property.
    match_efficiency : ndarray
        Per frequency, the fraction of the available power the fitted shunt would absorb from a source of
        impedance ``conj(Z_t)``: ``1 - |Z_fit - Z_t|^2 / |Z_fit + conj(Z_t)|^2`` (``= 4 Re Z_s Re Z_fit /
        |Z_s + Z_fit|^2``); NaN where ``Re Z_t <= 0``.
    mean_match_efficiency : float
        Its mean over the fitted frequencies.
    residual : str
        The residual normalisation used (``"abs"`` or ``"match"``).
    undetermined : tuple of str
        Parameters whose sensitivity at the best local optimum was below ``undetermined_below``: the fit
        drove them towards an open or a short (e.g. ``Lo1 -> inf``: ``Ro || Lo1 -> Ro``).
    tidied : tuple of str
        Undetermined parameters that ``tidy`` moved back towards band-matched magnitudes.
    """

    _values: tuple
    oneport: OnePort
    rms_relative_error: float
    max_relative_error: float
    relative_error: np.ndarray
    band: tuple[float, float]
    cost: float
    n_starts: int
    success: bool
    message: str
    fitted: tuple[str, ...]
    f: np.ndarray
    Z_target: np.ndarray
    Z_fit: np.ndarray
    outcomes: tuple = ()
    _sensitivity: tuple = ()
    match_efficiency: np.ndarray | None = None
    mean_match_efficiency: float = float("nan")
    residual: str = "abs"
    undetermined: tuple[str, ...] = ()
    tidied: tuple[str, ...] = ()

    @property
    def values(self) -> dict:
        """All parameters (fitted and fixed) of the best fit, SI; a fresh dict on every access."""
        return dict(self._values)

    @property
    def sensitivity(self) -> dict:
        """Per fitted parameter ``p``: RMS change of the relative residuals per unit change of ``ln|p|``
        at the returned point (``||dr/d ln|p| || / sqrt(N)``). Near 0: the target does not determine ``p``."""
        return dict(self._sensitivity)

    def as_dict(self) -> dict:
        """JSON-ready summary: values (SI), band (Hz), errors, efficiency, starts, flags.

        Returns
        -------
        dict
            Plain Python types only.
        """
        return {
            "values": self.values,
            "band_hz": list(self.band),
            "rms_relative_error": self.rms_relative_error,
            "max_relative_error": self.max_relative_error,
            "mean_match_efficiency": self.mean_match_efficiency,
            "min_match_efficiency": float(np.min(self.match_efficiency)),
            "residual": self.residual,
            "cost": self.cost,
            "n_starts": self.n_starts,
            "success": self.success,
            "undetermined": list(self.undetermined),
            "tidied": list(self.tidied),
        }

    def summary(self) -> str:
        """A short human-readable report of values and errors.

        Returns
        -------
        str
            Several lines of text.
        """
        lines = [
            f"fit over {self.band[0]:.6g}-{self.band[1]:.6g} Hz ({self.f.size} frequencies, "
            f"{self.n_starts} starts, success={self.success})"
        ]
        lines += [f"  {k:>4} = {val: .6g}" for k, val in self._values]
        lines.append(
            f"  RMS relative error {self.rms_relative_error:.4g}, "
            f"max {self.max_relative_error:.4g}; mean matching efficiency "
            f"{self.mean_match_efficiency:.4g} (residual={self.residual!r})"
        )
        if self.undetermined:
            lines.append(
                f"  not determined by the target: {', '.join(self.undetermined)}"
                + (f" (tidied: {', '.join(self.tidied)})" if self.tidied else "")
            )
        return "\n".join(lines)


# ----------------------------------------------------------------------------------------------------------
# the fitters
# ----------------------------------------------------------------------------------------------------------
def _parse_signs(signs, model: OnePortModel, fitted: tuple[str, ...]) -> dict:
    if isinstance(signs, str):
        if signs != "free":
            raise ValueError(f"signs must be 'free' or a mapping name -> +1, -1 or 'free'; got {signs!r}")
        return dict.fromkeys(fitted, 0)
    if not isinstance(signs, Mapping):
        raise TypeError(f"signs must be 'free' or a mapping name -> +1, -1 or 'free'; got {signs!r}")
    out = dict.fromkeys(fitted, 0)
    for k, val in signs.items():
        if k not in model.names:
            raise ValueError(f"signs has an unknown parameter {k!r}; valid names are {model.names}")
        if val in ("free", 0, None):
            sv = 0
        elif not isinstance(val, bool) and val in (1, -1, "+", "-"):
            sv = {"+": 1, "-": -1}.get(val, val)
        else:
            raise ValueError(f"signs[{k!r}] must be +1, -1 or 'free'; got {val!r}")
        out[k] = int(sv)
    return out


def _check_start(start, fitted, model, i):
    if not isinstance(start, Mapping):
        raise TypeError(f"starts[{i}] must be a mapping name -> value; got {start!r}")
    missing = [n for n in fitted if n not in start]
    if missing:
        raise ValueError(f"starts[{i}] lacks fitted parameter(s) {missing}")
    return {n: v.nonzero(f"starts[{i}][{n!r}]", start[n], model.units.get(n, "")) for n in fitted}


@dataclass(frozen=True)
class SolverOptions:
    """How :func:`fit_oneport` searches (what it fits is its other arguments).

    Parameters
    ----------
    n_random : int
        Extra starts (>= 0) drawn log-normally (factor ~e) around the best reasoned start's end point; seeded.
    max_starts : int
        Cap (>= 1) on the number of local fits (after sign expansion).
    tol : float
        ``ftol = xtol = gtol`` (> 0) of each local fit.
    max_nfev : int or None
        Cap on function evaluations per local fit.
    undetermined_below : float
        A fitted parameter whose :attr:`FitResult.sensitivity` is below this (>= 0) is reported as undetermined.
    tidy : float or None
        If given (>= 0), move each undetermined parameter from its (often extreme) value towards the magnitude
        at which its element's impedance equals the geometric-mean ``|Z_target|`` at the band's geometric-mean
        frequency, re-fitting the others, as far as the RMS-equivalent misfit stays within
        ``(1 + tidy) * best + 1e-6``. Keeps element values practical when the target does not need an element.
    residual : {"abs", "match"}
        Normalisation of the complex misfit: ``"abs"`` divides by ``|Z_t|``; ``"match"`` divides by
        ``2 Re Z_t`` (needs ``Re Z_t > 0``), the first-order reflection coefficient against a source whose
        conjugate is ``Z_t``, so that ``sum r^2`` approximates the lost fraction of the available power.

    Raises
    ------
    ValueError
        A value outside the range given above, naming it.
    """

    n_random: int = 0
    max_starts: int = 256
    tol: float = 1e-12
    max_nfev: int | None = 400
    undetermined_below: float = 1e-3
    tidy: float | None = None
    residual: str = "abs"

    def __post_init__(self):
        object.__setattr__(self, "n_random", int(v.nonnegative("n_random", self.n_random)))
        object.__setattr__(self, "max_starts", int(v.positive("max_starts", self.max_starts)))
        v.positive("tol", self.tol)
        if self.max_nfev is not None:
            v.positive("max_nfev", self.max_nfev)
        v.nonnegative("undetermined_below", self.undetermined_below)
        if self.tidy is not None:
            v.nonnegative("tidy", self.tidy)
        if self.residual not in ("abs", "match"):
            raise ValueError(f"residual must be 'abs' or 'match'; got {self.residual!r}")


#: the settings of :func:`fit_eq38` (random restarts and tidying of undetermined elements)
EQ38_SOLVER = SolverOptions(n_random=4, tidy=0.01)


def fit_oneport(
    f,
    Z_target,
    model: OnePortModel,
    *,
    fixed: Mapping[str, float] | None = None,
    signs: str | Mapping = "free",
    starts: Sequence[Mapping[str, float]] | None = None,
    bounds: Mapping[str, tuple[float, float]] | None = None,
    weights=None,
    penalty: Callable[[dict], np.ndarray] | None = None,
    solver: SolverOptions = SolverOptions(),
    seed: int | np.random.Generator | None = 0,
) -> FitResult:
    """Fit the free parameters of ``model`` to ``Z_target(f)`` by multistart nonlinear least squares.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (1-D, > 0): the fit uses exactly these.
    Z_target : array_like of complex
        Target impedance at ``f``, ohm (finite, non-zero).
    model : OnePortModel
        The parametrised circuit (e.g. :data:`EQ38`).
    fixed : mapping, optional
        Parameters held at given values (SI, non-zero).
    signs : 'free' or mapping
        ``'free'`` (default): every fitted parameter may take either sign. A mapping ``name -> +1 | -1 |
        'free'`` constrains some (unlisted ones are free). A local fit never changes a sign (it works on
        ``ln|p|``); free signs are explored by starting each guess with both signs.
    starts : sequence of mapping, optional
        Initial guesses (signed, SI) of the fitted parameters. Default: ``model.guess(f, Z_target, fixed)``.
    bounds : mapping name -> (lo, hi), optional
        Bounds on the *magnitude* ``|p|`` (``0 < lo < hi``); starts are clipped into them.
    weights : array_like, optional
        Non-negative per-frequency weights of the squared relative error.
    penalty : callable, optional
        ``penalty(values) -> array``: extra residual rows appended to the relative residuals (e.g. a
        stability margin violation); its Jacobian is taken by finite differences.
    solver : SolverOptions
        Random restarts, start cap, tolerances, the undetermined threshold, tidying and the residual's
        normalisation.
    seed : int or numpy.random.Generator
        Seed (or generator) of the random starts.

    Returns
    -------
    FitResult
        The best local fit, its errors and every local outcome.

    Raises
    ------
    TypeError
        Wrong types of ``model``, ``Z_target``, ``signs``, ``penalty`` or a start.
    ValueError
        Invalid inputs (see :meth:`FitProblem.create`), a bad ``signs`` entry or one contradicting a fixed
        value, invalid ``bounds``, no starts (or a start
        lacking a fitted parameter or holding a zero), or no ``starts`` for a model without ``guess``.
    """
    n_random, max_starts, tol, max_nfev = solver.n_random, solver.max_starts, solver.tol, solver.max_nfev
    undetermined_below, tidy = solver.undetermined_below, solver.tidy
    problem = FitProblem.create(f, Z_target, model, fixed, weights, penalty, solver.residual)
    fitted = problem.fitted
    sign_of = _parse_signs(signs, model, fitted)
    for k, sv in sign_of.items():
        if k in problem.fixed and sv and math.copysign(1, problem.fixed[k]) != sv:
            raise ValueError(
                f"{k} is fixed at {problem.fixed[k]!r} {model.units.get(k, '')} but signs asks for sign {sv:+d}"
            )

    lo = np.full(len(fitted), _LOG_MIN)
    hi = np.full(len(fitted), _LOG_MAX)
    for k, pair in (bounds or {}).items():
        if k not in fitted:
            raise ValueError(f"bounds has a parameter {k!r} that is not fitted; fitted are {fitted}")
        b_lo = v.positive(f"bounds[{k!r}][0]", pair[0], model.units.get(k, ""))
        b_hi = v.positive(f"bounds[{k!r}][1]", pair[1], model.units.get(k, ""))
        if not b_lo < b_hi:
            raise ValueError(f"bounds[{k!r}] must satisfy lo < hi; got ({b_lo!r}, {b_hi!r})")
        i = fitted.index(k)
        lo[i], hi[i] = math.log(b_lo), math.log(b_hi)

    if starts is None:
        if model.guess is None:
            raise ValueError("starts must be given: the model has no guess function")
        starts = model.guess(problem.f, problem.Z_target, dict(problem.fixed))
    starts = [_check_start(st, fitted, model, i) for i, st in enumerate(starts)]
    if not starts:
        raise ValueError("starts must contain at least one initial guess")

    # sign expansion: constrained signs imposed, free ones tried both ways
    free = [i for i, n in enumerate(fitted) if sign_of[n] == 0]
    queue, seen = [], set()
    for j, st in enumerate(starts):
        mag = np.log(np.abs([st[n] for n in fitted]))
        base = np.array([sign_of[n] or math.copysign(1, st[n]) for n in fitted], dtype=float)
        flips = itertools.product((1.0, -1.0), repeat=len(free))
        for flip in flips:
            sg = base.copy()
            sg[free] *= np.array(flip)
            key = (tuple(np.round(mag, 9)), tuple(sg))
            if key not in seen:
                seen.add(key)
                flipped = "" if all(x > 0 for x in flip) else " (signs flipped)"
                queue.append((mag, sg, f"guess {j}{flipped}"))
    queue = queue[:max_starts]

    jac = problem.jacobian if model.jacobian_s is not None else "2-point"
    outcomes = []

    def run(theta0, sg, label):
        theta0 = np.clip(theta0, lo + 1e-12, hi - 1e-12)
        sol = least_squares(
            problem.residuals,
            theta0,
            jac=jac,
            args=(sg,),
            bounds=(lo, hi),
            method="trf",
            ftol=tol,
            xtol=tol,
            gtol=tol,
            max_nfev=max_nfev,
            x_scale=1.0,
        )
        vals = problem.values(sol.x, sg)
        ok = bool(sol.status > 0 and np.all(np.isfinite(sol.x)) and np.isfinite(sol.cost))
        outcomes.append(
            (
                float(sol.cost),
                StartOutcome(
                    MappingProxyType(problem.values(theta0, sg)),
                    MappingProxyType(vals),
                    float(sol.cost),
                    ok,
                    int(sol.nfev),
                    label,
                ),
                sol,
                sg,
            )
        )

    for theta0, sg, label in queue:
        run(theta0, sg, label)
    if n_random:
        rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
        best = min(outcomes, key=lambda o: o[0])
        for k in range(n_random):
            run(best[2].x + rng.normal(0.0, 1.0, best[2].x.size), best[3], f"random {k}")

    outcomes.sort(key=lambda o: (not o[1].success, o[0]))
    # among equally good fits prefer the fewest negative elements (each one costs an active circuit)
    c0, ok0 = outcomes[0][0], outcomes[0][1].success
    ties = [i for i, o in enumerate(outcomes) if o[1].success == ok0 and o[0] <= c0 * (1 + 1e-6) + 1e-24]
    pick = min(ties, key=lambda i: (int(np.sum(outcomes[i][3] < 0)), outcomes[i][0]))
    outcomes.insert(0, outcomes.pop(pick))
    cost, best_out, sol, sg = outcomes[0]
    theta = sol.x
    sens = _sensitivity(problem, theta, sg)
    undetermined = tuple(n for n, sv in zip(fitted, sens, strict=True) if sv < undetermined_below)
    tidied: tuple[str, ...] = ()
    if tidy is not None and undetermined:
        theta, cost, tidied = _tidy(problem, theta, sg, cost, lo, hi, undetermined, sens, tidy, tol, max_nfev)
        sens = _sensitivity(problem, theta, sg)
    vals = problem.values(theta, sg)
    z_fit = problem.impedance(vals)
    rel = relative_error(z_fit, problem.Z_target)
    eff = match_efficiency(z_fit, problem.Z_target)
    return FitResult(
        _values=tuple(vals.items()),
        oneport=model.build(vals),
        rms_relative_error=float(np.sqrt(np.mean(rel**2))),
        max_relative_error=float(rel.max()),
        relative_error=v.readonly(rel),
        band=(float(problem.f.min()), float(problem.f.max())),
        cost=cost,
        n_starts=len(outcomes),
        success=best_out.success and bool(np.all(np.isfinite(z_fit))),
        message=str(sol.message),
        fitted=fitted,
        f=problem.f,
        Z_target=problem.Z_target,
        Z_fit=v.readonly(z_fit),
        outcomes=tuple(o[1] for o in outcomes),
        _sensitivity=tuple(zip(fitted, sens.tolist(), strict=True)),
        match_efficiency=v.readonly(eff),
        mean_match_efficiency=float(np.mean(eff)),
        residual=solver.residual,
        undetermined=undetermined,
        tidied=tidied,
    )


def _sensitivity(problem: FitProblem, theta, sign) -> np.ndarray:
    n = problem.f.size
    if problem.model.jacobian_s is not None:
        J = problem.jacobian(theta, sign)
    else:
        J = _fd_jac(lambda t: problem.residuals(t, sign), np.asarray(theta, float), h=1e-6)
    return np.linalg.norm(J[: 2 * n], axis=0) / math.sqrt(n)


def _refit(problem, theta, sign, k, tk, lo, hi, tol, max_nfev):
    """Re-fit every parameter but index ``k``, held at ``theta_k = tk``; returns (theta, cost)."""
    theta = np.array(theta, dtype=float)
    theta[k] = tk
    free = np.array([i for i in range(theta.size) if i != k], dtype=int)
    if free.size == 0:
        r = problem.residuals(theta, sign)
        return theta, 0.5 * float(r @ r)

    def res(t):
        th = theta.copy()
        th[free] = t
        return problem.residuals(th, sign)

    if problem.model.jacobian_s is not None:

        def jac(t):
            th = theta.copy()
            th[free] = t
            return problem.jacobian(th, sign)[:, free]
    else:
        jac = "2-point"
    x0 = np.clip(theta[free], lo[free] + 1e-12, hi[free] - 1e-12)
    sol = least_squares(
        res, x0, jac=jac, bounds=(lo[free], hi[free]), method="trf", ftol=tol, xtol=tol, gtol=tol, max_nfev=max_nfev
    )
    theta[free] = sol.x
    return theta, float(sol.cost)


def _tidy(problem, theta, sign, cost, lo, hi, undetermined, sens, tol_rel, tol, max_nfev):
    n_eff = float(problem.f.size if problem.weights is None else problem.weights.sum())

    def rms_eq(c):
        return math.sqrt(2.0 * max(c, 0.0) / n_eff)

    limit = rms_eq(cost) * (1.0 + tol_rel) + 1e-6
    f = problem.f
    w_c = 2.0 * math.pi * math.sqrt(f.min() * f.max())
    g = float(np.exp(np.mean(np.log(np.abs(problem.Z_target)))))
    matched = {"ohm": g, "H": g / w_c, "F": 1.0 / (w_c * g)}
    fitted = problem.fitted
    theta = np.array(theta, dtype=float)
    tidied = []
    for name in sorted(undetermined, key=lambda n: sens[fitted.index(n)]):
        unit = problem.model.units.get(name)
        if unit not in matched:
            continue
        k = fitted.index(name)
        t0 = theta[k]
        anchor = float(np.clip(math.log(matched[unit]), lo[k], hi[k]))
        th, c = _refit(problem, theta, sign, k, anchor, lo, hi, tol, max_nfev)
        if rms_eq(c) <= limit:
            theta, cost = th, c
        else:
            a, b, best = 0.0, 1.0, (theta, cost)
            while (b - a) * abs(anchor - t0) > 1e-3:
                m = 0.5 * (a + b)
                th, c = _refit(problem, best[0], sign, k, t0 + m * (anchor - t0), lo, hi, tol, max_nfev)
                if rms_eq(c) <= limit:
                    a, best = m, (th, c)
                else:
                    b = m
            theta, cost = best
        if theta[k] != t0:
            tidied.append(name)
    return theta, cost, tuple(tidied)


def default_cn(Cp: float, margin: float = 0.02) -> float:
    """The paper's negative capacitance ``Cn = -(1 + margin) Cp`` (F).

    Parameters
    ----------
    Cp : float
        Patch capacitance, F (> 0); the paper uses the blocked capacitance.
    margin : float
        Relative excess of ``|Cn|`` over ``Cp`` (default 0.02, the paper's 2 %, after Moheimani and
        Fleming's 2-5 %); in [0, 1).

    Returns
    -------
    float
        ``Cn``, F (negative).

    Raises
    ------
    TypeError
        A value is not a real number.
    ValueError
        ``Cp`` not finite and > 0, or ``margin`` outside [0, 1).
    """
    Cp = v.positive("Cp", Cp, "F")
    margin = v.finite("margin", margin)
    if not 0.0 <= margin < 1.0:
        raise ValueError(f"margin must lie in [0, 1) (a fraction: 0.02 = 2 %); got {margin!r}")
    return -(1.0 + margin) * Cp


def fit_eq38(
    f,
    Z_target,
    Cn: float,
    *,
    signs: str | Mapping = "free",
    negative_cn: bool = True,
    include_paper_start: bool = True,
    starts: Sequence[Mapping[str, float]] | None = None,
    solver: SolverOptions = EQ38_SOLVER,
    seed: int | np.random.Generator | None = 0,
    **kwargs,
) -> FitResult:
    """Fit ``Ro, Lo1, Co, Lo2`` of the paper's Eq. (38) circuit ``Cn | ((Ro | Lo1) + Co + Lo2)`` to a target.

    ``Cn`` is fixed (typically :func:`default_cn` of the patch capacitance). The fit uses exactly the
    frequencies given; the caller picks the band (the paper fits from 190 Hz, MOF = 2, upwards).

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (1-D, > 0, at least 4).
    Z_target : array_like of complex
        Target shunt impedance at ``f``, ohm (e.g. the Eq. (22) optimum).
    Cn : float
        The fixed parallel capacitance, F.
    signs : 'free', 'paper' or mapping
        ``'free'`` (default: every sign explored), ``'paper'`` (the signs of Table 1: ``Ro, Lo1 > 0``,
        ``Co, Lo2 < 0``) or a mapping such as ``{"Co": -1, "Lo2": -1}``; see :func:`fit_oneport`.
    negative_cn : bool
        If True (default), ``Cn`` must be negative (it cancels the patch capacitance).
    include_paper_start : bool
        Add the paper's Table 1 P1 values to the reasoned starts (:func:`eq38_initial_guesses`).
    starts : sequence of mapping, optional
        Replace the reasoned starts by these (signed values of Ro, Lo1, Co, Lo2, SI).
    solver : SolverOptions
        Default :data:`EQ38_SOLVER`: four random restarts around the best reasoned solution (seeded) and
        ``tidy=0.01``: an element the target does not determine (typically ``Lo1 -> inf``, i.e.
        ``Ro || Lo1 -> Ro``) is brought back to the most moderate value that keeps the RMS misfit within 1 %
        (relative) of the optimum; ``tidy=None`` returns the raw optimum. See :func:`fit_oneport`.
    seed : int or numpy.random.Generator
        Seed of the random restarts.
    **kwargs :
        Passed to :func:`fit_oneport` (``bounds``, ``weights``, ``penalty``).

    Returns
    -------
    FitResult
        ``.values`` has keys ``Ro, Lo1, Co, Lo2, Cn``.

    Raises
    ------
    TypeError, ValueError
        ``Cn`` zero, non-finite or (with ``negative_cn``) not negative; otherwise as :func:`fit_oneport`.
    """
    Cn = v.nonzero("Cn", Cn, "F")
    if isinstance(signs, str) and signs == "paper":
        signs = PAPER_SIGNS
    if negative_cn and Cn >= 0:
        raise ValueError(
            f"Cn must be < 0 F (a negative capacitance cancelling the patch's Cp; pass "
            f"negative_cn=False to allow a positive one); got Cn={Cn!r} F"
        )
    if starts is None:
        f_arr = v.frequency(f)
        zt = np.asarray(Z_target, dtype=complex) if np.shape(Z_target) == np.shape(f_arr) else None
        if zt is not None and np.all(np.isfinite(zt)) and np.all(zt != 0) and f_arr.ndim == 1:
            starts = eq38_initial_guesses(f_arr, zt, {"Cn": Cn}, include_paper_start)
    return fit_oneport(
        f,
        Z_target,
        EQ38,
        fixed={"Cn": Cn},
        signs=signs,
        starts=starts,
        solver=solver,
        seed=seed,
        **kwargs,
    )
