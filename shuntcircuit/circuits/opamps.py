"""A catalogue of real op-amps: datasheet figures for the ngspice macro-model of :mod:`shuntcircuit.spice.writer`.

Every figure is the TYPICAL value at 25 C and the nominal supply of the datasheet table named in the record's
``datasheet`` string; where the datasheet has no number (or gives only a minimum/maximum), the record's ``notes``
say where the value comes from. The open-loop gain is modelled with two poles::

    A(f) = A0 / ((1 + j f / f_p1) (1 + j f / f_p2)),   f_p1 = GBW / A0

``GBW`` is the asymptotic gain-bandwidth product of the dominant pole; the unity-gain frequency
(:meth:`OpAmp.unity_gain_frequency`) is a little lower because of ``f_p2``. ``f_p2`` is chosen so that the
model's unity-gain phase margin equals the datasheet's (:func:`second_pole_for_phase_margin`).

The macro-model itself (input offset, bias currents, slew-limited dominant pole, second pole, soft output rails,
current limit behind ``r_out``) is written by :func:`shuntcircuit.spice.writer.macromodel_subckt`; see
docs/opamps.md. SI units throughout: V, A, ohm, Hz, V/s; supplies are the magnitude of a symmetric supply
(15 means +/-15 V).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from types import MappingProxyType

from shuntcircuit import _validation as v

_PART_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]{0,39}$")


def _ascii_line(name: str, text, max_len: int = 600) -> str:
    """A single line of printable ASCII (the text goes into netlist comments)."""
    if not isinstance(text, str):
        raise TypeError(f"{name} must be a string; got {type(text).__name__}")
    if len(text) > max_len or not all(32 <= ord(ch) < 127 for ch in text):
        raise ValueError(
            f"{name} must be one line of printable ASCII (<= {max_len} characters; write +/- and u, not "
            f"the symbols); got {text[:80]!r}"
        )
    return text


def _pm_residual(fc: float, A0: float, fp1: float, pm: float) -> float:
    """ln |A(fc)| for the second pole that gives phase margin ``pm`` (rad) at ``fc``; zero at the crossover."""
    theta2 = math.pi - pm - math.atan(fc / fp1)  # phase the second pole must contribute at fc
    return 0.5 * math.log1p((fc / fp1) ** 2) - math.log(math.cos(theta2)) - math.log(A0)


def second_pole_for_phase_margin(A0: float, GBW: float, phase_margin: float) -> float:
    """Second-pole frequency (Hz) that gives the two-pole model a unity-gain phase margin of ``phase_margin``.

    With ``f_p1 = GBW / A0`` the crossover ``f_c`` and ``f_p2`` satisfy
    ``180 - atan(f_c/f_p1) - atan(f_c/f_p2) = phase_margin`` and ``|A(f_c)| = 1``. Eliminating ``f_p2``
    (``f_p2 = f_c / tan(180 - PM - atan(f_c/f_p1))``) leaves one equation in ``f_c``, solved by bisection in
    ``log f_c``. For ``A0 >> 1`` this is close to ``f_c = GBW cos(90 - PM)``, ``f_p2 = f_c tan(PM)``.

    Parameters
    ----------
    A0 : float
        Open-loop DC gain, V/V (> 1).
    GBW : float
        Gain-bandwidth product of the dominant pole, Hz (> 0).
    phase_margin : float
        Unity-gain phase margin, degrees, in (0, 90).

    Returns
    -------
    float
        ``f_p2``, Hz.

    Raises
    ------
    TypeError
        An argument is not a real number.
    ValueError
        ``A0 <= 1``, ``GBW <= 0``, or ``phase_margin`` outside (0, 90) degrees.
    """
    A0 = v.finite("A0", A0)
    if not A0 > 1:
        raise ValueError(f"A0 must be > 1 (open-loop DC gain, V/V); got {A0!r}")
    GBW = v.positive("GBW", GBW, "Hz")
    pm_deg = v.in_open_interval("phase_margin", phase_margin, 0.0, 90.0, "degrees")
    pm = math.radians(pm_deg)
    fp1 = GBW / A0
    # the residual is +inf where theta2 reaches 90 deg (just above f_p1) and has a spurious root there (a
    # "second" pole below f_p1); the wanted crossover lies between sqrt(f_p1 GBW) and GBW
    lo = fp1 * math.sqrt(A0)
    hi = GBW * 2.0
    if not (_pm_residual(lo, A0, fp1, pm) < 0 < _pm_residual(hi, A0, fp1, pm)):
        raise ValueError(
            f"no second pole gives phase_margin={pm_deg!r} degrees with A0={A0!r}, GBW={GBW!r} Hz "
            "(A0 too small for a two-pole crossover above the dominant pole)"
        )
    a, b = math.log(lo), math.log(hi)
    for _ in range(200):  # bisection to machine precision in log f
        m = 0.5 * (a + b)
        if _pm_residual(math.exp(m), A0, fp1, pm) < 0:
            a = m
        else:
            b = m
    fc = math.exp(0.5 * (a + b))
    theta2 = math.pi - pm - math.atan(fc / fp1)
    return fc / math.tan(theta2)


def two_pole_unity_gain_frequency(A0: float, f_p1: float, f_p2: float) -> float:
    """Frequency (Hz) where ``|A0 / ((1 + j f/f_p1)(1 + j f/f_p2))| = 1``, in closed form.

    With ``x = f^2``: ``x^2 / (f_p1^2 f_p2^2) + x (1/f_p1^2 + 1/f_p2^2) + 1 - A0^2 = 0``; the positive root,
    written without cancellation.

    Parameters
    ----------
    A0 : float
        DC gain, V/V (> 1).
    f_p1, f_p2 : float
        Pole frequencies, Hz (> 0).

    Returns
    -------
    float
        Unity-gain frequency, Hz.

    Raises
    ------
    TypeError
        An argument is not a real number.
    ValueError
        ``A0 <= 1`` or a pole frequency not finite and > 0.
    """
    A0 = v.finite("A0", A0)
    if not A0 > 1:
        raise ValueError(f"A0 must be > 1 (V/V); got {A0!r}")
    f_p1 = v.positive("f_p1", f_p1, "Hz")
    f_p2 = v.positive("f_p2", f_p2, "Hz")
    a = 1.0 / (f_p1 * f_p2) ** 2
    b = 1.0 / f_p1**2 + 1.0 / f_p2**2
    c = A0**2 - 1.0  # a x^2 + b x - c = 0
    x = 2.0 * c / (b + math.sqrt(b * b + 4.0 * a * c))
    return math.sqrt(x)


@dataclass(frozen=True)
class OpAmp:
    """Datasheet record of one op-amp (typical figures at 25 C), enough for the ngspice macro-model.

    Attributes
    ----------
    name : str
        Part number, e.g. ``"TL072"`` (letters, digits, ``_ . + -``; at most 40 characters).
    A0 : float
        Open-loop DC gain, V/V (> 1).
    GBW : float
        Gain-bandwidth product of the dominant pole, Hz (> 0); dominant pole ``f_p1 = GBW / A0``.
    f_p2 : float
        Second pole, Hz (> ``f_p1``); normally from the datasheet phase margin
        (:func:`second_pole_for_phase_margin`).
    slew : float
        Slew rate, V/s (> 0), the same rising and falling.
    supply : float
        Nominal symmetric supply of the datasheet table, V (15 means +/-15 V; > 0).
    supply_range : (float, float)
        Recommended symmetric supply ``(min, max)``, V, ``0 < min <= supply <= max``.
    swing : float
        Output swing magnitude at ``supply`` into ``swing_load``, V (``0 < swing < supply``); the headroom
        ``supply - swing`` is taken as independent of the supply (:meth:`swing_at`).
    i_limit : float
        Output short-circuit current, A (> 0), the same sourcing and sinking.
    r_out : float
        Open-loop output resistance, ohm (> 0).
    ib : float
        Input bias current, A, positive into the input pins (finite, ``|ib| < 1 A``).
    ios : float
        Input offset current ``I_B+ - I_B-``, A (finite, ``|ios| < 1 A``).
    vos : float
        Input offset voltage, V, referred to the + input (finite, ``|vos| < 1 V``).
    datasheet : str
        Part number, vendor, document number, revision and date, and the tables the figures come from
        (one line of printable ASCII).
    swing_load : float
        Load resistance, ohm, at which ``swing`` is specified (> 0; to the supply midpoint).
    phase_margin : float or None
        Unity-gain phase margin that ``f_p2`` was derived from, degrees in (0, 90); None if ``f_p2`` was given
        directly.
    notes : str
        Where the figures that are not typical datasheet numbers come from (one line of printable ASCII).

    Raises
    ------
    TypeError
        A numeric field is not a real number, or a text field is not a string.
    ValueError
        A field outside its valid range (the message names the field, its value and the range).
    """

    name: str
    A0: float
    GBW: float
    f_p2: float
    slew: float
    supply: float
    supply_range: tuple[float, float]
    swing: float
    i_limit: float
    r_out: float
    ib: float
    ios: float
    vos: float
    datasheet: str
    swing_load: float = 10e3
    phase_margin: float | None = None
    notes: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not _PART_NAME.match(self.name):
            raise ValueError(
                f"name must be a part number of letters, digits and _ . + - (1 to 40 characters); got {self.name!r}"
            )
        set_ = object.__setattr__
        A0 = v.finite("A0", self.A0, "V/V")
        if not A0 > 1:
            raise ValueError(f"A0 must be > 1 (open-loop DC gain, V/V); got {A0!r}")
        set_(self, "A0", A0)
        set_(self, "GBW", v.positive("GBW", self.GBW, "Hz"))
        f_p2 = v.positive("f_p2", self.f_p2, "Hz")
        if not f_p2 > self.f_p1:
            raise ValueError(
                f"f_p2 must be above the dominant pole f_p1 = GBW/A0 = {self.f_p1!r} Hz; got f_p2={f_p2!r} Hz"
            )
        set_(self, "f_p2", f_p2)
        set_(self, "slew", v.positive("slew", self.slew, "V/s"))
        supply = v.positive("supply", self.supply, "V")
        set_(self, "supply", supply)
        rng = self.supply_range
        if not isinstance(rng, tuple | list) or len(rng) != 2:
            raise ValueError(f"supply_range must be a pair (min, max) of symmetric supplies in V; got {rng!r}")
        lo = v.positive("supply_range[0]", rng[0], "V")
        hi = v.positive("supply_range[1]", rng[1], "V")
        if not lo <= supply <= hi:
            raise ValueError(
                f"supply_range must satisfy min <= supply <= max (V); got supply_range={rng!r}, supply={supply!r}"
            )
        set_(self, "supply_range", (lo, hi))
        swing = v.positive("swing", self.swing, "V")
        if not swing < supply:
            raise ValueError(f"swing must lie in (0, supply) = (0, {supply!r}) V; got {swing!r}")
        set_(self, "swing", swing)
        if not lo > supply - swing:
            raise ValueError(
                f"supply_range[0] must exceed the headroom supply - swing = {supply - swing!r} V (else the "
                f"output range vanishes inside the range); got {lo!r}"
            )
        set_(self, "i_limit", v.positive("i_limit", self.i_limit, "A"))
        set_(self, "r_out", v.positive("r_out", self.r_out, "ohm"))
        for field, bound, unit in (("ib", 1.0, "A"), ("ios", 1.0, "A"), ("vos", 1.0, "V")):
            val = v.finite(field, getattr(self, field), unit)
            if not abs(val) < bound:
                raise ValueError(f"{field} must satisfy |{field}| < {bound} {unit}; got {val!r}")
            set_(self, field, val)
        _ascii_line("datasheet", self.datasheet)
        if not self.datasheet.strip():
            raise ValueError("datasheet must name the source document; got an empty string")
        set_(self, "swing_load", v.positive("swing_load", self.swing_load, "ohm"))
        if self.phase_margin is not None:
            set_(
                self,
                "phase_margin",
                v.in_open_interval("phase_margin", self.phase_margin, 0.0, 90.0, "degrees"),
            )
        _ascii_line("notes", self.notes)

    # --- derived figures ------------------------------------------------------------------------------
    @property
    def f_p1(self) -> float:
        """Dominant pole ``GBW / A0``, Hz."""
        return self.GBW / self.A0

    @property
    def headroom(self) -> float:
        """``supply - swing``, V: the output's distance from each rail."""
        return self.supply - self.swing

    def swing_at(self, supply: float | None = None) -> float:
        """Output swing magnitude (V) at the symmetric supply ``supply`` (default: the nominal one).

        The headroom ``supply - swing`` of the datasheet is kept: ``swing_at(s) = s - (supply - swing)``.

        Parameters
        ----------
        supply : float, optional
            Symmetric supply, V, within ``supply_range``.

        Returns
        -------
        float
            Swing magnitude, V (> 0).

        Raises
        ------
        TypeError
            ``supply`` is not a real number.
        ValueError
            ``supply`` outside ``supply_range``.
        """
        s = self.supply if supply is None else self.check_supply(supply)
        return s - self.headroom

    def check_supply(self, supply) -> float:
        """``supply`` (V) as a float, checked to lie in ``supply_range``.

        Raises
        ------
        TypeError
            ``supply`` is not a real number.
        ValueError
            ``supply`` outside ``supply_range`` (the message names the part and the range).
        """
        s = v.positive("supply", supply, "V")
        lo, hi = self.supply_range
        if not lo <= s <= hi:
            raise ValueError(
                f"supply must lie in the recommended range [{lo!r}, {hi!r}] V (symmetric, +/-) for {self.name}; "
                f"got {s!r}"
            )
        return s

    def gain(self, f):
        """Open-loop gain of the two-pole model at ``f`` (Hz), complex (V/V).

        Parameters
        ----------
        f : float or array_like
            Frequency, Hz (> 0).

        Returns
        -------
        ndarray of complex
            ``A0 / ((1 + j f/f_p1)(1 + j f/f_p2))``.
        """
        f = v.frequency(f)
        return self.A0 / ((1 + 1j * f / self.f_p1) * (1 + 1j * f / self.f_p2))

    def unity_gain_frequency(self) -> float:
        """Frequency (Hz) where the two-pole model's ``|A| = 1`` (closed form,
        :func:`two_pole_unity_gain_frequency`)."""
        return two_pole_unity_gain_frequency(self.A0, self.f_p1, self.f_p2)


