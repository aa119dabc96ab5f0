"""Negative impedance converter (NIC) of the paper's Fig. 12, Eqs. (39)-(41), in both port orientations.

Orientation ``"scs"`` (the paper's Fig. 12, the default; terminals ``p`` = input, ``n`` = reference; the
op-amp output ``o`` is referenced to ``n``)::

    op-amp + input -> p        R2: output o -> inverting input m   (feedback resistor)
    op-amp - input -> m        R1: inverting input m -> n
    Zn: output o -> p

Orientation ``"ocs"`` (the op-amp inputs swapped: the port on the inverting input)::

    op-amp - input -> p        R2: output o -> non-inverting input m
    op-amp + input -> m        R1: non-inverting input m -> n
    Zn: output o -> p

The node ``m`` is the R1/R2 divider tap in both (the netlist writer's ``<U>_m``). Swapping the inputs is
``A -> -A``: the ideal ``Z_in = -Zn R1/R2`` is the same, the finite-gain forms differ, and so does
stability (Linvill 1953): with the single-pole model ``"scs"`` is short-circuit stable (``Z_in`` has a
right-half-plane pole and a left-half-plane zero: it needs a low impedance at its port) and ``"ocs"`` is
open-circuit stable (RHP zero, LHP pole: it needs a high impedance). See docs/circuits.md section 2.

Ideal op-amp: ``V_o = V_p (1 + R2/R1)`` (Eq. 39), the current into ``p`` is ``I = (V_p - V_o)/Zn =
-V_p (R2/R1)/Zn`` (Eq. 40) and ``Z_in = V_p / I = -Zn R1 / R2`` (Eq. 41; the paper's middle term
``V_S/(-I_S)`` has a sign slip, see docs/circuits.md). Finite gain ``A`` (``V_o = A (V_+ - V_-)``)::

    Z_in = Zn (R1 + R2 + A R1) / (R1 + R2 - A R2)

(``"scs"``; ``"ocs"``: ``Z_in = Zn (R1 + R2 - A R1) / (R1 + R2 + A R2)``) and single pole
``A(s) = A0 / (1 + s A0 / (2 pi GBW))``, which keeps ``Z_in`` rational in ``s``. The closed forms are derived
(and tested) with an lcapy circuit holding a controlled source (:func:`nic_impedance_symbolic`).
SI units: ohm, Hz; ``s`` in rad/s.
"""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import OnePort, check_name

#: NIC port orientations: "scs" = port at the op-amp + input (short-circuit stable, Fig. 12),
#: "ocs" = port at the - input (open-circuit stable)
ORIENTATIONS = ("scs", "ocs")


def check_orientation(orientation, what: str = "orientation") -> str:
    """Check a NIC port orientation.

    Parameters
    ----------
    orientation : {"scs", "ocs"}
        The candidate orientation.
    what : str
        Name of the parameter in the error message.

    Returns
    -------
    str
        ``orientation`` unchanged.

    Raises
    ------
    ValueError
        ``orientation`` is not one of :data:`ORIENTATIONS` (the message names the valid ones).
    """
    if not isinstance(orientation, str) or orientation not in ORIENTATIONS:
        raise ValueError(
            f"{what} must be one of {', '.join(map(repr, ORIENTATIONS))} ('scs': port at the "
            f"op-amp + input, short-circuit stable; 'ocs': port at the - input, open-circuit "
            f"stable); got {orientation!r}"
        )
    return orientation


def _gain_params(A0, GBW):
    if A0 is not None:
        A0 = v.positive("A0", A0)
    if GBW is not None:
        if A0 is None:
            raise ValueError(
                f"GBW needs A0: the single-pole model is A0 / (1 + s A0 / (2 pi GBW)); got GBW={GBW!r} with A0=None"
            )
        GBW = v.positive("GBW", GBW, "Hz")
    return A0, GBW


