"""Identification of a bonded patch from its measured admittance: the plate model and a model-free modal fit.

Conventions as :mod:`shuntcircuit.measurement.readers` (``Y = I / V`` in S, Hz, ``exp(j w t)``, ``s = j w``).
Derivation, identifiability limits and the uncertainty: docs/identification.md.

* :func:`fit_plate_model` -- weighted least squares of ``(C_b, tan_delta, gamma, K)`` in
  ``Y = j w C_b (1 - j tan_delta) + gamma^2 Y_L / (1 + K Y_L / (j w))`` for a given line-moment mobility
  ``Y_L`` (m/(N s)); :func:`identify_patch` is the same for a :class:`~shuntcircuit.transducer.piezo.Patch` on
  a :class:`~shuntcircuit.mechanics.plate.Plate` (the infinite-plate mobility by default), with each model
  variant's chi^2. The result, :class:`PlateFit`, gives :meth:`PlateFit.electromechanics` (an
  :class:`~shuntcircuit.transducer.piezo.Electromechanics`), the standard errors and the covariance.
* :func:`fit_modal` -- ``Y = s C_inf (1 - j tan_delta) + sum_i s C_inf k_i^2 w_i^2 / (s^2 + 2 zeta_i w_i s +
  w_i^2)`` for any structure: poles started by scikit-rf's vector fitting, the rest by linear least squares,
  all polished by weighted least squares (:class:`ModalFit`); :func:`modal_admittance` is the closed form.

Noise: the standard deviation ``sigma`` of each of the in-phase and quadrature parts of ``Y`` (the std of
``abs(Y)``, :attr:`MeasuredAdmittance.sigma`): the file's, else ``sigma_rel abs(Y)`` when given, else estimated
from the scatter of the data about their own smooth trend (:func:`noise_estimate`).
"""

from __future__ import annotations

import math
import types
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from shuntcircuit import _validation as v
from shuntcircuit.measurement.readers import MeasuredAdmittance
from shuntcircuit.transducer.piezo import MODEL_VARIANTS, Electromechanics

__all__ = [
    "PARAMETERS",
    "CHI2_MODEL_ERROR",
    "PlateFit",
    "Mode",
    "ModalFit",
    "PeakPickingWarning",
    "noise_estimate",
    "plate_admittance",
    "fit_plate_model",
    "identify_patch",
    "modal_admittance",
    "fit_modal",
]

#: the plate model's parameters, in the order of :attr:`PlateFit.covariance`: F, 1, N/V, N/m
PARAMETERS = ("C_b", "tan_delta", "gamma", "K")
#: reduced chi^2 above which model error is taken to dominate the noise: the uncertainty is then inflated
CHI2_MODEL_ERROR = 2.0


class PeakPickingWarning(UserWarning):
    """A mode's coupling split (``f_a - f_r ~ f k^2 / 2``) is below its half-power bandwidth (``2 zeta f``):
    reading ``k^2 = (f_a^2 - f_r^2) / f_r^2`` off the admittance's extrema would misstate it."""


# --------------------------------------------------------------------------------------------- noise


def noise_estimate(meas: MeasuredAdmittance) -> float:
    """Relative noise of a measurement from its own scatter: the std of each part of ``Y`` over ``abs(Y)``.

    The second difference ``e_i = (Y_(i-1) - 2 Y_i + Y_(i+1)) / abs(Y_i)`` of white noise of relative std
    ``s`` per part has ``E abs(e)^2 = 12 s^2``; for a smooth spectrum sampled densely the curve itself adds
    little (its relative curvature times the squared step). The median is used
    (``median abs(e)^2 = 12 s^2 ln 2`` for complex Gaussian noise), so that sharp resonances, where the curve
    does add, do not dominate.

    Parameters
    ----------
    meas : MeasuredAdmittance
        At least 3 points.

    Returns
    -------
    float
        ``s`` (dimensionless), > 0.

    Raises
    ------
    ValueError
        Fewer than 3 points, or data without scatter (then give ``sigma_rel``).
    """
    Y = np.asarray(meas.Y)
    if Y.size < 3:
        raise ValueError(f"need at least 3 points to estimate the noise; got {Y.size} (give sigma_rel)")
    e = (Y[:-2] - 2.0 * Y[1:-1] + Y[2:]) / np.abs(Y[1:-1])
    s = math.sqrt(float(np.median(np.abs(e) ** 2)) / (12.0 * math.log(2.0)))
    if not s > 0:
        raise ValueError("the data show no scatter to estimate the noise from (give sigma_rel)")
    return s


