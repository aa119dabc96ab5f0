"""The plate seen from the patch terminals and the optimal (Eq. 22) shunt.

SI units: Hz, S, ohm, F; time convention ``exp(j omega t)``. Derivations, conventions and the misprints found
in the paper's Eqs. (19), (20) and (22) are in ``docs/target.md``.

Chain, per patch::

    Y_L  (line-moment mobility, m/(N s), mobility package)
    Y_bar = gamma^2 Y_L,eff                      electrical-equivalent plate admittance (Eq. 21, scalar), S
    Y_s   = j omega C_b + Y_bar                  Norton source admittance of the bonded patch, S
    Z_sh  = conj(1 / Y_s) = conj(Z_bar || Z_Cp)  optimal shunt (Eq. 22), ohm

(``C_b``: the paper's blocked ``C_p``, plus the host's membrane part in the default spring model.) ``Y_bar``
and ``Y_s`` come from :class:`shuntcircuit.transducer.piezo.Electromechanics`, here on a chosen mobility
model. Also the absorbed-power efficiency of a shunt on that source (1 at the conjugate match). The energy
ratio ``E0 / Ec`` it buys with ``N`` such controllers (Eqs. 2-6) is in :mod:`shuntcircuit.transducer.sea`.
"""

from __future__ import annotations

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.transducer.piezo import Patch

MOBILITIES = ("infinite", "ensemble", "finite")


def _check_patch(plate: Plate, patch: Patch) -> None:
    if not isinstance(patch, Patch):
        raise TypeError(
            f"patch must be a shuntcircuit.transducer.piezo.Patch (geometry + material + thickness); got "
            f"{type(patch).__name__}"
        )
    patch.check_on(plate)


def line_moment_mobility(
    plate: Plate, patch: Patch, f, mobility="infinite", *, damped: bool = True, mobility_options: dict | None = None
) -> np.ndarray:
    """Line-moment mobility ``Y_L`` (m/(N s)) of the patch footprint on ``plate`` from a chosen model.

    Parameters
    ----------
    plate : Plate
        Host plate.
    patch : Patch
        The bonded patch (its footprint is used; it must lie inside ``plate``).
    f : float or array_like
        Frequency, Hz (> 0).
    mobility : {"infinite", "ensemble", "finite"}, callable or array_like
        ``"infinite"`` (default, the paper's): infinite plate,
        :func:`shuntcircuit.mechanics.mobility.line_moment_mobility_infinite`. ``"ensemble"``: Monte Carlo mean over
        randomised finite plates at the patch's own position (``.mean`` of
        :func:`shuntcircuit.mechanics.mobility.line_moment_mobility_ensemble`; ``mobility_options`` go to it, e.g.
        ``n``, ``seed``). ``"finite"``: one simply supported plate. A callable is called as
        ``mobility(plate, geometry, f)``; an array is taken as ``Y_L`` at ``f`` (broadcast).
    damped : bool
        Passed to the infinite-plate model.
    mobility_options : dict, optional
        Keywords for the chosen model (or the callable).

    Returns
    -------
    ndarray of complex
        ``Y_L``, m/(N s), shape of ``f``.

    Raises
    ------
    TypeError
        ``patch`` is not a :class:`~shuntcircuit.transducer.piezo.Patch` or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, ``f`` is not a valid frequency, unknown model, wrong shape,
        non-finite values, or a non-passive mobility (``Re(Y_L) < 0``: the plate would supply power).
    """
    f = v.frequency(f)
    _check_patch(plate, patch)
    opts = dict(mobility_options or {})
    geom = patch.geometry
    if isinstance(mobility, str):
        from shuntcircuit.mechanics import mobility as mob

        if mobility == "infinite":
            Y = mob.line_moment_mobility_infinite(plate, geom, f, damped=damped, **opts)
        elif mobility == "ensemble":
            Y = mob.line_moment_mobility_ensemble(plate, geom, f, **opts).mean
        elif mobility == "finite":
            Y = mob.line_moment_mobility_finite(plate, geom, f, **opts)
        else:
            raise ValueError(f"mobility must be one of {MOBILITIES}, a callable or an array; got {mobility!r}")
    elif callable(mobility):
        Y = mobility(plate, geom, f, **opts)
    else:
        Y = mobility
    try:
        Y = np.broadcast_to(np.asarray(Y, dtype=complex), f.shape)
    except ValueError as exc:
        raise ValueError(
            f"mobility must give one value per frequency (shape {f.shape}); got shape {np.shape(Y)}"
        ) from exc
    if not np.all(np.isfinite(Y)):
        raise ValueError("mobility Y_L must be finite at every frequency")
    bad = Y.real < -1e-9 * np.abs(Y)
    if np.any(bad):
        i = np.flatnonzero(bad.ravel())[0]
        raise ValueError(
            f"mobility Y_L must be passive (Re(Y_L) >= 0, m/(N s)); got Y_L={Y.ravel()[i]!r} at f={f.ravel()[i]!r} Hz"
        )
    return np.array(Y)