def _part(name, A0, GBW, phase_margin, **kw) -> OpAmp:
    return OpAmp(
        name=name,
        A0=A0,
        GBW=GBW,
        f_p2=second_pole_for_phase_margin(A0, GBW, phase_margin),
        phase_margin=phase_margin,
        **kw,
    )


_TL072 = _part(
    "TL072",
    A0=200e3,  # AOL 200 V/mV typ, TL07xC
    GBW=5.25e6,  # all packages except NS/PS and TL07xM
    phase_margin=56.0,  # G = +1, RL = 10 kohm, CL = 20 pF
    slew=20e6,  # TL07xC, VI = 10 V, CL = 100 pF, RL = 2 kohm
    supply=15.0,
    supply_range=(2.25, 20.0),  # VS = 4.5 V to 40 V (all except NS/PS packages and TL07xM)
    swing=13.5,  # VOM typ, RL = 10 kohm
    swing_load=10e3,
    i_limit=26e-3,
    r_out=125.0,  # ZO open-loop, f = 1 MHz, IO = 0
    ib=65e-12,
    ios=5e-12,
    vos=3e-3,
    datasheet=(
        "TL072 (TL07xC), Texas Instruments SLOS080V (Sep 1978, revised Apr 2023): tables 6.3 (recommended "
        "supply), 6.8 (DC, VS = +/-15 V, 25 C) and 6.9 (AC, VS = +/-15 V, 25 C); typical values"
    ),
    notes=(
        "i_limit: table 6.8/6.9 give no short-circuit current for TL07xC; the 26 mA is ISC of table 6.7 "
        "(TL07xH, same document), whose AC figures (GBW 5.25 MHz, SR 20 V/us, PM 56 deg, ZO 125 ohm) table 6.9 "
        "repeats for TL07xC. r_out: ZO at 1 MHz used as a resistance. f_p2: from the 56 deg phase margin."
    ),
)

