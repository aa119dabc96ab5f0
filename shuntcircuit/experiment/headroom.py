"""Signal swing and headroom of shunted patches at a stated vibration level: when do the op-amps clip?

A negative-capacitance shunt clips when an op-amp reaches its output swing or its output current limit. At a
stated excitation (:class:`ExcitationLevel`: the bare plate's band-rms velocity, or a rain-on-the-roof force
spectral density) this module gives, per patch with its shunt on the plate, the patch voltage spectrum, each
op-amp's output voltage and current (rms and a crest-factor peak), the headroom against the op-amp's swing
and current limit, and the largest excitation level before clipping.

Method (derivation, constants and conventions in ``docs/headroom.md``):

1. Excitation: rain on the roof, white over the band: M uncorrelated point forces of one-sided spectral density
   ``S_F`` (N^2/Hz each) at random positions, i.e. a spatially white pressure of intensity
   ``S_p = M S_F / A`` (N^2 m^-2 Hz^-1). A velocity level sets ``S_p`` such that the bare plate (no patches)
   has the stated spatial-average mean-square velocity over the band.
2. Patch voltage, ``method="modal"`` (default): the coupled modal plate with every patch shunted,
   :func:`shuntcircuit.stability.coupled.frequency_response` (its ``voltage_power`` per unit intensity times
   ``S_p``). ``method="sea"``: diffuse-field reciprocity on the infinite plate, the Norton short-circuit current
   ``S_I = (2 E / (pi n)) Re(Y_s)`` with the shunted plate's energy ``E`` from the power balance, and
   ``V = I / (Y_s + Y_sh)``.
3. Op-amp outputs: the transfers of :func:`shuntcircuit.stability.mna.oneport_response` times the patch voltage;
   rms from the one-sided PSD integrated over the band, peak = crest factor x rms (Gaussian: 4 -> exceeded
   with probability 6.3e-5).

SI units: Hz, V, A, m/s, N^2/Hz; spectral densities one-sided per Hz.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._io import jsonable
from shuntcircuit.circuits.oneport import OnePort
from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite
from shuntcircuit.mechanics.modal_basis import mode_indices, patch_geometries
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.spice.writer import realised
from shuntcircuit.stability.coupled import CUTOFF_FACTOR, frequency_response
from shuntcircuit.stability.mna import oneport_response
from shuntcircuit.transducer.piezo import Electromechanics, patch_parameters
from shuntcircuit.transducer.target import absorbed_power_efficiency

__all__ = [
    "METHODS",
    "DEFAULT_CREST_FACTOR",
    "ExcitationLevel",
    "OpampLimits",
    "opamp_limits",
    "OpampSwing",
    "PatchHeadroom",
    "band_grid",
    "bare_plate_velocity_psd",
    "rain_intensity",
    "patch_voltage_psd",
    "opamp_swing",
    "patch_headroom",
    "upcrossing_rate",
    "rice_peak_factor",
]

METHODS = ("modal", "sea")
#: peak / rms of the peak estimate; a Gaussian signal exceeds 4 sigma with probability erfc(4/sqrt 2) = 6.3e-5
DEFAULT_CREST_FACTOR = 4.0


# ---------------------------------------------------------------------------------------------------------
# the excitation level
def _band(band) -> tuple[float, float]:
    if not isinstance(band, tuple | list) or len(band) != 2:
        raise ValueError(f"band must be a pair (f_lo, f_hi) in Hz; got {band!r}")
    lo, hi = v.positive("band[0] (f_lo)", band[0], "Hz"), v.positive("band[1] (f_hi)", band[1], "Hz")
    if not lo < hi:
        raise ValueError(f"band must satisfy f_lo < f_hi (Hz); got {band!r}")
    return (lo, hi)


@dataclass(frozen=True)
class ExcitationLevel:
    """A broadband vibration level over a band: rain on the roof, white in frequency over ``band``.

    Give exactly one of ``velocity_rms`` (the bare plate's band rms velocity, spatially averaged) or
    ``force_psd`` with ``n_forces`` (M uncorrelated point forces at random positions). Use
    :meth:`velocity` or :meth:`rain` to build one.

    Parameters
    ----------
    band : (float, float)
        ``(f_lo, f_hi)``, Hz (``0 < f_lo < f_hi``): the excitation is white over it and zero outside; every
        rms is over this band.
    velocity_rms : float, optional
        Spatial-average rms velocity of the bare plate (no patches) over the band, m/s (> 0).
    force_psd : float, optional
        One-sided spectral density of each point force, N^2/Hz (> 0).
    n_forces : int, optional
        Number M of uncorrelated point forces (>= 1; with ``force_psd`` only).
    crest_factor : float
        Peak / rms of the peak estimates (>= 1); default 4 (a Gaussian signal exceeds it with probability
        :attr:`exceedance_probability` = 6.3e-5).

    Raises
    ------
    TypeError
        A value is not a real number (``n_forces``: not an integer).
    ValueError
        Neither or both levels, ``n_forces`` missing with ``force_psd`` or given with ``velocity_rms``, a
        value out of range, or a bad band.
    """

    band: tuple[float, float]
    velocity_rms: float | None = None
    force_psd: float | None = None
    n_forces: int | None = None
    crest_factor: float = DEFAULT_CREST_FACTOR

    def __post_init__(self):
        object.__setattr__(self, "band", _band(self.band))
        if (self.velocity_rms is None) == (self.force_psd is None):
            raise ValueError(
                "give exactly one of velocity_rms (m/s) or force_psd (N^2/Hz per point force); got "
                f"velocity_rms={self.velocity_rms!r}, force_psd={self.force_psd!r}"
            )
        if self.velocity_rms is not None:
            object.__setattr__(self, "velocity_rms", v.positive("velocity_rms", self.velocity_rms, "m/s"))
            if self.n_forces is not None:
                raise ValueError(f"n_forces goes with force_psd, not velocity_rms; got n_forces={self.n_forces!r}")
        else:
            object.__setattr__(self, "force_psd", v.positive("force_psd", self.force_psd, "N^2/Hz"))
            n = self.n_forces
            if isinstance(n, bool) or not isinstance(n, int | np.integer):
                raise TypeError(f"n_forces must be an integer >= 1 with force_psd; got {n!r}")
            if n < 1:
                raise ValueError(f"n_forces must be >= 1; got {n!r}")
            object.__setattr__(self, "n_forces", int(n))
        c = v.finite("crest_factor", self.crest_factor)
        if c < 1:
            raise ValueError(f"crest_factor must be >= 1 (peak / rms); got {c!r}")
        object.__setattr__(self, "crest_factor", c)

    @classmethod
    def velocity(cls, velocity_rms: float, band, crest_factor: float = DEFAULT_CREST_FACTOR) -> ExcitationLevel:
        """The level that gives the bare plate ``velocity_rms`` (m/s, spatial-average rms over ``band`` Hz)."""
        return cls(band=band, velocity_rms=velocity_rms, crest_factor=crest_factor)

    @classmethod
    def rain(cls, force_psd: float, n_forces: int, band, crest_factor: float = DEFAULT_CREST_FACTOR) -> ExcitationLevel:
        """``n_forces`` uncorrelated point forces of ``force_psd`` (N^2/Hz, one-sided) each over ``band`` (Hz)."""
        return cls(band=band, force_psd=force_psd, n_forces=n_forces, crest_factor=crest_factor)

    @property
    def kind(self) -> str:
        """``"velocity"`` or ``"force_psd"``."""
        return "velocity" if self.velocity_rms is not None else "force_psd"

    @property
    def value(self) -> float:
        """The level in its own unit: m/s (velocity) or N^2/Hz (force PSD)."""
        return self.velocity_rms if self.velocity_rms is not None else self.force_psd

    @property
    def unit(self) -> str:
        """Unit of :attr:`value`."""
        return "m/s" if self.kind == "velocity" else "N^2/Hz"

    @property
    def amplitude_exponent(self) -> int:
        """How the level scales with signal amplitude: 1 for a velocity, 2 for a power spectral density."""
        return 1 if self.kind == "velocity" else 2

    @property
    def exceedance_probability(self) -> float:
        """Probability that a Gaussian signal exceeds ``crest_factor`` x rms in magnitude, ``erfc(c / sqrt 2)``."""
        return math.erfc(self.crest_factor / math.sqrt(2.0))

    def scaled(self, amplitude_ratio: float) -> ExcitationLevel:
        """The same excitation with every signal amplitude times ``amplitude_ratio`` (> 0, finite).

        A velocity scales with the ratio, a force PSD with its square.
        """
        r = v.positive("amplitude_ratio", amplitude_ratio)
        k = r**self.amplitude_exponent
        if self.kind == "velocity":
            return ExcitationLevel(self.band, velocity_rms=self.velocity_rms * k, crest_factor=self.crest_factor)
        return ExcitationLevel(
            self.band, force_psd=self.force_psd * k, n_forces=self.n_forces, crest_factor=self.crest_factor
        )

    def describe(self) -> str:
        """Short text, e.g. ``"1 mm/s rms (195-3000 Hz)"``."""
        lo, hi = self.band
        if self.kind == "velocity":
            return f"{self.velocity_rms * 1e3:.4g} mm/s rms ({lo:.4g}-{hi:.4g} Hz)"
        return f"{self.n_forces} x {self.force_psd:.4g} N^2/Hz ({lo:.4g}-{hi:.4g} Hz)"

    def to_dict(self) -> dict:
        """JSON-ready fields (SI units), with the exceedance probability of the peak estimate."""
        return jsonable(
            {
                "band_hz": list(self.band),
                "velocity_rms_m_s": self.velocity_rms,
                "force_psd_n2_per_hz": self.force_psd,
                "n_forces": self.n_forces,
                "crest_factor": self.crest_factor,
                "exceedance_probability": self.exceedance_probability,
            }
        )


# ---------------------------------------------------------------------------------------------------------
# op-amp limits
@dataclass(frozen=True)
class OpampLimits:
    """Output limits of an op-amp, symmetric about its reference pin.

    Parameters
    ----------
    swing : float
        Largest output voltage magnitude relative to the reference pin, V (> 0).
    i_limit : float
        Output current limit, A (> 0).
    label : str
        What part it is (free text).

    Raises
    ------
    TypeError, ValueError
        A value is not a positive finite number.
    """

    swing: float
    i_limit: float
    label: str = ""

    def __post_init__(self):
        object.__setattr__(self, "swing", v.positive("swing", self.swing, "V"))
        object.__setattr__(self, "i_limit", v.positive("i_limit", self.i_limit, "A"))


def opamp_limits(limits, supply=None) -> OpampLimits:
    """:class:`OpampLimits` from an :class:`OpampLimits`, a pair ``(swing V, i_limit A)`` or a part record.

    Parameters
    ----------
    limits : OpampLimits, (float, float) or object
        A part record has ``swing_at(supply)`` (V; a number, or a pair ``(vneg, vpos)`` of which the smaller
        magnitude is used) and ``i_limit`` (A, a number or a method without arguments).
    supply : optional
        Passed to ``swing_at`` (e.g. the symmetric supply in V); without it ``swing_at()`` is called (a record's
        nominal supply), and a record that needs it raises.

    Returns
    -------
    OpampLimits

    Raises
    ------
    TypeError
        ``limits`` is none of these.
    ValueError
        ``supply`` missing for a part record, or a non-positive swing or current limit.
    """
    if isinstance(limits, OpampLimits):
        return limits
    if isinstance(limits, tuple | list) and len(limits) == 2:
        return OpampLimits(limits[0], limits[1])
    if hasattr(limits, "swing_at") and hasattr(limits, "i_limit"):
        if supply is None:
            try:  # a record may default to its nominal supply
                sw = limits.swing_at()
            except TypeError:
                raise ValueError(
                    f"supply is required to get the swing of the op-amp part {limits!r} (swing_at(supply))"
                ) from None
        else:
            sw = limits.swing_at(supply)
        if isinstance(sw, tuple | list):  # (vneg, vpos): the clip comes first on the nearer rail
            sw = min(abs(float(sw[0])), abs(float(sw[1])))
        il = limits.i_limit() if callable(limits.i_limit) else limits.i_limit
        label = str(getattr(limits, "name", getattr(limits, "part", "")) or "")
        return OpampLimits(float(sw), float(il), label)
    raise TypeError(
        "limits must be OpampLimits, a pair (swing V, i_limit A) or a part with swing_at(supply) and i_limit; "
        f"got {type(limits).__name__}"
    )


# ---------------------------------------------------------------------------------------------------------
# excitation -> plate
def band_grid(band, df: float = 1.0) -> np.ndarray:
    """Linear grid over ``band`` (Hz, both edges included) with a step of at most ``df`` Hz (> 0).

    The modal peaks are ``eta f`` wide (8 Hz at 195 Hz on the benchmark): keep ``df`` below a quarter of that.
    """
    lo, hi = _band(band)
    df = v.positive("df", df, "Hz")
    return np.linspace(lo, hi, max(8, math.ceil((hi - lo) / df) + 1))


def bare_plate_velocity_psd(
    plate: Plate, f, *, method: str = "modal", f_cut: float | None = None, cutoff_factor: float = CUTOFF_FACTOR
) -> np.ndarray:
    """Spatial-average mean-square velocity PSD of the bare plate per unit rain intensity.

    ``modal``: simply supported modes up to ``f_cut`` (default ``cutoff_factor * max(f)``), hysteretic damping,
    each driven by a modal force of PSD ``S_p A / 4``: ``<v^2>(f) = S_p (A / 16) omega^2 sum_i |h_i|^2``,
    ``h_i = 1 / (M (Omega_i^2 (1 + j eta) - omega^2))``, ``M = rho h A / 4``. ``sea``: the power balance
    ``S_p A Re(Y_inf) = omega eta rho h A <v^2>`` with ``Y_inf = 1 / (8 sqrt(D rho h))``.

    Parameters
    ----------
    plate : Plate
        The plate (its ``eta`` is the damping).
    f : float or array_like
        Frequencies, Hz (> 0).
    method : {"modal", "sea"}
        See above.
    f_cut : float, optional
        Modal cut-off, Hz (``modal`` only).
    cutoff_factor : float
        Default cut-off as a multiple of ``max(f)`` (> 0).

    Returns
    -------
    ndarray
        ``<v^2>(f) / S_p``: (m/s)^2/Hz per N^2 m^-2 Hz^-1 (one-sided), shape of ``f``.

    Raises
    ------
    TypeError, ValueError
        Invalid ``f``, ``method``, ``f_cut`` or ``cutoff_factor``; a cut-off below the fundamental.
    """
    f = v.frequency(f)
    w = 2.0 * np.pi * f
    if method == "sea":
        return 1.0 / (8.0 * math.sqrt(plate.D * plate.mass_per_area) * w * plate.eta * plate.mass_per_area)
    if method != "modal":
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    fc = v.positive("cutoff_factor", cutoff_factor) * float(f.max()) if f_cut is None else f_cut
    m, n = mode_indices(plate, v.positive("f_cut", fc, "Hz"))
    if m.size == 0:
        raise ValueError(f"f_cut={fc!r} Hz is below the plate's fundamental; no mode to sum")
    om2 = (2.0 * np.pi * plate.natural_frequencies(m, n)) ** 2
    M = plate.mass_per_area * plate.area / 4.0
    wl = w.ravel()
    out = np.empty(wl.size)
    for i0 in range(0, wl.size, 256):  # bounded memory: (chunk x modes)
        ww = wl[i0 : i0 + 256, None]
        out[i0 : i0 + 256] = np.sum(1.0 / np.abs(M * (om2[None, :] * (1 + 1j * plate.eta) - ww**2)) ** 2, axis=1)
    return (plate.area / 16.0) * (wl**2 * out).reshape(f.shape)


def _trapz(y, f, axis=0):
    return np.trapezoid(y, f, axis=axis)


def rain_intensity(
    plate: Plate,
    excitation: ExcitationLevel,
    *,
    method: str = "modal",
    df: float = 1.0,
    f_cut: float | None = None,
    cutoff_factor: float = CUTOFF_FACTOR,
) -> float:
    """The rain intensity ``S_p`` (N^2 m^-2 Hz^-1, one-sided) of an excitation level on ``plate``.

    ``force_psd``: ``S_p = M S_F / A``. ``velocity_rms``: ``S_p = v_rms^2 / int_band <v^2>(f)/S_p df`` with
    :func:`bare_plate_velocity_psd` (``method``, ``f_cut``, ``cutoff_factor``) on :func:`band_grid`.

    Parameters
    ----------
    plate : Plate
    excitation : ExcitationLevel
    method, df, f_cut, cutoff_factor
        As :func:`bare_plate_velocity_psd` and :func:`band_grid`.

    Returns
    -------
    float
        ``S_p``, N^2 m^-2 Hz^-1.
    """
    if not isinstance(excitation, ExcitationLevel):
        raise TypeError(f"excitation must be an ExcitationLevel; got {type(excitation).__name__}")
    if excitation.kind == "force_psd":
        return excitation.n_forces * excitation.force_psd / plate.area
    f = band_grid(excitation.band, df)
    per_unit = _trapz(bare_plate_velocity_psd(plate, f, method=method, f_cut=f_cut, cutoff_factor=cutoff_factor), f)
    return excitation.velocity_rms**2 / float(per_unit)


def _shunt_list(shunts, n: int) -> list:
    if isinstance(shunts, OnePort):
        return [shunts] * n
    shunts = list(shunts)
    for k, s in enumerate(shunts):
        if not isinstance(s, OnePort):
            raise TypeError(f"shunts[{k}] must be a OnePort; got {type(s).__name__}")
    if len(shunts) == 1:
        return shunts * n
    if len(shunts) != n:
        raise ValueError(f"shunts must be one OnePort or one per patch ({n}); got {len(shunts)}")
    return shunts


def patch_voltage_psd(
    plate: Plate,
    patches,
    shunts,
    excitation: ExcitationLevel,
    *,
    method: str = "modal",
    df: float = 1.0,
    Cp=None,
    gamma=None,
    stiffness=None,
    model: str = "spring",
    f_cut: float | None = None,
    cutoff_factor: float = CUTOFF_FACTOR,
) -> tuple[np.ndarray, np.ndarray, float]:
    """One-sided PSD of every patch voltage with all patches shunted on the plate.

    Parameters
    ----------
    plate : Plate
        The simply supported plate (``modal``) or its material and thickness (``sea``: infinite plate).
    patches : sequence of PatchGeometry or piezo.Patch
        The N patches.
    shunts : OnePort or sequence of OnePort
        One shunt for every patch, or one per patch, as built (their admittance is used as it is).
    excitation : ExcitationLevel
        The level.
    method : {"modal", "sea"}
        Coupled modal plate (:func:`shuntcircuit.stability.coupled.frequency_response`) or diffuse-field
        reciprocity with the SEA power balance (module docstring, ``docs/headroom.md``).
    df : float
        Step of the band grid, Hz.
    Cp, gamma, stiffness, model
        Patch parameters (F, N/V, N/m), see :func:`shuntcircuit.transducer.piezo.patch_parameters`.
    f_cut, cutoff_factor
        Modal cut-off (Hz; default ``cutoff_factor * f_hi``), for ``modal`` and for a velocity level.

    Returns
    -------
    f : ndarray
        The band grid, Hz.
    S_V : ndarray, shape (f.size, N)
        Patch voltage PSD, V^2/Hz.
    S_p : float
        Rain intensity, N^2 m^-2 Hz^-1.

    Raises
    ------
    TypeError, ValueError
        Invalid plate, patches, patch parameters, shunts, ``method`` or excitation.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, METHODS))}; got {method!r}")
    geoms = patch_geometries(plate, patches)
    n = len(geoms)
    shunts = _shunt_list(shunts, n)
    f = band_grid(excitation.band, df)
    S_p = rain_intensity(plate, excitation, method=method, df=df, f_cut=f_cut, cutoff_factor=cutoff_factor)
    Ysh = np.stack([s.admittance(f) for s in shunts], axis=1)
    if method == "modal":
        r = frequency_response(
            plate,
            patches,
            [Ysh[:, k] for k in range(n)],
            f,
            Cp,
            gamma,
            stiffness=stiffness,
            model=model,
            f_cut=f_cut,
            cutoff_factor=cutoff_factor,
        )
        return f, S_p * r.voltage_power, S_p
    Cp_a, g_a, K_a = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    Ys = np.stack(
        [
            Electromechanics(Cp_a[k], g_a[k], K_a[k]).source_admittance(f, line_moment_mobility_infinite(plate, g, f))
            for k, g in enumerate(geoms)
        ],
        axis=1,
    )
    n_w = plate.modal_density()  # per rad/s (Eq. 1)
    E0 = plate.mass_per_area * plate.area * S_p * bare_plate_velocity_psd(plate, f, method="sea")  # J/Hz
    eff = absorbed_power_efficiency(Ys, Ysh)
    # power balance: the shunts take eff E / (2 pi n) each besides the plate's omega eta E
    Ec = E0 / (1.0 + np.sum(eff, axis=1) / (2.0 * np.pi * plate.modal_overlap(f)))
    S_I = (2.0 / (np.pi * n_w)) * Ec[:, None] * Ys.real
    return f, S_I / np.abs(Ys + Ysh) ** 2, S_p