def plate_admittance_electrical(
    plate: Plate,
    patch: Patch,
    f,
    mobility="infinite",
    *,
    model: str = "spring",
    arm: str | None = None,
    alpha: float = 4.0,
    membrane: bool = True,
    damped: bool = True,
    mobility_options: dict | None = None,
) -> np.ndarray:
    """Electrical-equivalent admittance of the plate at the patch terminals, ``Y_bar = gamma^2 Y_L,eff`` (S).

    Eq. (21) in scalar form (uniform line moment on the four edges: the shape-function maps reduce to the
    scalar ``gamma``). ``Re(Y_bar) > 0``: power flows from the terminals into the plate. The patch's own
    capacitance is not included: the source admittance is ``j omega C_b + Y_bar``
    (:func:`source_admittance`, :func:`blocked_capacitance`).

    Parameters
    ----------
    plate, patch : Plate, Patch
        Host plate and bonded patch.
    f : float or array_like
        Frequency, Hz (> 0).
    mobility
        See :func:`line_moment_mobility`.
    model : {"spring", "paper", "pin-force"}
        Electromechanical patch model, see :mod:`shuntcircuit.transducer.piezo` (default ``"spring"``: patch stiffness
        kept, ``Y_L,eff = 1 / (1/Y_L + K/(j omega))``; ``"paper"``: stiffness neglected, may warn
        :class:`~shuntcircuit.transducer.piezo.PatchStiffnessWarning`).
    arm, alpha, membrane
        See :meth:`shuntcircuit.transducer.piezo.Patch.electromechanics`.
    damped, mobility_options
        See :func:`line_moment_mobility`.

    Returns
    -------
    ndarray of complex
        ``Y_bar``, S, shape of ``f``; ``Re > 0``.

    Raises
    ------
    TypeError
        ``patch`` is not a :class:`~shuntcircuit.transducer.piezo.Patch` or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, ``f`` is not a valid frequency (non-empty, finite, > 0 Hz), or the
        mobility is invalid (see :func:`line_moment_mobility`); bad patch-model options.
    """
    Y_L = line_moment_mobility(plate, patch, f, mobility, damped=damped, mobility_options=mobility_options)
    return patch.electrical_admittance(plate, f, Y_L, model=model, arm=arm, alpha=alpha, membrane=membrane)


def blocked_capacitance(
    plate: Plate,
    patch: Patch,
    *,
    model: str = "spring",
    arm: str | None = None,
    alpha: float = 4.0,
    membrane: bool = True,
) -> float:
    """Capacitance ``C_b`` (F) that goes with :func:`plate_admittance_electrical` (host bending blocked).

    The paper's ``C_p`` (:attr:`~shuntcircuit.transducer.piezo.Patch.capacitance_blocked`) for ``model="paper"`` and
    ``"pin-force"`` and for ``membrane=False``; with the default spring model it also holds the host's
    in-plane (membrane) part. This is the capacitance a negative capacitor ``C_n`` should cancel.

    Parameters
    ----------
    plate, patch : Plate, Patch
        Host plate and bonded patch.
    model, arm, alpha, membrane
        See :meth:`shuntcircuit.transducer.piezo.Patch.electromechanics`.

    Returns
    -------
    float
        ``C_b``, F.

    Raises
    ------
    TypeError
        ``patch`` is not a Patch or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, or bad patch-model options.
    """
    _check_patch(plate, patch)
    return patch.electromechanics(plate, model, arm, alpha, membrane).capacitance_blocked