_OPA2134 = _part(
    "OPA2134",
    A0=1e6,  # AOL 120 dB typ, RL = 2 kohm and 10 kohm
    GBW=8e6,
    phase_margin=60.0,  # ASSUMED: the datasheet tabulates no phase margin
    slew=20e6,
    supply=15.0,
    supply_range=(2.5, 18.0),
    swing=13.8,  # (V+) - 1.2 V at RL = 10 kohm (the smaller of the two sides)
    swing_load=10e3,
    i_limit=30e-3,  # sinking -30 mA (sourcing 36 mA)
    r_out=10.0,  # ZO open-loop, f = 10 kHz
    ib=5e-12,
    ios=2e-12,
    vos=1e-3,
    datasheet=(
        "OPA2134 (OPAx134), Texas Instruments SBOS058B (Dec 1997, revised Aug 2024): table 5.3 (recommended "
        "supply) and table 5.7 (electrical characteristics, VS = +/-15 V, RL = 2 kohm, 25 C); typical values"
    ),
    notes=(
        "f_p2: SBOS058B tabulates no phase margin; 60 deg is an assumption (read the open-loop phase plot, "
        "figure 5-9, to refine). swing: the output rows give (V+) - 1.2 V and (V-) + 0.5 V at 10 kohm as limits, "
        "the model is symmetric and uses the smaller side (13.8 V, also the AOL test range). i_limit: the smaller "
        "of +36/-30 mA. r_out: open-loop ZO at 10 kHz used as a resistance."
    ),
)

