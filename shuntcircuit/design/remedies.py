"""What would change a rejection (:func:`remedy`): for each check that rejected a richer family, the input that
decides it and, where the evidence gives a number, how far it must move. Estimates from the evidence of the
check itself (the drift range it holds, the growth rate it found), stated as such. SI units; drifts relative.
"""

from __future__ import annotations

import math

__all__ = ["remedy", "ETA_PLAUSIBLE"]

#: the largest plate loss factor a remedy proposes (heavily damped sandwich or viscoelastic-coated panels reach
#: a few tenths); beyond it the plate's damping is no remedy
ETA_PLAUSIBLE = 0.3


def remedy(
    check: str,
    config,
    *,
    drift_range=None,
    growth: float | None = None,
    growth_hz: float | None = None,
    clips: bool = False,
    n_patches: int = 1,
) -> str:
    """One sentence: what would let a design rejected by ``check`` pass.

    Parameters
    ----------
    check : str
        A key of :data:`~shuntcircuit.design.results.REJECTION_CHECKS`.
    config : DesignConfig
        The job's configuration (the drift, margin, plate damping, excitation it held the design to).
    drift_range : (float, float) or None
        The relative ``C_b`` drift range the design holds, where that decided.
    growth : float, optional
        The largest closed-loop real part found, 1/s (> 0: a growing mode).
    growth_hz : float, optional
        That pole's frequency, Hz (unknown: the plate's fundamental, which gives the largest damping needed).
    clips : bool
        The built circuit clips at the stated level.
    n_patches : int
        Patches on the plate (an all-patches check: fewer patches couple less).

    Returns
    -------
    str
        Empty when nothing is known to change it.
    """
    st, plate = config.stability, config.plate
    need = st.required_drift + st.drift_margin
    parts = []
    if clips:
        parts.append(
            "a lower [excitation] velocity_rms (the largest level it holds is in the summary) or a higher "
            "[opamp] supply"
        )
    if drift_range is not None:
        lo, hi = drift_range
        holds = min(-lo, hi) - st.drift_margin
        if holds > 0 and holds < st.required_drift:
            parts.append(
                f"a narrower drift: it holds about +/-{holds:.2%} ([stability] drift, now +/-{st.required_drift:.0%}; "
                "a smaller temperature range, the drift compensation, or a measured patch, whose identified C_b "
                "narrows what the checks must cover)"
            )
        elif holds <= 0:
            parts.append(
                f"it does not hold its own nominal C_b with the margin (range {lo:+.2%}..{hi:+.2%}): a measured "
                "patch (the model's C_b may be off), more plate damping or fewer patches"
            )
    elif check == "all patches" and growth is None:
        parts.append(
            f"it is not stable at the nominal C_b with all {n_patches} patches on the modal plate as built: more "
            f"damping of the plate's modes ([plate] eta, now {plate.eta:g}), fewer patches, or another [opamp] part"
        )
    elif check in ("not built", "modal acceptance"):
        parts.append(
            f"a narrower [stability] drift (now +/-{st.required_drift:.0%}, need {need:.2%} with the margin) or a "
            "measured patch (its identified C_b narrows what the checks must cover)"
        )
    if growth is not None and math.isfinite(growth) and growth > 0:
        w11 = 2.0 * math.pi * float(plate.natural_frequencies(1, 1))
        known = growth_hz is not None and growth_hz > 0
        w = 2.0 * math.pi * growth_hz if known else w11
        # below the band the modal checks damp the plate at its loss floor, not at [plate] eta
        below = w / (2.0 * math.pi) < config.band.f_min
        eta_now = min(plate.eta, st.plate_loss_floor) if below else plate.eta
        key = "[uncertainty] plate_loss_factor, below the band" if below else "[plate] eta"
        # a mode at w decays at (eta / 2) w: the loss factor that turns a growth sigma into decay is eta + 2 sigma / w
        eta = eta_now + 2.0 * growth / w
        where = (
            f"at {w / (2 * math.pi):.4g} Hz" if known else f"if it is the fundamental at {w11 / (2 * math.pi):.3g} Hz"
        )
        fewer = f", or fewer than {n_patches} patches" if n_patches > 1 else ""
        if eta <= ETA_PLAUSIBLE:
            parts.append(
                f"more damping of the plate's modes: a mode grows at {growth:.3g} 1/s ({where}); a loss factor of "
                f"about {eta:.3g} there (now {eta_now:g}, {key}) would damp it{fewer}"
            )
        else:
            parts.append(
                f"nothing in the plate's damping: a mode grows at {growth:.3g} 1/s ({where}), a loss factor of "
                f"{eta:.3g} would be needed; the family does not suit this plate and patch{fewer}"
            )
    if check == "not checked":
        parts.append("a check that decides (it met a NaN or could not decide): the design is never recommended so")
    if check == "built circuit" and not clips and not parts:
        parts.append(
            "another [opamp] part, a narrower [hardware] leak_resistance range or a narrower [stability] drift"
        )
    return "; or ".join(parts)