def _model_kwargs(kwargs: dict) -> dict:
    return {k: kwargs[k] for k in ("model", "arm", "alpha", "membrane") if k in kwargs}


def source_admittance(
    plate: Plate,
    patch: Patch,
    f,
    mobility="infinite",
    *,
    model: str = "spring",
    arm: str | None = None,
    alpha: float = 4.0,
    membrane: bool = True,
    damped: bool = True,
    mobility_options: dict | None = None,
) -> np.ndarray:
    """Norton source admittance of the bonded patch, ``Y_s = j omega C_b + Y_bar`` (S).

    :meth:`shuntcircuit.transducer.piezo.Patch.source_admittance` (i.e.
    :meth:`~shuntcircuit.transducer.piezo.Electromechanics.source_admittance`) on the mobility of
    :func:`line_moment_mobility`.

    Parameters
    ----------
    plate, patch : Plate, Patch
        Host plate and bonded patch.
    f : float or array_like
        Frequency, Hz (> 0).
    mobility
        See :func:`line_moment_mobility`.
    model, arm, alpha, membrane, damped, mobility_options
        As :func:`plate_admittance_electrical`.

    Returns
    -------
    ndarray of complex
        ``Y_s`` in S, shape of ``f``.

    Raises
    ------
    TypeError
        ``patch`` is not a :class:`~shuntcircuit.transducer.piezo.Patch` or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, ``f`` is not a valid frequency (non-empty, finite, > 0 Hz), or the
        mobility is invalid (see :func:`line_moment_mobility`); bad patch-model options.
    """
    f = v.frequency(f)
    Y_L = line_moment_mobility(plate, patch, f, mobility, damped=damped, mobility_options=mobility_options)
    return patch.source_admittance(plate, f, Y_L, model=model, arm=arm, alpha=alpha, membrane=membrane)


def conjugate_target(f, Y_bar, Cp: float) -> np.ndarray:
    """``Z_sh = conj(Z_bar || Z_Cp) = conj(1 / (Y_bar + j omega C_p))`` (ohm), Eq. (22) from its definition.

    Parameters
    ----------
    f : float or array_like
        Frequency, Hz (> 0).
    Y_bar : complex or array_like
        Plate admittance at the terminals, S, broadcast to ``f``.
    Cp : float
        Capacitance of the patch in parallel, F (> 0).

    Returns
    -------
    ndarray of complex
        ``Z_sh``, ohm.

    Raises
    ------
    TypeError, ValueError
        ``f`` is not a valid frequency (non-empty, finite, > 0 Hz) or ``Cp`` is not finite and > 0.
    """
    f = v.frequency(f)
    Cp = v.positive("Cp", Cp, "F")
    return np.conj(1.0 / (np.asarray(Y_bar, dtype=complex) + 2j * np.pi * f * Cp))


def optimal_shunt_impedance(plate: Plate, patch: Patch, f, mobility="infinite", **kwargs) -> np.ndarray:
    """Optimal shunt impedance of one patch, Eq. (22): ``conj(Z_bar || Z_Cp)`` (ohm).

    ``mobility="infinite"`` (default) is the paper's target; ``"ensemble"`` takes the finite-plate Monte
    Carlo mean at the patch's own position (edge proximity matters there). Other keywords as
    :func:`plate_admittance_electrical`. ``C_p`` is :func:`blocked_capacitance` (the paper's ``C_p`` for
    ``model="paper"``). The result does not depend on how ``C_b`` and ``Y_bar`` split ``Y_s``.

    Parameters
    ----------
    plate, patch : Plate, Patch
        Host plate and bonded patch.
    f : float or array_like
        Frequency, Hz (> 0).
    mobility
        See :func:`line_moment_mobility`.
    **kwargs
        As :func:`plate_admittance_electrical`.

    Returns
    -------
    ndarray of complex
        ``Z_sh``, ohm, shape of ``f``.

    Raises
    ------
    TypeError
        ``patch`` is not a :class:`~shuntcircuit.transducer.piezo.Patch` or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, ``f`` is not a valid frequency (non-empty, finite, > 0 Hz), or the
        mobility is invalid (see :func:`line_moment_mobility`); bad patch-model options.
    """
    Y_bar = plate_admittance_electrical(plate, patch, f, mobility, **kwargs)
    return conjugate_target(f, Y_bar, blocked_capacitance(plate, patch, **_model_kwargs(kwargs)))