def _sigma(meas: MeasuredAdmittance, sigma_rel: float | None) -> tuple[np.ndarray, str]:
    if meas.sigma is not None and np.all(np.asarray(meas.sigma) > 0):
        return np.asarray(meas.sigma, dtype=float), "file"
    if sigma_rel is not None:
        return v.positive("sigma_rel", sigma_rel) * np.abs(meas.Y), f"given ({sigma_rel:g} relative)"
    s = noise_estimate(meas)
    return s * np.abs(meas.Y), f"estimated from the data's scatter ({s:.3g} relative)"


def _check_meas(meas, n_params: int) -> MeasuredAdmittance:
    if not isinstance(meas, MeasuredAdmittance):
        raise TypeError(f"meas must be a MeasuredAdmittance (shuntcircuit.measurement.readers); got {meas!r}")
    if 2 * meas.f.size <= n_params + 1:
        need = (n_params + 1) // 2 + 1
        raise ValueError(f"need more than {need} points for {n_params} parameters; got {meas.f.size}")
    return meas


def _stacked(r: np.ndarray) -> np.ndarray:
    return np.concatenate([r.real, r.imag])


# ---------------------------------------------------------------------------------------- plate model


def plate_admittance(f, Y_L, capacitance_blocked, tan_delta, gamma, stiffness) -> np.ndarray:
    """The plate model: ``Y = j w C_b (1 - j tan_delta) + gamma^2 Y_L / (1 + K Y_L / (j w))``, S.

    :meth:`~shuntcircuit.transducer.piezo.Electromechanics.source_admittance` plus the dielectric loss
    ``w C_b tan_delta``.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (> 0).
    Y_L : array_like
        Line-moment mobility at ``f``, m/(N s).
    capacitance_blocked, tan_delta, gamma, stiffness : float
        ``C_b`` (F, > 0), ``tan_delta`` (1), ``gamma`` (N/V, >= 0), ``K`` (N/m, >= 0).

    Returns
    -------
    ndarray of complex
    """
    f = v.frequency(f)
    em = Electromechanics(capacitance_blocked, gamma, stiffness, "identified")
    return em.source_admittance(f, Y_L) + 2.0 * np.pi * f * em.capacitance_blocked * float(tan_delta)


def _model(w, Y_L, C, td, g, K):
    return 1j * w * C * (1.0 - 1j * td) + g * g * Y_L / (1.0 + K * Y_L / (1j * w))


@dataclass(frozen=True, eq=False)
class PlateFit:
    """The plate model identified from a measurement (:func:`fit_plate_model`, :func:`identify_patch`).

    Attributes
    ----------
    capacitance_blocked, tan_delta, gamma, stiffness : float
        ``C_b`` (F), ``tan_delta`` (1), ``gamma`` (N/V), ``K`` (N/m).
    stderr : ndarray, shape (4,)
        The standard uncertainty reported, in the order of :data:`PARAMETERS` (see ``uncertainty``).
    covariance : ndarray, shape (4, 4)
        Covariance of :data:`PARAMETERS` (SI): the Jacobian's correlations scaled to ``stderr``.
    stderr_jacobian : ndarray, shape (4,)
        From the Jacobian at the optimum, ``sqrt(diag((J^T J)^-1))`` (weighted residuals), not scaled.
    stderr_bootstrap : ndarray or None
        Std of the estimates over refits to data resampled in blocks of adjacent frequencies.
    spread_subbands : ndarray or None
        Spread of the estimates of separate fits to contiguous sub-bands beyond their own noise:
        ``sqrt(max(0, var(estimates) - mean(own variance)))``.
    uncertainty : str
        How ``stderr`` was formed.
    chi2_reduced : float
        ``sum(abs((Y_model - Y) / sigma)^2) / (2 n - 4)``.
    rms_relative_residual : float
        ``sqrt(mean(abs(Y_model / Y - 1)^2))``.
    n_points : int
        Points fitted.
    noise : str
        Where ``sigma`` came from.
    variant_chi2 : mapping
        Variant name -> reduced chi^2 of that variant's prediction (its ``C_b``, ``gamma``, ``K``; only
        ``tan_delta`` fitted), when variants were given.
    closest_variant : str or None
        The variant of least chi^2.
    f, Y, Y_model : ndarray
        Frequencies (Hz), measured and fitted admittance (S).
    """

    capacitance_blocked: float
    tan_delta: float
    gamma: float
    stiffness: float
    stderr: np.ndarray
    covariance: np.ndarray
    stderr_jacobian: np.ndarray
    stderr_bootstrap: np.ndarray | None
    spread_subbands: np.ndarray | None
    uncertainty: str
    chi2_reduced: float
    rms_relative_residual: float
    n_points: int
    noise: str
    variant_chi2: Mapping = field(default_factory=dict)
    closest_variant: str | None = None
    f: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Y: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    Y_model: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))

    @property
    def values(self) -> np.ndarray:
        """``(C_b, tan_delta, gamma, K)`` in the order of :data:`PARAMETERS`."""
        return np.array([self.capacitance_blocked, self.tan_delta, self.gamma, self.stiffness])

    def electromechanics(self) -> Electromechanics:
        """The identified patch as an :class:`~shuntcircuit.transducer.piezo.Electromechanics`
        (``C_b``, ``gamma``, ``K``; model ``"identified"``; the loss is not part of it)."""
        return Electromechanics(self.capacitance_blocked, self.gamma, self.stiffness, "identified")

    def as_dict(self) -> dict:
        """JSON-ready values (SI): each parameter with ``<name>_stderr``, the covariance and the fit's figures."""
        out: dict = {}
        for name, x, s in zip(PARAMETERS, self.values, self.stderr, strict=True):
            out[name] = float(x)
            out[f"{name}_stderr"] = float(s)
        out["parameters"] = list(PARAMETERS)
        out["covariance"] = self.covariance.tolist()
        out["stderr_jacobian"] = self.stderr_jacobian.tolist()
        out["stderr_bootstrap"] = None if self.stderr_bootstrap is None else self.stderr_bootstrap.tolist()
        out["spread_subbands"] = None if self.spread_subbands is None else self.spread_subbands.tolist()
        out["uncertainty"] = self.uncertainty
        out["chi2_reduced"] = self.chi2_reduced
        out["rms_relative_residual"] = self.rms_relative_residual
        out["n_points"] = self.n_points
        out["noise"] = self.noise
        out["band_Hz"] = [float(self.f[0]), float(self.f[-1])] if self.f.size else None
        out["variant_chi2"] = dict(self.variant_chi2)
        out["closest_variant"] = self.closest_variant
        return out


