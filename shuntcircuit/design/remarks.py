"""Why a result is suspect: patches near a plate edge, fitted elements the target does not determine, a low
fraction of the Eq. (6) reduction.
"""

from __future__ import annotations

import warnings

import numpy as np

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.results import Remark, SuspectResultWarning, Targets


def edge_remarks(config: DesignConfig, targets: Targets) -> list[Remark]:
    """Patches closer to a plate edge than one bending wavelength at the fit band's lowest frequency.

    There the infinite-plate mobility (the paper's target, ``fit.target = "infinite"``) misses the
    reflections from the edge; ``fit.target = "ensemble"`` uses the finite plates.

    Parameters
    ----------
    config : DesignConfig
        Plate and ``fit.target``.
    targets : Targets
        From :func:`compute_targets` (patches and fit band, Hz).

    Returns
    -------
    list of Remark
        One per patch nearer than a wavelength (its value: the distance in wavelengths).

    Warns
    -----
    SuspectResultWarning
        Once per such patch, with the remark.
    """
    plate = config.plate
    f_lo = targets.band[0]
    lam = 2 * np.pi / float(plate.wavenumber(f_lo, damped=False))
    out = []
    for name, p in zip(targets.names, targets.patches, strict=True):
        g = p.geometry
        dist = min(g.x1, plate.Lx - g.x2, g.y1, plate.Ly - g.y2)
        if dist >= lam:
            continue
        text = (
            f"{dist * 1e3:.1f} mm from a plate edge, {dist / lam:.2f} bending wavelengths at the fit "
            f"band's lowest frequency {f_lo:.1f} Hz (wavelength {lam * 1e3:.0f} mm): "
            + (
                'the infinite-plate target is poor there (fit.target = "ensemble" uses the finite plates)'
                if config.fit.target == "infinite"
                else "the infinite-plate figures of merit (Eq. 6 fraction, efficiency) are poor there"
            )
        )
        remark = Remark((name,), "near an edge", text, dist / lam)
        warnings.warn(remark.text, SuspectResultWarning, stacklevel=3)
        out.append(remark)
    return out


_UNITS = {"R": "ohm", "L": "H", "C": "F"}


def fit_remarks(names, fits) -> list[Remark]:
    """Fitted elements the target does not determine (a degenerate fit: the element went towards an open
    or a short), per patch, with their values.

    Parameters
    ----------
    names : sequence of str
        Patch names.
    fits : sequence of FitResult
        One per patch (its ``undetermined``, ``tidied`` and ``values``).

    Returns
    -------
    list of Remark
        One per distinct degenerate fit, naming its patch(es).
    """
    groups: dict = {}  # identical remarks (identical patches) once, naming every patch
    for name, fit in zip(names, fits, strict=True):
        und = tuple(getattr(fit, "undetermined", ()) or ())
        if not und:
            continue
        values = fit.values
        tidied = set(getattr(fit, "tidied", ()) or ())
        parts = []
        for el in und:
            val = values.get(el)
            unit = _UNITS.get(el[:1], "")
            parts.append(
                (f"{el} = {val:.3g} {unit}".rstrip() if val is not None else el)
                + (" (tidied: moved back from its extreme value)" if el in tidied else "")
            )
        body = (
            f"degenerate Eq. (38) fit: the target does not determine {', '.join(parts)} "
            "(the element only tends to an open or a short; its value is arbitrary)"
        )
        groups.setdefault(body, []).append(name)
    return [Remark(tuple(who), "degenerate fit", body) for body, who in groups.items()]


LOW_FRACTION = 0.5  # below this fraction of the Eq. (6) reduction a design gets a remark on why


def low_fraction_remark(fraction: float, band, f_mof2: float, who: str = "the design") -> str | None:
    """Why a design reaches less than :data:`LOW_FRACTION` of the Eq. (6) reduction, or None.

    Parameters
    ----------
    fraction : float
        Band-averaged dB reduction over the Eq. (6) value (dimensionless).
    band : (float, float)
        Fit band, Hz.
    f_mof2 : float
        Frequency at modal overlap factor 2, Hz.
    who : str
        What the fraction belongs to (e.g. ``"P1-P6 recommended design"``).

    Returns
    -------
    str or None
        None at or above :data:`LOW_FRACTION` (or for a non-finite fraction).
    """
    if not np.isfinite(fraction) or fraction >= LOW_FRACTION:
        return None
    lo, hi = float(band[0]), float(band[1])
    head = f"{who} reaches {fraction:.0%}, below half of the Eq. (6) reduction"
    pos = (f_mof2 - lo) / (hi - lo)
    if pos >= 2 / 3:
        return (
            f"{head}: f(MOF = 2) = {f_mof2:.1f} Hz lies in the top third of the fit band {lo:.1f}-{hi:.0f} Hz, "
            "so most of the band is modal (not yet non-deterministic), where Eq. (6) and the target do not hold"
        )
    if hi / lo < 2:
        return (
            f"{head}: the fit band {lo:.1f}-{hi:.0f} Hz is narrow (less than an octave), so its average is "
            "dominated by the MOF = 2 end, where Eq. (6) asks for the most"
        )
    return head


def _fraction_remarks(targets: Targets, fitted, recommended) -> list[Remark]:
    """:func:`low_fraction_remark` per patch (recommended design, or the fit with none), grouped."""
    groups: dict = {}
    for name, fc, rc in zip(targets.names, fitted, recommended, strict=True):
        choice, what = (rc, "recommended design") if rc is not None else (fc, "Eq. (38) fit (no recommendation)")
        key = (what, choice.label, round(float(choice.fraction), 4))
        groups.setdefault(key, []).append(name)
    out = []
    for (what, label, frac), names in groups.items():
        text = low_fraction_remark(frac, targets.band, targets.f_mof2, f"{what} ({label})")
        if text is not None:
            out.append(Remark(tuple(names), "low fraction", text, frac))
    return out