_OPA547 = _part(
    "OPA547",
    A0=10 ** (115 / 20),  # AOL 115 dB typ, VO = +/-25 V, RL = 1 kohm, f = 10 Hz
    GBW=1e6,  # RL = 50 ohm
    phase_margin=60.0,  # ASSUMED: the datasheet tabulates no phase margin
    slew=6e6,  # G = 1, 50 Vpp, RL = 50 ohm
    supply=30.0,
    supply_range=(4.0, 30.0),  # dual supply +/-4 V to +/-30 V
    swing=28.5,  # (V+) - 1.5 V typ at IO = 0.1 A
    swing_load=285.0,  # 28.5 V / 0.1 A
    i_limit=0.375,  # ILIM = 5000 * 4.75 V / (31.6 kohm + RCL) with RCL = 31.6 kohm: the table's setting
    r_out=1.0,  # slope of the output rows: (1.9 V - 1.5 V) / (0.5 A - 0.1 A)
    ib=-100e-9,  # IB typ -100 nA (flows out of the inputs)
    ios=5e-9,
    vos=1e-3,
    datasheet=(
        "OPA547 (high-voltage, high-current), Texas Instruments SBOS056F (Jan 2002, revised Jul 2005): features "
        "(supply range) and electrical characteristics, TCASE = 25 C, VS = +/-30 V; typical values"
    ),
    notes=(
        "i_limit: user-set by a resistor (0 to 0.75 A); 0.375 A is the table's test setting RCL = 31.6 kohm. "
        "r_out: not tabulated; the slope of the typical output-voltage rows, (V+) - 1.5 V at 0.1 A and (V+) - "
        "1.9 V at 0.5 A. swing: positive side at 0.1 A (negative side (V-) + 0.8 V). f_p2: no phase margin "
        "tabulated; 60 deg is an assumption. Stands in for the OPA454/OPA552 as the headroom part."
    ),
)

CATALOGUE = MappingProxyType({p.name: p for p in (_TL072, _OPA2134, _OPA547)})
"""Read-only mapping part name -> :class:`OpAmp` of the catalogued parts."""


def opamp_by_name(name) -> OpAmp:
    """The catalogue record of part ``name`` (case-insensitive).

    Parameters
    ----------
    name : str
        Part number, e.g. ``"TL072"``.

    Returns
    -------
    OpAmp

    Raises
    ------
    ValueError
        ``name`` is not in :data:`CATALOGUE` (the message lists the valid names).
    """
    if isinstance(name, str):
        for key, part in CATALOGUE.items():
            if key.lower() == name.lower():
                return part
    raise ValueError(f"unknown op-amp part {name!r}; the catalogue holds: {', '.join(CATALOGUE)}")


__all__ = [
    "OpAmp",
    "CATALOGUE",
    "opamp_by_name",
    "second_pole_for_phase_margin",
    "two_pole_unity_gain_frequency",
]