def opamp_symbol_values(active, values: dict) -> dict[str, float]:
    """``values`` plus the op-amp symbols ``A0_<name>``, ``GBW_<name>`` of an active one-port (NIC, GIC).

    Parameters
    ----------
    active : NIC or GIC
        The active node (its ``name``, ``A0`` and ``GBW``, Hz).
    values : dict of str to float
        Symbol values already collected.

    Returns
    -------
    dict of str to float
        A copy of ``values`` with ``A0_<name>`` (dimensionless) and ``GBW_<name>`` (Hz) where set.
    """
    out = dict(values)
    if active.A0 is not None:
        out[f"A0_{active.name}"] = active.A0
    if active.GBW is not None:
        out[f"GBW_{active.name}"] = active.GBW
    return out


def opamp_gain_s(s, A0: float | None, GBW: float | None):
    """Open-loop op-amp gain at complex frequency ``s``.

    Parameters
    ----------
    s : complex or array_like
        Laplace variable, rad/s.
    A0 : float or None
        Open-loop DC gain (dimensionless); None for the ideal op-amp.
    GBW : float or None
        Gain-bandwidth product, Hz; None for a flat gain ``A0``.

    Returns
    -------
    None or ndarray of complex
        None for the ideal op-amp (infinite gain); ``A0`` broadcast to ``s``; or the single-pole gain
        ``A0 / (1 + s A0 / (2 pi GBW))`` (pole at ``GBW / A0`` Hz).
    """
    if A0 is None:
        return None
    if GBW is None:
        return A0 * np.ones_like(s)
    return A0 / (1.0 + s * A0 / (2.0 * np.pi * GBW))


def nic_impedance_s(Zn, R1, R2, s=None, A0=None, GBW=None, orientation="scs"):
    """Input impedance (ohm) of the NIC for impedance values ``Zn`` (ohm) at complex ``s`` (rad/s).

    No validation (internal hot path); see :func:`nic_impedance` for the checked public form.

    Parameters
    ----------
    Zn : complex or array_like
        Impedance of the converted network at ``s``, ohm.
    R1, R2 : float
        Gain resistors, ohm.
    s : complex or array_like, optional
        Laplace variable, rad/s (needed with ``GBW``).
    A0, GBW : float or None
        Op-amp model, see :func:`opamp_gain_s` (``GBW`` in Hz).
    orientation : {"scs", "ocs"}
        Port orientation.

    Returns
    -------
    ndarray of complex
        ``Z_in``, ohm.

    Raises
    ------
    ValueError
        ``GBW`` given without ``s``.
    """
    Zn = np.asarray(Zn, dtype=complex)
    if A0 is None:
        return -Zn * R1 / R2
    if GBW is not None and s is None:
        raise ValueError("s (or f) is required when GBW is given: the single-pole gain depends on frequency")
    A = opamp_gain_s(np.asarray(s if s is not None else 0.0, dtype=complex), A0, GBW)
    if orientation == "ocs":  # inputs swapped: A -> -A
        A = -A
    return Zn * (R1 + R2 + A * R1) / (R1 + R2 - A * R2)