def _linear_start(w, Y, sigma, Y_L):
    """``(C_b, tan_delta, gamma, K)`` minimising the weighted residual over a grid of ``K`` (the model is
    linear in ``C_b``, ``C_b tan_delta`` and ``gamma^2`` once ``K`` is fixed)."""
    G = Y_L / (1j * w)  # rotation compliance, m/N
    G0 = float(np.median(np.abs(G)))
    wt = w / sigma  # residual of Y / (j w) scaled back to Y's sigma
    b = Y / (1j * w)
    best = None
    for KG in np.concatenate([[0.0], np.geomspace(1e-3, 30.0, 40)]):
        K = KG / G0
        H = G / (1.0 + K * G)
        # b = a0 - j a1 + a2 H: real unknowns (a0, a1, a2) = (C_b, C_b tan_delta, gamma^2)
        A = (
            np.concatenate(
                [
                    np.stack([np.ones_like(w), np.zeros_like(w), H.real], 1),
                    np.stack([0 * w, -np.ones_like(w), H.imag], 1),
                ]
            )
            * np.concatenate([wt, wt])[:, None]
        )
        rhs = np.concatenate([b.real, b.imag]) * np.concatenate([wt, wt])
        a, *_ = np.linalg.lstsq(A, rhs, rcond=None)
        cost = float(np.sum((A @ a - rhs) ** 2))
        if a[0] > 0 and a[2] > 0 and (best is None or cost < best[0]):
            best = (cost, (a[0], a[1] / a[0], math.sqrt(a[2]), K))
    if best is None:
        raise ValueError(
            "the measurement does not look like a patch on a plate: no positive C_b and gamma^2 fit it "
            "(check the band, the units and the de-embedding)"
        )
    return np.array(best[1])


def _solve(w, Y, sigma, Y_L, x0, scale):
    def res(x):
        C, td, g, K = x * scale
        return _stacked((_model(w, Y_L, C, td, g, K) - Y) / sigma)

    lo = np.array([1e-6, -np.inf, 0.0, 0.0])
    x0 = np.clip(x0 / scale, lo + 1e-9, np.inf)
    return least_squares(res, x0, bounds=(lo, np.full(4, np.inf)), x_scale="jac", method="trf")