# ---------------------------------------------------------------------------------------------------------
# peaks of a Gaussian signal (Rice)
def upcrossing_rate(f, psd) -> float:
    """Mean rate of zero upcrossings ``nu0 = sqrt(m2 / m0)`` of a Gaussian signal with one-sided ``psd``, Hz.

    ``m_k = int f^k S(f) df`` (trapezoidal on ``f``, Hz); 0 for a signal without power.
    """
    f = np.asarray(f, dtype=float)
    S = np.asarray(psd, dtype=float)
    m0 = float(_trapz(S, f))
    return math.sqrt(float(_trapz(f**2 * S, f)) / m0) if m0 > 0 else 0.0


def rice_peak_factor(f, psd, duration: float, probability: float = 0.5) -> float:
    """Peak factor ``c`` that a Gaussian signal's ``|x|`` exceeds (``c`` x rms) within ``duration`` with
    ``probability``, from Rice's upcrossing rate: ``P = 1 - exp(-2 nu0 T exp(-c^2 / 2))``.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (ascending).
    psd : array_like
        One-sided PSD on ``f`` (any unit^2/Hz).
    duration : float
        Observation time ``T``, s (> 0).
    probability : float
        In (0, 1); 0.5 gives the median peak of a record of length ``T``.

    Returns
    -------
    float
        ``c = sqrt(2 ln(2 nu0 T / -ln(1 - P)))``, at least 1 (the formula assumes ``2 nu0 T`` well above 1).

    Raises
    ------
    TypeError, ValueError
        ``duration`` not > 0, ``probability`` outside (0, 1), or a signal without power.
    """
    T = v.positive("duration", duration, "s")
    p = v.in_open_interval("probability", probability, 0.0, 1.0)
    nu0 = upcrossing_rate(f, psd)
    if nu0 <= 0:
        raise ValueError("psd has no power: no peak factor")
    x = 2.0 * nu0 * T / -math.log1p(-p)
    return max(1.0, math.sqrt(2.0 * math.log(x))) if x > 1 else 1.0