def nic_impedance(Zn, R1, R2, A0=None, GBW=None, f=None, orientation="scs") -> np.ndarray:
    """Input impedance of the NIC of Fig. 12, numeric (Eqs. 39-41 and their finite-gain form).

    Parameters
    ----------
    Zn : OnePort or array_like of complex
        The converted impedance: a :class:`OnePort` (then ``f`` is required) or its impedance values in ohm
        (broadcast against ``f`` when ``f`` is given).
    R1, R2 : float
        Gain resistors, ohm, > 0. R2 is the feedback resistor (op-amp output to inverting input), R1 goes from
        the inverting input to the reference terminal: ideal ``Z_in = -Zn R1 / R2``.
    A0 : float or None
        Open-loop DC gain (> 0). None: ideal op-amp.
    GBW : float or None
        Gain-bandwidth product, Hz (> 0; needs ``A0``): single-pole gain ``A0 / (1 + j f A0 / GBW)``.
    f : float or array_like, optional
        Frequency, Hz (> 0). Required when ``Zn`` is a OnePort or ``GBW`` is given.
    orientation : {"scs", "ocs"}
        Port at the op-amp + input (Fig. 12) or at the - input (module docstring).

    Returns
    -------
    numpy.ndarray of complex
        ``Z_in`` in ohm.

    Raises
    ------
    TypeError
        ``Zn`` is neither a OnePort nor numeric, or a parameter is not a real number.
    ValueError
        ``R1``, ``R2``, ``A0`` or ``GBW`` not finite and > 0; ``GBW`` without ``A0``; unknown
        ``orientation``; an invalid ``f``; ``f`` missing when ``Zn`` is a OnePort or ``GBW`` is given; ``Zn``
        empty or non-finite.
    """
    R1 = v.positive("R1", R1, "ohm")
    R2 = v.positive("R2", R2, "ohm")
    A0, GBW = _gain_params(A0, GBW)
    check_orientation(orientation)
    if f is not None:
        f = v.frequency(f)
    if isinstance(Zn, OnePort):
        if f is None:
            raise ValueError("f (Hz) is required when Zn is a OnePort")
        zn = Zn.impedance(f)
    else:
        try:
            zn = np.asarray(Zn, dtype=complex)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"Zn must be a OnePort or an array of complex impedances (ohm); got {Zn!r}") from exc
        if zn.size == 0:
            raise ValueError("Zn must contain at least one impedance value (ohm); got an empty array")
        if not np.all(np.isfinite(zn)):
            bad = zn[~np.isfinite(zn)].flat[0]
            raise ValueError(f"Zn must be finite (ohm); got a non-finite value {bad!r}")
        if GBW is not None and f is None:
            raise ValueError("f (Hz) is required when GBW is given: the single-pole gain depends on frequency")
    s = None if f is None else 2j * np.pi * f
    return np.asarray(nic_impedance_s(zn, R1, R2, s=s, A0=A0, GBW=GBW, orientation=orientation), dtype=complex)


# --- symbolic ----------------------------------------------------------------------------------------
@functools.lru_cache(maxsize=4)
def nic_generic(orientation: str = "scs"):
    """The NIC's input impedance solved by lcapy from a netlist with a VCVS op-amp of gain ``A``.

    Cached (lcapy's solve is slow). Imports lcapy lazily.

    Parameters
    ----------
    orientation : {"scs", "ocs"}
        "scs" (+ input at the port p) or "ocs" (- input at p, + input at the divider tap m).

    Returns
    -------
    Z : sympy.Expr
        Input impedance in the (lcapy) symbols ``Zn``, ``R1``, ``R2``, ``A``.
    symbols : dict of str to sympy.Symbol
        The symbols by name.

    Raises
    ------
    ValueError
        Unknown ``orientation``.
    """
    import lcapy
    import sympy

    inputs = "1 2" if check_orientation(orientation) == "scs" else "2 1"
    cct = lcapy.Circuit(f"""
P 1 0
Zn 3 1 Zn
R2 3 2 R2
R1 2 0 R1
E1 3 0 opamp {inputs} A
""")
    # node 1 = p, 0 = n, 3 = op-amp output o, 2 = divider tap m; E ... opamp (+ in) (- in) gain
    z = sympy.cancel(cct.impedance(1, 0).sympy)
    syms = {sym.name: sym for sym in z.free_symbols}
    return z, syms


@functools.lru_cache(maxsize=4)
def _nic_generic_ideal(orientation: str = "scs"):
    import sympy

    z, syms = nic_generic(orientation)
    return sympy.limit(z, syms["A"], sympy.oo)


_SYMBOL_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")


def _to_sympy(x, what):
    import lcapy
    import sympy

    if isinstance(x, str):
        if not _SYMBOL_RE.match(x):
            raise ValueError(f"{what} symbol name must match {_SYMBOL_RE.pattern}; got {x!r}")
        return lcapy.expr(x).sympy
    if isinstance(x, sympy.Basic):
        return x
    return sympy.Float(v.finite(what, x), 17)


