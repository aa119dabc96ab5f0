"""Hybrid FE/SEA energy ratio of a reverberant plate with N deterministic controllers (the paper's Eqs. 2-6).

Here: the controller's loss term of Eq. (3) (:func:`controller_loss`, maximal at the conjugate match of
Eqs. 4-5) and the energy ratio it gives with ``N`` non-interacting controllers,

    E0 / Ec = 1 + eff N / (2 pi MOF(f)),      MOF = n(omega) omega eta   (Eq. 1),

Eq. (6) for ``eff = 1`` (:func:`energy_ratio_bound`), with an absorbed-power efficiency ``eff``
(:func:`energy_ratio`; ``eff`` from :func:`shuntcircuit.transducer.target.absorbed_power_efficiency`), and
with the simply supported plate's modal density instead of the asymptotic one (:func:`energy_ratio_eq6`,
what the virtual experiment compares with). The plate's electrical loading of a patch and the Eq. (22)
target are in :mod:`shuntcircuit.transducer.target`.

SI units (Hz, s/rad); ratios dimensionless. Derivation and the reading of Eqs. (4)-(5) in
``docs/target.md``.
"""

from __future__ import annotations

import math

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.plate import Plate, modal_density_simply_supported

__all__ = [
    "controller_loss",
    "energy_ratio_bound",
    "energy_ratio",
    "energy_ratio_eq6",
    "energy_ratio_db",
]


def controller_loss(D_d, D_dir, matrix: bool = False) -> np.ndarray:
    """The controller's loss term of Eq. (3), ``omega eta_d n`` (dimensionless).

    ``(2/pi) sum_rs Im(D_d)_rs (D_tot^-1 Im(D_dir) D_tot^-H)_rs`` with ``D_tot = D_d + D_dir``
    (Langley & Bremner 1999; Muthalif & Langley 2012).

    Parameters
    ----------
    D_d, D_dir : complex scalar/array, or (..., n, n) arrays with ``matrix=True``
        Dynamic stiffness of the deterministic controller and direct-field dynamic stiffness of the
        non-deterministic subsystem at the connection (symmetric matrices; ``Im`` is taken elementwise), in
        any consistent unit (e.g. N/m). Broadcast against each other (e.g. over frequency).
    matrix : bool
        Treat the last two axes as ``n x n`` matrices (``n`` coupling coordinates).

    Returns
    -------
    ndarray
        The loss term, dimensionless.

    Raises
    ------
    ValueError
        With ``matrix=True``, arrays that are not square matrices of the same size.

    Notes
    -----
    Scalar case: ``(2/pi) Im(D_d) Im(D_dir) / |D_d + D_dir|^2``, maximal (``= 1/(2 pi)``) at
    ``D_d = -conj(D_dir)`` -- the paper's Eqs. (4)-(5) -- i.e. impedance conjugate matching
    ``Z_d = conj(Z_dir)``, since ``D = j omega Z``. With ``n`` coupling coordinates the maximum is
    ``n / (2 pi)``.
    """
    D_d = np.asarray(D_d, dtype=complex)
    D_dir = np.asarray(D_dir, dtype=complex)
    if not matrix:
        return (2.0 / np.pi) * D_d.imag * D_dir.imag / np.abs(D_d + D_dir) ** 2
    if D_d.ndim < 2 or D_dir.ndim < 2 or D_d.shape[-2:] != D_dir.shape[-2:] or D_d.shape[-1] != D_d.shape[-2]:
        raise ValueError(
            f"with matrix=True, D_d and D_dir must be (..., n, n) square arrays of the same n; "
            f"got shapes {D_d.shape} and {D_dir.shape}"
        )
    D_tot = D_d + D_dir
    inv = np.linalg.inv(D_tot)
    T = inv @ D_dir.imag @ np.conj(np.swapaxes(inv, -1, -2))
    return (2.0 / np.pi) * np.sum(D_d.imag * T, axis=(-2, -1)).real


def _count(N) -> np.ndarray:
    N = np.asarray(N, dtype=float)
    if not np.all(np.isfinite(N)) or np.any(N < 0):
        raise ValueError(f"N (number of controllers) must be finite and >= 0; got {N!r}")
    return N