# ---------------------------------------------------------------------------------------------------------
# op-amp swing
@dataclass(frozen=True)
class OpampSwing:
    """One op-amp's output at the excitation: rms (band integral of the PSD), peak (crest x rms), headroom.

    Attributes
    ----------
    designator : str
        Netlist op-amp name (``U1``; instance ``XU1``).
    v_rms, v_peak : float
        Output voltage relative to the op-amp's reference pin, V.
    i_rms, i_peak : float
        Output current, A.
    limits : OpampLimits
        Swing (V) and current limit (A).
    crest_factor : float
        Peak / rms used.
    voltage_psd, current_psd : ndarray
        One-sided PSDs on the band grid, V^2/Hz and A^2/Hz.
    v_nu0, i_nu0 : float
        Mean zero-upcrossing rates of the output voltage and current (:func:`upcrossing_rate`), Hz.
    """

    designator: str
    v_rms: float
    v_peak: float
    i_rms: float
    i_peak: float
    limits: OpampLimits
    crest_factor: float
    voltage_psd: np.ndarray = field(repr=False, compare=False)
    current_psd: np.ndarray = field(repr=False, compare=False)
    v_nu0: float = 0.0
    i_nu0: float = 0.0

    @property
    def clip_rate(self) -> float:
        """Expected clip events per second at this level if the output is Gaussian (Rice):
        ``2 nu0 exp(-(limit / rms)^2 / 2)`` for the swing plus the same for the current limit, 1/s."""
        rate = 0.0
        for nu0, lim, rms in (
            (self.v_nu0, self.limits.swing, self.v_rms),
            (self.i_nu0, self.limits.i_limit, self.i_rms),
        ):
            if rms > 0:
                rate += 2.0 * nu0 * math.exp(-0.5 * (lim / rms) ** 2)
        return rate

    @property
    def headroom_voltage(self) -> float:
        """``swing / v_peak``: amplitude factor left before the output reaches its swing (inf for no signal)."""
        return self.limits.swing / self.v_peak if self.v_peak > 0 else math.inf

    @property
    def headroom_current(self) -> float:
        """``i_limit / i_peak``: amplitude factor left before the current limit (inf for no signal)."""
        return self.limits.i_limit / self.i_peak if self.i_peak > 0 else math.inf

    @property
    def headroom(self) -> float:
        """The smaller of the two: the amplitude factor to clipping."""
        return min(self.headroom_voltage, self.headroom_current)

    @property
    def limited_by(self) -> str:
        """``"voltage"`` or ``"current"``: which limit is reached first."""
        return "voltage" if self.headroom_voltage <= self.headroom_current else "current"

    def to_dict(self, spectra: bool = False) -> dict:
        """JSON-ready numbers (V, A, ratios and dB); the PSDs too with ``spectra``."""
        d = {
            "designator": self.designator,
            "v_rms_V": self.v_rms,
            "v_peak_V": self.v_peak,
            "i_rms_A": self.i_rms,
            "i_peak_A": self.i_peak,
            "swing_V": self.limits.swing,
            "i_limit_A": self.limits.i_limit,
            "part": self.limits.label,
            "crest_factor": self.crest_factor,
            "headroom_voltage": self.headroom_voltage,
            "headroom_current": self.headroom_current,
            "headroom": self.headroom,
            "headroom_db": 20.0 * math.log10(self.headroom) if math.isfinite(self.headroom) else math.inf,
            "limited_by": self.limited_by,
            "v_upcrossing_rate_hz": self.v_nu0,
            "i_upcrossing_rate_hz": self.i_nu0,
            "clip_rate_per_s_gaussian": self.clip_rate,
        }
        if spectra:
            d["voltage_psd_V2_per_hz"] = self.voltage_psd
            d["current_psd_A2_per_hz"] = self.current_psd
        return jsonable(d)