def nic_impedance_symbolic(Zn="Zn", R1="R1", R2="R2", A0=None, GBW=None, orientation="scs"):
    """Symbolic input impedance of the NIC (sympy expression in lcapy's ``s``), from lcapy's solution of the
    circuit with a controlled source (:func:`nic_generic`).

    Each argument may be a number (ohm, Hz), a symbol name (str) or a sympy expression; ``Zn`` may also be a
    :class:`OnePort` (its numeric :attr:`OnePort.expr`). ``A0=None`` gives the ideal op-amp as the limit
    ``A -> oo`` of the finite-gain solution; ``A0`` alone a flat gain; ``A0`` and ``GBW`` the single-pole gain
    ``A0 / (1 + s A0 / (2 pi GBW))``. Pass ``A0="A"`` to keep a symbolic gain.

    Parameters
    ----------
    Zn : str, number, sympy expression or OnePort
        Converted impedance (ohm).
    R1, R2 : str, number or sympy expression
        Gain resistors (ohm; numbers must be > 0).
    A0 : str, number, sympy expression or None
        Open-loop DC gain; None for the ideal op-amp.
    GBW : str, number, sympy expression or None
        Gain-bandwidth product (Hz); needs ``A0``.
    orientation : {"scs", "ocs"}
        See the module docstring; each orientation is solved by lcapy from its own netlist.

    Returns
    -------
    sympy.Expr
        ``Z_in`` as a rational function of lcapy's ``s`` (rad/s).

    Raises
    ------
    TypeError
        A numeric argument is not a real number.
    ValueError
        An invalid symbol name, a non-finite number, ``R1`` or ``R2`` not > 0, ``GBW`` without ``A0``, or an
        unknown ``orientation``.
    """
    import lcapy
    import sympy

    if isinstance(Zn, OnePort):
        zn = Zn.expr
    else:
        zn = _to_sympy(Zn, "Zn")
    r1, r2 = _to_sympy(R1, "R1"), _to_sympy(R2, "R2")
    if not isinstance(R1, str | sympy.Basic):
        v.positive("R1", R1, "ohm")
    if not isinstance(R2, str | sympy.Basic):
        v.positive("R2", R2, "ohm")
    if GBW is not None and A0 is None:
        raise ValueError(f"GBW needs A0; got GBW={GBW!r} with A0=None")
    z, syms = nic_generic(check_orientation(orientation))
    repl = {syms["Zn"]: zn, syms["R1"]: r1, syms["R2"]: r2}
    if A0 is None:
        return _nic_generic_ideal(orientation).xreplace(repl)
    a0 = _to_sympy(A0, "A0")
    if GBW is None:
        gain = a0
    else:
        gain = a0 / (1 + lcapy.s.sympy * a0 / (2 * sympy.pi * _to_sympy(GBW, "GBW")))
    repl[syms["A"]] = gain
    return sympy.cancel(sympy.together(z.xreplace(repl)))