def _blocks(n: int, block: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of a moving-block bootstrap sample of ``n`` points (blocks of ``block`` adjacent points)."""
    starts = rng.integers(0, n - block + 1, size=-(-n // block))
    return (starts[:, None] + np.arange(block)[None, :]).ravel()[:n]


def fit_plate_model(
    meas: MeasuredAdmittance,
    mobility,
    *,
    variants: Mapping | None = None,
    sigma_rel: float | None = None,
    start: Electromechanics | None = None,
    bootstrap: int = 100,
    block: int | None = None,
    subbands: int = 3,
    seed=None,
) -> PlateFit:
    """Weighted least squares of ``(C_b, tan_delta, gamma, K)`` in the plate model on a given mobility.

    Parameters
    ----------
    meas : MeasuredAdmittance
        The (pre-processed) measurement; the fit uses all its points.
    mobility : callable or array_like
        The line-moment mobility ``Y_L`` (m/(N s)) of the patch's footprint: ``mobility(f)`` for ``f`` in Hz,
        or its values at ``meas.f``.
    variants : mapping, optional
        Name -> :class:`~shuntcircuit.transducer.piezo.Electromechanics` of the model variants to rank:
        each variant's prediction is compared with the data, ``tan_delta`` alone fitted (linear).
    sigma_rel : float, optional
        Relative noise (std of each part of ``Y`` over ``abs(Y)``) when the measurement has no ``sigma``;
        None estimates it (:func:`noise_estimate`).
    start : Electromechanics, optional
        Starting values; default a search over ``K`` with the other parameters linear (no prior needed).
    bootstrap : int
        Refits for the block bootstrap (0: none).
    block : int, optional
        Points per bootstrap block; default ``max(5, n // 20)``.
    subbands : int
        Contiguous sub-bands fitted separately for the spread (0 or 1: none; each needs 8 points).
    seed : int, numpy.random.Generator or None
        For the bootstrap.

    Returns
    -------
    PlateFit

    Raises
    ------
    TypeError, ValueError
        Bad arguments, too few points, or data no positive ``C_b``, ``gamma^2`` can fit.

    Notes
    -----
    ``stderr`` is, per parameter, the larger of ``stderr_jacobian * sqrt(max(1, chi2_reduced))`` and the block
    bootstrap's std (residuals correlated over frequency, i.e. model error, widen the latter); when
    ``chi2_reduced >`` :data:`CHI2_MODEL_ERROR` also the sub-bands' spread beyond their own noise, if larger
    (docs/identification.md).
    """
    meas = _check_meas(meas, 4)
    f = np.asarray(meas.f)
    w = 2.0 * np.pi * f
    Y = np.asarray(meas.Y)
    Y_L = np.asarray(mobility(f) if callable(mobility) else mobility, dtype=complex)
    if Y_L.shape != f.shape or not np.all(np.isfinite(Y_L)):
        raise ValueError(f"mobility must give one finite Y_L (m/(N s)) per frequency {f.shape}; got {Y_L.shape}")
    sigma, noise = _sigma(meas, sigma_rel)
    bootstrap = v.integer_at_least("bootstrap", bootstrap, 0)
    subbands = v.integer_at_least("subbands", subbands, 0)
    rng = np.random.default_rng(seed)
    if start is not None:
        x0 = np.array([start.capacitance_blocked, 0.0, start.gamma, start.stiffness])
    else:
        x0 = _linear_start(w, Y, sigma, Y_L)
    G0 = float(np.median(np.abs(Y_L / w)))
    scale = np.array([x0[0], 0.01, max(x0[2], 1e-30), max(x0[3], 0.1 / G0)])
    sol = _solve(w, Y, sigma, Y_L, x0, scale)
    x = sol.x * scale
    n = f.size
    dof = 2 * n - 4
    chi2 = 2.0 * float(sol.cost) / dof
    # in the scaled variables (O(1)): J^T J in SI spans ~40 decades and would lose K to round-off
    cov_j = scale[:, None] * np.linalg.pinv(sol.jac.T @ sol.jac) * scale[None, :]
    se_j = np.sqrt(np.diag(cov_j))

    def refit(idx):
        s = _solve(w[idx], Y[idx], sigma[idx], Y_L[idx], x, scale)
        return s.x * scale, s

    se_b = None
    if bootstrap:
        L = v.integer_at_least("block", block, 1) if block is not None else max(5, n // 20)
        L = min(L, n)
        se_b = np.std([refit(_blocks(n, L, rng))[0] for _ in range(bootstrap)], axis=0, ddof=1)
    spread = None
    if subbands > 1 and n // subbands >= 8:
        fits = [refit(p) for p in np.array_split(np.arange(n), subbands)]
        est = np.array([a for a, _ in fits])
        # the sub-bands' own noise: what their spread would be without model error
        own = np.array([np.diag(scale[:, None] * np.linalg.pinv(s.jac.T @ s.jac) * scale[None, :]) for _, s in fits])
        spread = np.sqrt(np.maximum(np.var(est, axis=0, ddof=1) - np.mean(own, axis=0), 0.0))
    se = se_j * math.sqrt(max(1.0, chi2))
    how = f"Jacobian covariance scaled by sqrt(max(1, chi2_reduced)) (chi2_reduced {chi2:.3g})"
    if se_b is not None:
        se = np.maximum(se, se_b)
        how += f", or the block bootstrap ({bootstrap} resamples) where larger"
    if chi2 > CHI2_MODEL_ERROR and spread is not None:
        se = np.maximum(se, spread)
        how += (
            f"; model error dominates (chi2_reduced > {CHI2_MODEL_ERROR:g}): or the sub-bands' spread beyond their "
            "own noise where larger"
        )
    d = np.where(se_j > 0, se / np.where(se_j > 0, se_j, 1.0), 0.0)
    cov = cov_j * d[:, None] * d[None, :]
    Y_fit = _model(w, Y_L, *x)
    rms = float(np.sqrt(np.mean(np.abs(Y_fit / Y - 1.0) ** 2)))
    vchi2: dict = {}
    for name, em in (variants or {}).items():
        if not isinstance(em, Electromechanics):
            raise TypeError(f"variants[{name!r}] must be an Electromechanics; got {em!r}")
        Y0 = em.source_admittance(f, Y_L)
        a = w * em.capacitance_blocked / sigma  # d(residual)/d(tan_delta): real
        r = (Y - Y0) / sigma
        td = float(np.sum(a * r.real) / np.sum(a * a))
        vchi2[str(name)] = float(np.sum(np.abs(r - a * td) ** 2) / (2 * n - 1))
    closest = min(vchi2, key=vchi2.get) if vchi2 else None
    return PlateFit(
        capacitance_blocked=float(x[0]),
        tan_delta=float(x[1]),
        gamma=float(x[2]),
        stiffness=float(x[3]),
        stderr=v.readonly(se),
        covariance=v.readonly(cov),
        stderr_jacobian=v.readonly(se_j),
        stderr_bootstrap=None if se_b is None else v.readonly(se_b),
        spread_subbands=None if spread is None else v.readonly(spread),
        uncertainty=how,
        chi2_reduced=chi2,
        rms_relative_residual=rms,
        n_points=n,
        noise=noise,
        variant_chi2=types.MappingProxyType(vchi2),
        closest_variant=closest,
        f=v.readonly(f),
        Y=v.readonly(Y),
        Y_model=v.readonly(Y_fit),
    )


def identify_patch(
    meas: MeasuredAdmittance,
    plate,
    patch,
    *,
    mobility="infinite",
    mobility_options: dict | None = None,
    **kwargs,
) -> PlateFit:
    """:func:`fit_plate_model` for a patch on a plate, each of :data:`~shuntcircuit.transducer.piezo.MODEL_VARIANTS`
    ranked by its chi^2.

    Parameters
    ----------
    meas : MeasuredAdmittance
        The patch's (pre-processed) measurement.
    plate : shuntcircuit.mechanics.plate.Plate
        The host plate.
    patch : shuntcircuit.transducer.piezo.Patch
        The bonded patch (footprint, material, thickness).
    mobility : {"infinite", "ensemble", "finite"} or callable
        The line-moment mobility the fit uses
        (:func:`shuntcircuit.transducer.target.line_moment_mobility`); default the infinite plate's.
    mobility_options : dict, optional
        Passed to that mobility model.
    **kwargs
        Passed to :func:`fit_plate_model` (``sigma_rel``, ``bootstrap``, ``block``, ``subbands``, ``seed``,
        ``start``).

    Returns
    -------
    PlateFit
        With ``variant_chi2`` over the model variants and ``closest_variant``.
    """
    from shuntcircuit.transducer.target import line_moment_mobility

    meas = _check_meas(meas, 4)
    Y_L = line_moment_mobility(plate, patch, meas.f, mobility, mobility_options=mobility_options)
    variants = {name: patch.electromechanics(plate, **kw) for name, kw in MODEL_VARIANTS}
    return fit_plate_model(meas, Y_L, variants=variants, **kwargs)


# ------------------------------------------------------------------------------------------ modal fit


@dataclass(frozen=True)
class Mode:
    """One mode of the model-free fit: ``s C_inf k2 w^2 / (s^2 + 2 zeta w s + w^2)``, ``w = 2 pi f_Hz``.

    Attributes
    ----------
    f_Hz, zeta, k2 : float
        Natural frequency (Hz), damping ratio (1) and coupling ``k^2`` (1, the share of ``C_inf`` it adds
        below the mode).
    f_Hz_stderr, zeta_stderr, k2_stderr : float
        Their standard errors (0 when not estimated).
    peak_picking_misleading : bool
        ``k2 < 4 zeta``: the coupling split is below the half-power bandwidth.
    """

    f_Hz: float
    zeta: float
    k2: float
    f_Hz_stderr: float = 0.0
    zeta_stderr: float = 0.0
    k2_stderr: float = 0.0
    peak_picking_misleading: bool = False

    def as_dict(self) -> dict:
        """JSON-ready fields."""
        return {
            "f_Hz": self.f_Hz,
            "zeta": self.zeta,
            "k2": self.k2,
            "f_Hz_stderr": self.f_Hz_stderr,
            "zeta_stderr": self.zeta_stderr,
            "k2_stderr": self.k2_stderr,
            "peak_picking_misleading": self.peak_picking_misleading,
        }


def modal_admittance(f, C_inf: float, tan_delta: float, modes) -> np.ndarray:
    """``Y = s C_inf (1 - j tan_delta) + sum_i s C_inf k_i^2 w_i^2 / (s^2 + 2 zeta_i w_i s + w_i^2)``, S.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (> 0).
    C_inf : float
        Capacitance above the modes, F.
    tan_delta : float
        Dielectric loss tangent.
    modes : iterable of Mode or of (f_Hz, zeta, k2)
        The modes.

    Returns
    -------
    ndarray of complex
    """
    f = v.frequency(f)
    s = 2j * np.pi * f
    Y = s * C_inf * (1.0 - 1j * tan_delta)
    for m in modes:
        f0, z, k2 = (m.f_Hz, m.zeta, m.k2) if isinstance(m, Mode) else m
        w0 = 2.0 * np.pi * f0
        Y = Y + s * C_inf * k2 * w0**2 / (s * s + 2.0 * z * w0 * s + w0**2)
    return Y


@dataclass(frozen=True, eq=False)
class ModalFit:
    """The model-free modal fit (:func:`fit_modal`).

    Attributes
    ----------
    C_inf, tan_delta : float
        Capacitance above the modes (F) and loss tangent.
    C_inf_stderr, tan_delta_stderr : float
        Their standard errors.
    modes : tuple of Mode
        By frequency.
    covariance : ndarray
        Of ``(C_inf, tan_delta, f_1, zeta_1, k2_1, f_2, ...)`` (SI), scaled by ``max(1, chi2_reduced)``.
    chi2_reduced, rms_relative_residual : float
        As :class:`PlateFit`.
    spread_methods : ndarray or None
        With ``chi2_reduced >`` :data:`CHI2_MODEL_ERROR` (model error dominates), per parameter (the covariance's
        order) the largest departure of a refit with one mode more or without the band's lowest or highest
        tenth; every standard error is then at least that. None otherwise.
    n_points : int
    noise : str
    start : str
        How the poles were started.
    warnings : tuple of str
        The peak-picking warnings issued.
    f, Y, Y_model : ndarray
    """

    C_inf: float
    tan_delta: float
    C_inf_stderr: float
    tan_delta_stderr: float
    modes: tuple
    covariance: np.ndarray
    chi2_reduced: float
    rms_relative_residual: float
    n_points: int
    noise: str
    start: str
    warnings: tuple = ()
    f: np.ndarray = field(default_factory=lambda: np.zeros(0))
    Y: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    Y_model: np.ndarray = field(default_factory=lambda: np.zeros(0, complex))
    spread_methods: np.ndarray | None = None

    def as_dict(self) -> dict:
        """JSON-ready values (SI)."""
        return {
            "C_inf": self.C_inf,
            "C_inf_stderr": self.C_inf_stderr,
            "tan_delta": self.tan_delta,
            "tan_delta_stderr": self.tan_delta_stderr,
            "modes": [m.as_dict() for m in self.modes],
            "chi2_reduced": self.chi2_reduced,
            "rms_relative_residual": self.rms_relative_residual,
            "n_points": self.n_points,
            "noise": self.noise,
            "start": self.start,
            "warnings": list(self.warnings),
            "spread_methods": None if self.spread_methods is None else self.spread_methods.tolist(),
        }


def _vf_poles(f, Y, n_cmplx: int) -> np.ndarray:
    """Complex poles (upper half-plane) of a vector fit of ``Y`` with ``n_cmplx`` pole pairs (scikit-rf)."""
    import skrf
    from skrf.vectorFitting import VectorFitting

    nw = skrf.Network(frequency=skrf.Frequency.from_f(f, unit="hz"), s=skrf.network.y2s(Y[:, None, None], z0=50.0))
    vf = VectorFitting(nw)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its convergence notes; the fit is judged by our own chi^2
        vf.vector_fit(
            n_poles_real=0,
            n_poles_cmplx=n_cmplx,
            parameter_type="y",
            fit_constant=True,
            fit_proportional=True,
            init_pole_spacing="log",
        )
    p = np.asarray(vf.poles, dtype=complex)
    return p[p.imag > 0]


def _modal_linear(s, Y, sigma, poles):
    """Given the modes' ``(w_i, zeta_i)``, the linear unknowns ``(C, C tan_delta, C k_i^2)`` and the cost."""
    cols = [s, -1j * s]  # s C + (-j s) (C tan_delta)
    for w0, z in poles:
        cols.append(s * w0**2 / (s * s + 2.0 * z * w0 * s + w0**2))
    A = np.stack(cols, axis=1) / sigma[:, None]
    Ar = np.concatenate([A.real, A.imag])
    b = _stacked(Y / sigma)
    a, *_ = np.linalg.lstsq(Ar, b, rcond=None)
    return a, float(np.sum((Ar @ a - b) ** 2))


def fit_modal(
    meas: MeasuredAdmittance,
    n_modes: int | None = None,
    *,
    max_modes: int = 8,
    sigma_rel: float | None = None,
    warn: bool = True,
) -> ModalFit:
    """Model-free fit of ``C_inf``, ``tan_delta`` and per mode ``f_i``, ``zeta_i``, ``k_i^2`` (any structure).

    Poles: scikit-rf's vector fitting (:class:`skrf.vectorFitting.VectorFitting`) of ``Y`` with two pole
    pairs more than the modes sought (the loss ``w C tan_delta`` is not rational in ``s``; the spare pairs
    take it), of which the in-band lightly damped ones (``zeta < 0.5``) are candidates, ranked by their peak
    ``k^2 / (2 zeta)``. Given the poles the model is linear in ``C_inf``, ``C_inf tan_delta`` and
    ``C_inf k_i^2``; with ``n_modes=None`` the number of modes minimises ``chi^2 + p ln(2 n)`` (BIC) over
    0 to ``max_modes``. Then all parameters are polished by weighted least squares. Where model error dominates
    (``chi2_reduced >`` :data:`CHI2_MODEL_ERROR`) every standard error is at least the spread over refits with
    one mode more and on the band without its lowest or highest tenth (:attr:`ModalFit.spread_methods`).

    Parameters
    ----------
    meas : MeasuredAdmittance
        The (pre-processed) measurement.
    n_modes : int or None
        Number of modes; None chooses it (see above).
    max_modes : int
        Most modes tried when ``n_modes`` is None.
    sigma_rel : float, optional
        As :func:`fit_plate_model`.
    warn : bool
        Issue :class:`PeakPickingWarning` for each mode with ``k2 < 4 zeta``.

    Returns
    -------
    ModalFit

    Raises
    ------
    ValueError
        Bad arguments, too few points, or fewer lightly damped poles in the band than ``n_modes``.
    """
    meas = _check_meas(meas, 2)
    f = np.asarray(meas.f)
    s = 2j * np.pi * f
    Y = np.asarray(meas.Y)
    sigma, noise = _sigma(meas, sigma_rel)
    fit = _modal_polished(f, s, Y, sigma, n_modes, v.integer_at_least("max_modes", max_modes, 0))
    C, td, ms, se, cov, chi2, start = fit
    spread = None
    if chi2 > CHI2_MODEL_ERROR and ms:
        # model error dominates: the covariance says little, so the uncertainty is also the spread over methods
        spread = _modal_spread(f, s, Y, sigma, fit)
        se = np.maximum(se, spread)
    modes, notes = [], []
    for i, (fi, zi, k2) in enumerate(ms):
        bad = bool(k2 < 4.0 * zi)
        modes.append(Mode(float(fi), float(zi), float(k2), *map(float, se[2 + 3 * i : 5 + 3 * i]), bad))
        if bad:
            notes.append(
                f"mode at {fi:.6g} Hz: its coupling split (about f k^2 / 2 = {fi * k2 / 2:.3g} Hz) is below its "
                f"half-power bandwidth (2 zeta f = {2 * zi * fi:.3g} Hz): k^2 from the resonance/antiresonance "
                "pair (peak-picking) would misstate it; use the fitted k^2"
            )
    if warn:
        for note in notes:
            warnings.warn(PeakPickingWarning(note), stacklevel=2)
    order = np.argsort([m.f_Hz for m in modes])
    Y_fit = modal_admittance(f, C, td, modes)
    return ModalFit(
        C_inf=float(C),
        tan_delta=float(td),
        C_inf_stderr=float(se[0]),
        tan_delta_stderr=float(se[1]),
        modes=tuple(modes[i] for i in order),
        covariance=v.readonly(cov),
        chi2_reduced=chi2,
        rms_relative_residual=float(np.sqrt(np.mean(np.abs(Y_fit / Y - 1.0) ** 2))),
        n_points=f.size,
        noise=noise,
        start=start,
        warnings=tuple(notes),
        f=v.readonly(f),
        Y=v.readonly(Y),
        Y_model=v.readonly(Y_fit),
        spread_methods=None if spread is None else v.readonly(spread),
    )


def _modal_spread(f, s, Y, sigma, fit) -> np.ndarray:
    """Per parameter of ``fit`` (as its covariance), the largest departure of the same parameters fitted another
    way: one mode more (the spare pole pair takes what the model lacks), and the band without its lowest or its
    highest tenth (where that keeps every mode inside); each alternative's modes matched to ``fit``'s by
    frequency."""
    C, td, ms, *_ = fit
    main = np.array([C, td] + [x for m in ms for x in m])
    n, f_modes = len(ms), np.array([m[0] for m in ms])
    alts = []
    try:
        alts.append(_modal_polished(f, s, Y, sigma, n + 1, n + 1))
    except ValueError:  # vector fitting found no further lightly damped pole pair: no such alternative
        pass
    cut = max(f.size // 10, 1)
    for keep in (slice(cut, None), slice(None, -cut)):
        fk = f[keep]
        if f.size - cut > 2 + 3 * n and fk[0] < f_modes.min() and f_modes.max() < fk[-1]:
            try:
                alts.append(_modal_polished(fk, s[keep], Y[keep], sigma[keep], n, n))
            except ValueError:
                pass
    spread = np.zeros(main.size)
    for aC, atd, ams, *_ in alts:
        af = np.array([m[0] for m in ams])
        x = [aC, atd]
        for fi in f_modes:
            x += list(ams[int(np.argmin(np.abs(af - fi)))])
        spread = np.maximum(spread, np.abs(np.array(x) - main))
    return spread


def _modal_polished(f, s, Y, sigma, n_modes: int | None, max_modes: int) -> tuple:
    """The modal fit's poles (vector fitting), mode count and weighted least-squares polish: ``(C_inf,
    tan_delta, [(f_i, zeta_i, k2_i)], stderr, covariance, chi2_reduced, start)``."""
    if n_modes is not None:
        n_modes = v.integer_at_least("n_modes", n_modes, 0)
        max_modes = n_modes
    start = "none (no mode)"
    cands: list = []
    if max_modes:
        start = "scikit-rf vector fitting (poles), linear least squares (C_inf, tan_delta, k^2)"
        p = _vf_poles(f, Y, max_modes + 2)
        w0 = np.abs(p)
        z = -p.real / w0
        ok = (z > 0) & (z < 0.5) & (w0 >= s[0].imag) & (w0 <= s[-1].imag)
        cands = [(float(a), float(b)) for a, b in zip(w0[ok], z[ok], strict=True)]
        if cands:
            a, _ = _modal_linear(s, Y, sigma, cands)
            peak = np.abs(a[2:] / a[0]) / (2.0 * np.array([c[1] for c in cands]))
            cands = [cands[i] for i in np.argsort(-peak)]
        if n_modes is not None and len(cands) < n_modes:
            raise ValueError(
                f"vector fitting found {len(cands)} lightly damped pole pair(s) in the band "
                f"{f[0]:.6g} to {f[-1]:.6g} Hz; asked for {n_modes} modes (widen the band or ask for fewer)"
            )
    n2 = 2 * f.size
    if n_modes is None:
        scores = []
        for k in range(min(max_modes, len(cands)) + 1):
            _, cost = _modal_linear(s, Y, sigma, cands[:k])
            scores.append(cost + (2 + 3 * k) * math.log(n2))
        n_modes = int(np.argmin(scores))
    poles = sorted(cands[:n_modes])
    a, _ = _modal_linear(s, Y, sigma, poles)
    C0 = float(a[0]) if a[0] > 0 else float(np.median(np.abs(Y / s)))
    x0 = [C0, float(a[1]) / C0]
    for (w0, z), c in zip(poles, a[2:], strict=True):
        x0 += [w0 / (2.0 * np.pi), z, max(float(c) / C0, 1e-9)]
    x0 = np.array(x0)
    scale = np.abs(x0) + np.array([0, 0.01] + [0, 0, 0] * n_modes)
    scale[scale == 0] = 1.0

    def unpack(x):
        x = x * scale
        return x[0], x[1], [tuple(x[2 + 3 * i : 5 + 3 * i]) for i in range(n_modes)]

    def res(x):
        C, td, ms = unpack(x)
        return _stacked((modal_admittance(f, C, td, ms) - Y) / sigma)

    lo = np.array([1e-9 * C0, -np.inf] + [f[0] * 0.5, 1e-6, 0.0] * n_modes) / scale
    hi = np.array([np.inf, np.inf] + [f[-1] * 2.0, 5.0, np.inf] * n_modes) / scale
    sol = least_squares(res, np.clip(x0 / scale, lo, hi), bounds=(lo, hi), x_scale="jac")
    C, td, ms = unpack(sol.x)
    dof = max(n2 - (2 + 3 * n_modes), 1)
    chi2 = 2.0 * float(sol.cost) / dof
    cov = scale[:, None] * np.linalg.pinv(sol.jac.T @ sol.jac) * scale[None, :] * max(1.0, chi2)
    se = np.sqrt(np.diag(cov))
    return C, td, ms, se, cov, chi2, start