def _limits_for(limits, supply, designators) -> dict:
    if isinstance(limits, Mapping):
        missing = [d for d in designators if d not in limits]
        if missing:
            raise ValueError(f"limits has no entry for op-amp(s) {', '.join(missing)}; got keys {sorted(limits)}")
        return {d: opamp_limits(limits[d], supply) for d in designators}
    one = opamp_limits(limits, supply)
    return dict.fromkeys(designators, one)


def opamp_swing(
    f,
    patch_voltage_psd,
    shunt_realised: OnePort,
    limits,
    crest_factor: float = DEFAULT_CREST_FACTOR,
    *,
    supply=None,
    r_out: float = 0.0,
) -> tuple[OpampSwing, ...]:
    """Output voltage and current of every op-amp of a shunt whose terminal voltage has the given PSD.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz (1-D, ascending; the PSDs are integrated over them by the trapezoidal rule).
    patch_voltage_psd : array_like
        One-sided PSD of the terminal (patch) voltage on ``f``, V^2/Hz (>= 0).
    shunt_realised : OnePort
        The shunt as built (NIC form: :func:`shuntcircuit.spice.writer.realised`); op-amps per their NIC/GIC.
    limits : OpampLimits, (swing V, i_limit A), part record, or a mapping designator -> one of these
        See :func:`opamp_limits`.
    crest_factor : float
        Peak / rms (>= 1).
    supply : optional
        Supply passed to a part record's ``swing_at``.
    r_out : float
        Op-amp output resistance, ohm (see :func:`shuntcircuit.stability.mna.oneport_response`).

    Returns
    -------
    tuple of OpampSwing
        In netlist order (empty for a passive shunt).

    Raises
    ------
    TypeError, ValueError
        Invalid ``f``, a PSD of the wrong shape or negative, bad limits or crest factor.
    """
    f = v.frequency(f)
    if f.ndim != 1 or f.size < 2 or np.any(np.diff(f) <= 0):
        raise ValueError(f"f must be a 1-D ascending grid of at least 2 frequencies (Hz); got shape {f.shape}")
    S = np.asarray(patch_voltage_psd, dtype=float)
    if S.shape != f.shape:
        raise ValueError(f"patch_voltage_psd must have the shape of f {f.shape}; got {S.shape}")
    if not np.all(np.isfinite(S)) or np.any(S < 0):
        raise ValueError("patch_voltage_psd must be finite and >= 0 (V^2/Hz)")
    c = v.finite("crest_factor", crest_factor)
    if c < 1:
        raise ValueError(f"crest_factor must be >= 1 (peak / rms); got {c!r}")
    resp = oneport_response(shunt_realised, f, r_out=r_out)
    lims = _limits_for(limits, supply, resp.opamps)
    out = []
    for d in resp.opamps:
        sv = np.abs(resp.output_voltage[d]) ** 2 * S
        si = np.abs(resp.output_current[d]) ** 2 * S
        vr, ir = math.sqrt(float(_trapz(sv, f))), math.sqrt(float(_trapz(si, f)))
        out.append(
            OpampSwing(
                d,
                vr,
                c * vr,
                ir,
                c * ir,
                lims[d],
                c,
                v.readonly(sv),
                v.readonly(si),
                upcrossing_rate(f, sv),
                upcrossing_rate(f, si),
            )
        )
    return tuple(out)