@dataclass(frozen=True, repr=False)
class NIC(OnePort):
    """One-port realised by a NIC (Fig. 12): ``Z_in = -Zn R1 / R2`` with an ideal op-amp.

    Terminal a of the one-port is the NIC's ``p`` (one end of ``Zn``; the op-amp + input for ``"scs"``, the
    - input for ``"ocs"``); terminal b is ``n`` (R1's grounded end, and the reference of the op-amp
    output). Put NICs at the grounded end of a series chain. Node map (netlist writer names ``<U>_m``,
    ``<U>_o``): ``scs``: + in = p, - in = m, R2 o-m, R1 m-n, Zn o-p; ``ocs``: - in = p, + in = m, R2 o-m,
    R1 m-n, Zn o-p.

    Parameters
    ----------
    Zn : OnePort
        Positive-element network between the op-amp output and the input terminal ``p``.
    R1, R2 : float
        Gain-setting resistors, ohm (> 0). R1 from the inverting input to ``n``; R2 from the output to it.
    name : str
        Instance name of the op-amp (e.g. ``"U1"``), a safe identifier.
    A0 : float or None
        Open-loop DC gain (None: ideal op-amp).
    GBW : float or None
        Gain-bandwidth product, Hz (single-pole model; needs ``A0``).
    orientation : {"scs", "ocs"}
        ``"scs"`` (default, Fig. 12): short-circuit stable, for a NIC whose port faces a low impedance (e.g.
        a negative capacitance across the patch); ``"ocs"``: open-circuit stable, for a port facing a high
        impedance (e.g. a negative capacitance in series with R and the patch). Same ideal impedance.

    Symbolic forms (:attr:`expr_symbolic`) use the symbols ``R1_<name>``, ``R2_<name>``, ``A0_<name>``,
    ``GBW_<name>``.

    Raises
    ------
    TypeError
        ``Zn`` is not a OnePort, or a numeric parameter is not a real number.
    ValueError
        ``R1``, ``R2``, ``A0`` or ``GBW`` not finite and > 0, ``GBW`` without ``A0``, an unsafe ``name`` or
        an unknown ``orientation``.
    """

    Zn: OnePort
    R1: float
    R2: float
    name: str = "U1"
    A0: float | None = None
    GBW: float | None = None
    orientation: str = "scs"

    def __post_init__(self):
        if not isinstance(self.Zn, OnePort):
            raise TypeError(f"Zn must be a OnePort; got {self.Zn!r} ({type(self.Zn).__name__})")
        object.__setattr__(self, "R1", v.positive("R1", self.R1, "ohm"))
        object.__setattr__(self, "R2", v.positive("R2", self.R2, "ohm"))
        check_name(self.name, "NIC name")
        A0, GBW = _gain_params(self.A0, self.GBW)
        object.__setattr__(self, "A0", A0)
        object.__setattr__(self, "GBW", GBW)
        check_orientation(self.orientation)

    def impedance_s(self, s):
        """Input impedance (ohm) at complex ``s`` (rad/s); see :meth:`OnePort.impedance_s`."""
        return nic_impedance_s(
            self.Zn.impedance_s(s), self.R1, self.R2, s=s, A0=self.A0, GBW=self.GBW, orientation=self.orientation
        )

    def _poly(self):
        nz, dz = self.Zn._poly()
        r1, r2 = self.R1, self.R2
        if self.A0 is None:
            return -r1 * nz, r2 * dz
        a0 = self.A0 if self.orientation == "scs" else -self.A0  # swapped inputs: A -> -A
        if self.GBW is None:
            return (r1 + r2 + a0 * r1) * nz, (r1 + r2 - a0 * r2) * dz
        # multiply num and den by (s + wp): A (s + wp) = A0 wp
        wp = 2.0 * np.pi * self.GBW / self.A0
        fn = np.array([r1 + r2, (r1 + r2) * wp + a0 * wp * r1])
        fd = np.array([r1 + r2, (r1 + r2) * wp - a0 * wp * r2])
        return np.convolve(nz, fn), np.convolve(dz, fd)

    def elements(self):
        """The R/L/C elements of ``Zn``; see :meth:`OnePort.elements`."""
        return self.Zn.elements()

    active_kind = "NIC"

    def actives(self):
        """This NIC, then the active nodes inside ``Zn``; see :meth:`OnePort.actives`."""
        return [self, *self.Zn.actives()]

    def symbol_values(self) -> dict[str, float]:
        """Numeric values of this NIC's symbols in :attr:`expr_symbolic`.

        Returns
        -------
        dict of str to float
            ``R1_<name>``, ``R2_<name>`` (ohm) and, where set, ``A0_<name>``, ``GBW_<name>`` (Hz).
        """
        return opamp_symbol_values(self, {f"R1_{self.name}": self.R1, f"R2_{self.name}": self.R2})

    def _named(self, counters, taken):
        return NIC(self.Zn._named(counters, taken), self.R1, self.R2, self.name, self.A0, self.GBW, self.orientation)

    def _lcapy(self):
        import lcapy

        u = self.name
        z = nic_impedance_symbolic(
            self.Zn._lcapy().Z.sympy,
            f"R1_{u}",
            f"R2_{u}",
            A0=None if self.A0 is None else f"A0_{u}",
            GBW=None if self.GBW is None else f"GBW_{u}",
            orientation=self.orientation,
        )
        return lcapy.Z(lcapy.expr(z))

    def __repr__(self):
        extra = "" if self.A0 is None else f", A0={self.A0!r}"
        extra += "" if self.GBW is None else f", GBW={self.GBW!r}"
        extra += "" if self.orientation == "scs" else f", orientation={self.orientation!r}"
        return f"NIC({self.Zn!r}, R1={self.R1!r}, R2={self.R2!r}, name={self.name!r}{extra})"


__all__ = [
    "NIC",
    "nic_impedance",
    "nic_impedance_s",
    "nic_impedance_symbolic",
    "nic_generic",
    "opamp_gain_s",
    "ORIENTATIONS",
    "check_orientation",
]