def energy_ratio_bound(plate: Plate, f, N) -> np.ndarray:
    """Eq. (6): ``E0 / Ec = 1 + N / (2 pi MOF(f))`` for ``N`` optimal, non-interacting controllers.

    Parameters
    ----------
    plate : Plate
        Damped plate (``eta > 0``).
    f : float or array_like
        Frequency, Hz (> 0).
    N : float or array_like
        Number of controllers (>= 0); broadcast against ``f``.

    Returns
    -------
    ndarray
        ``E0 / Ec`` (dimensionless); ``MOF = n(omega) omega eta`` (Eq. 1, ``n`` per rad/s).

    Raises
    ------
    TypeError, ValueError
        As :func:`energy_ratio`.
    """
    return energy_ratio(plate, f, N, 1.0)


def energy_ratio(plate: Plate, f, N, eff=1.0) -> np.ndarray:
    """``E0 / Ec = 1 + eff N / (2 pi MOF(f))`` for ``N`` controllers of absorbed-power efficiency ``eff``.

    Parameters
    ----------
    plate : Plate
        Damped plate (``eta > 0``).
    f : float or array_like
        Frequency, Hz (> 0).
    N : float or array_like
        Number of controllers (>= 0).
    eff : float or array_like
        Absorbed-power efficiency (<= 1; in [0, 1] for a passive shunt; broadcast over ``f``), from
        :func:`shuntcircuit.transducer.target.absorbed_power_efficiency`.

    Returns
    -------
    ndarray
        ``E0 / Ec`` (dimensionless).

    Raises
    ------
    TypeError
        ``plate`` is not a :class:`Plate`.
    ValueError
        ``plate.eta == 0``, ``f`` not a valid frequency (non-empty, finite, > 0 Hz), a negative or
        non-finite ``N``, or ``eff > 1``.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    if plate.eta <= 0:
        raise ValueError(f"plate.eta must be > 0 for a finite uncontrolled energy; got eta={plate.eta!r}")
    mof = plate.modal_overlap(f)
    N = _count(N)
    eff = np.asarray(eff, dtype=float)
    if not np.all(np.isfinite(eff)) or np.any(eff > 1.0 + 1e-12):
        raise ValueError(f"eff must be finite and <= 1 (1 = conjugate match); got max {np.max(eff)!r}")
    return 1.0 + eff * N / (2.0 * np.pi * mof)


def energy_ratio_eq6(plate: Plate, f, N: int, efficiency=1.0, modal_density: str = "asymptotic") -> np.ndarray:
    """``E0/Ec = 1 + eff N / (2 pi omega eta n)`` with a chosen modal density ``n``.

    ``modal_density="asymptotic"`` is the paper's Eq. (6) (for ``eff = 1``), i.e. :func:`energy_ratio`;
    ``"simply_supported"`` uses :func:`shuntcircuit.mechanics.plate.modal_density_simply_supported` (the
    finite plate has fewer modes than the asymptotic count), the reference of the virtual experiment.

    Parameters
    ----------
    plate : Plate
        Damped plate (``eta > 0``).
    f : float or array_like
        Frequency, Hz (> 0).
    N : int
        Number of controllers.
    efficiency : float or array_like
        Absorbed-power efficiency ``eff`` (dimensionless, <= 1), broadcast over ``f``.
    modal_density : {"asymptotic", "simply_supported"}
        Which modal density ``n`` (s/rad) enters the MOF.

    Returns
    -------
    ndarray
        ``E0 / Ec`` (dimensionless), shape of ``f``.

    Raises
    ------
    TypeError, ValueError
        ``f`` is not a valid frequency (non-empty, finite, > 0 Hz); unknown ``modal_density``; for
        "asymptotic", as :func:`energy_ratio`.
    """
    f = v.frequency(f)
    if modal_density == "asymptotic":
        return energy_ratio(plate, f, N, efficiency)
    if modal_density == "simply_supported":
        mof = modal_density_simply_supported(plate, f) * 2.0 * math.pi * f * plate.eta
    else:
        raise ValueError(f"modal_density must be 'asymptotic' or 'simply_supported'; got {modal_density!r}")
    return 1.0 + np.asarray(efficiency) * N / (2.0 * math.pi * mof)


def energy_ratio_db(ratio) -> np.ndarray:
    """``10 log10(E0 / Ec)``, dB.

    Parameters
    ----------
    ratio : float or array_like
        Energy ratio ``E0 / Ec`` (> 0, dimensionless).

    Returns
    -------
    ndarray
        The ratio in dB.
    """
    return 10.0 * np.log10(np.asarray(ratio, dtype=float))