# ---------------------------------------------------------------------------------------------------------
# per patch
@dataclass(frozen=True)
class PatchHeadroom:
    """Signal swing of one shunted patch at an excitation level, and the largest level before clipping.

    Attributes
    ----------
    name : str
        Patch name.
    excitation : ExcitationLevel
        The level it was computed for.
    method : str
        ``"modal"`` or ``"sea"``.
    rain_intensity : float
        The rain intensity ``S_p`` of that level, N^2 m^-2 Hz^-1.
    f : ndarray
        Band grid, Hz.
    patch_voltage_psd : ndarray
        One-sided PSD of the patch voltage (shunt on the plate), V^2/Hz.
    patch_voltage_rms, patch_voltage_peak : float
        Band rms and crest-factor peak of the patch voltage, V.
    opamps : tuple of OpampSwing
        Every op-amp of the shunt, netlist order.
    """

    name: str
    excitation: ExcitationLevel
    method: str
    rain_intensity: float
    f: np.ndarray = field(repr=False, compare=False)
    patch_voltage_psd: np.ndarray = field(repr=False, compare=False)
    patch_voltage_rms: float = 0.0
    patch_voltage_peak: float = 0.0
    opamps: tuple = ()

    @property
    def headroom(self) -> float:
        """Amplitude factor to the first clip over all op-amps (inf for a passive shunt)."""
        return min((o.headroom for o in self.opamps), default=math.inf)

    @property
    def limiting(self) -> tuple[str, str] | None:
        """``(designator, "voltage" | "current")`` of the first clip, or None for a passive shunt."""
        if not self.opamps:
            return None
        o = min(self.opamps, key=lambda x: x.headroom)
        return (o.designator, o.limited_by)

    @property
    def clipping_level(self) -> ExcitationLevel | None:
        """The largest excitation level before clipping (amplitudes times :attr:`headroom`: a velocity
        linearly, a force PSD with the square); None when nothing can clip."""
        h = self.headroom
        return self.excitation.scaled(h) if math.isfinite(h) and h > 0 else None

    def opamp_summary(self, o: OpampSwing) -> str:
        """One line for op-amp ``o``."""
        lim = self.excitation.scaled(o.headroom) if math.isfinite(o.headroom) else None
        clip = "never clips" if lim is None else f"clips at {lim.describe()}"
        return (
            f"{self.name} {o.designator}: Vout {o.v_rms:.3g} V rms / {o.v_peak:.3g} V peak "
            f"(swing {o.limits.swing:.3g} V, x{o.headroom_voltage:.3g}); "
            f"Iout {o.i_rms * 1e3:.3g} mA rms / {o.i_peak * 1e3:.3g} mA peak "
            f"(limit {o.limits.i_limit * 1e3:.3g} mA, x{o.headroom_current:.3g}); "
            f"{o.limited_by}-limited, {clip} (peak = {o.crest_factor:g} x rms)"
        )

    def summary_lines(self) -> list[str]:
        """One line per op-amp (a single line for a passive shunt)."""
        if not self.opamps:
            return [f"{self.name}: passive shunt, patch voltage {self.patch_voltage_rms:.3g} V rms"]
        return [self.opamp_summary(o) for o in self.opamps]

    def summary(self) -> str:
        """The patch voltage line, then :meth:`summary_lines`."""
        head = (
            f"{self.name} at {self.excitation.describe()} ({self.method}): patch voltage "
            f"{self.patch_voltage_rms:.3g} V rms / {self.patch_voltage_peak:.3g} V peak"
        )
        return "\n".join([head, *self.summary_lines()])

    def to_dict(self, spectra: bool = False) -> dict:
        """JSON-ready result (SI units); the spectra too with ``spectra``."""
        lvl = self.clipping_level
        lim = self.limiting
        d = {
            "name": self.name,
            "method": self.method,
            "excitation": self.excitation.to_dict(),
            "rain_intensity_n2_per_m2_hz": self.rain_intensity,
            "patch_voltage_rms_V": self.patch_voltage_rms,
            "patch_voltage_peak_V": self.patch_voltage_peak,
            "opamps": [o.to_dict(spectra) for o in self.opamps],
            "headroom": self.headroom,
            "limiting": None if lim is None else {"designator": lim[0], "limit": lim[1]},
            "clipping_level": None if lvl is None else lvl.to_dict(),
            "level_scaling": "velocity ~ amplitude; force PSD ~ amplitude^2",
            "summary": self.summary_lines(),
        }
        if spectra:
            d["f_hz"] = self.f
            d["patch_voltage_psd_V2_per_hz"] = self.patch_voltage_psd
        return jsonable(d)