def absorbed_power_efficiency(Y_source, Y_shunt) -> np.ndarray:
    """Fraction of the available power a shunt absorbs: ``4 Re(Y_s) Re(Y_sh) / |Y_s + Y_sh|^2``.

    The patch is a Norton source (current ``I``, admittance ``Y_s = j omega C_p + Y_bar``, S); the available
    power ``|I|^2 / (8 Re Y_s)`` is reached at ``Y_sh = conj(Y_s)`` (``eff = 1``). Negative values mean the
    shunt supplies power (active). It is also the ratio of the Eq. (3) loss to its maximum ``1/(2 pi)``.

    Parameters
    ----------
    Y_source : complex or array_like
        Source admittance ``Y_s``, S (``Re > 0``).
    Y_shunt : complex or array_like
        Shunt admittance ``Y_sh``, S, broadcast against ``Y_source``.

    Returns
    -------
    ndarray
        Efficiency (dimensionless, <= 1; 1 at the conjugate match).

    Raises
    ------
    ValueError
        ``Re(Y_source) <= 0`` somewhere.
    """
    Ys = np.asarray(Y_source, dtype=complex)
    Ysh = np.asarray(Y_shunt, dtype=complex)
    if np.any(Ys.real <= 0):
        raise ValueError(
            f"Y_source must have Re(Y_s) > 0 (S): the plate must absorb power; got min Re={np.min(Ys.real)!r}"
        )
    return 4.0 * Ys.real * Ysh.real / np.abs(Ys + Ysh) ** 2


def shunt_efficiency(plate: Plate, patch: Patch, f, shunt, mobility="infinite", **kwargs) -> np.ndarray:
    """:func:`absorbed_power_efficiency` of a shunt on ``patch``.

    Parameters
    ----------
    plate, patch : Plate, Patch
        Host plate and bonded patch.
    f : float or array_like
        Frequency, Hz (> 0).
    shunt : OnePort or array_like
        An object with ``.impedance(f)`` (e.g. a :class:`shuntcircuit.circuits.oneport.OnePort`) or an array
        of shunt impedances (ohm) at ``f``.
    mobility
        See :func:`line_moment_mobility`.
    **kwargs
        As :func:`plate_admittance_electrical`.

    Returns
    -------
    ndarray
        Efficiency per frequency (dimensionless, <= 1).

    Raises
    ------
    TypeError
        ``patch`` is not a :class:`~shuntcircuit.transducer.piezo.Patch` or ``plate`` not a Plate.
    ValueError
        The patch is not inside the plate, ``f`` is not a valid frequency (non-empty, finite, > 0 Hz), or the
        mobility is invalid (see :func:`line_moment_mobility`); bad patch-model options.
    """
    f = v.frequency(f)
    Z = shunt.impedance(f) if hasattr(shunt, "impedance") else np.asarray(shunt, dtype=complex)
    return absorbed_power_efficiency(source_admittance(plate, patch, f, mobility, **kwargs), 1.0 / Z)


__all__ = [
    "line_moment_mobility",
    "plate_admittance_electrical",
    "blocked_capacitance",
    "source_admittance",
    "conjugate_target",
    "optimal_shunt_impedance",
    "absorbed_power_efficiency",
    "shunt_efficiency",
]