def patch_headroom(
    plate: Plate,
    patches,
    shunts,
    excitation: ExcitationLevel,
    limits,
    *,
    names: Sequence[str] | None = None,
    supply=None,
    method: str = "modal",
    R1: float = 10e3,
    R2: float = 10e3,
    A0: float | None = None,
    GBW: float | None = None,
    r_out: float = 0.0,
    df: float = 1.0,
    Cp=None,
    gamma=None,
    stiffness=None,
    model: str = "spring",
    f_cut: float | None = None,
    cutoff_factor: float = CUTOFF_FACTOR,
) -> tuple[PatchHeadroom, ...]:
    """Signal swing and headroom of every shunted patch on ``plate`` at ``excitation``.

    Each shunt is realised as the netlist writer does (:func:`shuntcircuit.spice.writer.realised`: negative
    groups as NICs with ``R1``, ``R2`` and op-amps ``A0``, ``GBW``; a tree already in NIC form is used as it is);
    the realised admittance loads its patch on the plate (all patches shunted at once), and the op-amp
    transfers of the realised circuit give the outputs.

    Parameters
    ----------
    plate : Plate
        The plate.
    patches : sequence of PatchGeometry or piezo.Patch
        The N patches.
    shunts : OnePort or sequence of OnePort
        One for all patches, or one per patch (ohm, H, F; negative values allowed).
    excitation : ExcitationLevel
        The level (band, velocity or force PSD, crest factor).
    limits : OpampLimits, (swing V, i_limit A), part record, or mapping designator -> one of these
        Op-amp limits (:func:`opamp_limits`).
    names : sequence of str, optional
        Patch names (default ``P1 .. PN``).
    supply : optional
        Passed to a part record's ``swing_at``.
    method : {"modal", "sea"}
        Patch voltage model (:func:`patch_voltage_psd`).
    R1, R2 : float
        NIC gain resistors, ohm.
    A0, GBW : float, optional
        Op-amp DC gain and gain-bandwidth product (Hz) of the realised NICs; None: ideal.
    r_out : float
        Op-amp output resistance, ohm.
    df, Cp, gamma, stiffness, model, f_cut, cutoff_factor
        As :func:`patch_voltage_psd`.

    Returns
    -------
    tuple of PatchHeadroom
        One per patch.

    Raises
    ------
    TypeError, ValueError
        Invalid inputs (each names the parameter); a shunt the writer cannot realise.
    """
    if not isinstance(excitation, ExcitationLevel):
        raise TypeError(f"excitation must be an ExcitationLevel; got {type(excitation).__name__}")
    geoms = patch_geometries(plate, patches)
    n = len(geoms)
    built = [realised(s, R1=R1, R2=R2, A0=A0, GBW=GBW) for s in _shunt_list(shunts, n)]
    if names is None:
        names = [f"P{k + 1}" for k in range(n)]
    names = [str(x) for x in names]
    if len(names) != n:
        raise ValueError(f"names must give one name per patch ({n}); got {len(names)}")
    f, S_V, S_p = patch_voltage_psd(
        plate,
        patches,
        built,
        excitation,
        method=method,
        df=df,
        Cp=Cp,
        gamma=gamma,
        stiffness=stiffness,
        model=model,
        f_cut=f_cut,
        cutoff_factor=cutoff_factor,
    )
    c = excitation.crest_factor
    out = []
    for k in range(n):
        vr = math.sqrt(float(_trapz(S_V[:, k], f)))
        ops = opamp_swing(f, S_V[:, k], built[k], limits, c, supply=supply, r_out=r_out)
        out.append(
            PatchHeadroom(
                name=names[k],
                excitation=excitation,
                method=method,
                rain_intensity=S_p,
                f=v.readonly(f),
                patch_voltage_psd=v.readonly(S_V[:, k]),
                patch_voltage_rms=vr,
                patch_voltage_peak=c * vr,
                opamps=ops,
            )
        )
    return tuple(out)
