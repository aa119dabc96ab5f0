"""One-port circuits built from R, L, C with ``+`` (series) and ``|`` (parallel), as in lcapy.

One element tree serves every path, so they cannot drift apart:

* numeric: :meth:`OnePort.impedance` evaluates the tree with numpy (no sympy at call time);
* rational: :meth:`OnePort.polynomials` gives Z(s) = num(s) / den(s) as numpy coefficient arrays, built
  by recursive polynomial arithmetic (exact for R, L, C, series, parallel and NICs);
* symbolic: :attr:`OnePort.expr` / :attr:`OnePort.expr_symbolic` build the same tree in lcapy
  (imported lazily) and return sympy rational functions of the Laplace variable ``s``.

Element values may be negative (a negative capacitance or inductance is what the paper's design
needs; :mod:`shuntcircuit.circuits.realise` turns them into op-amp circuits). Values are SI: ohm, H, F.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._poly import padd, pmul, trim

NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,31}$")


def check_name(name: str, what: str = "name") -> str:
    """Accept only a safe identifier (letters, digits, underscore; starts with a letter; <= 32 chars).

    Names travel into SPICE netlists and sympy symbols; anything else could carry SPICE text.

    Parameters
    ----------
    name : str
        The candidate name, matching ``[A-Za-z][A-Za-z0-9_]{0,31}``.
    what : str
        What the name is for, used in the error message.

    Returns
    -------
    str
        ``name`` unchanged.

    Raises
    ------
    ValueError
        ``name`` is not a string or does not match the pattern.
    """
    if not isinstance(name, str) or not NAME_RE.match(name):
        raise ValueError(
            f"{what} must match {NAME_RE.pattern} (letters, digits, '_'; starts with a letter); got {name!r}"
        )
    return name


def _operand(op: str, other, side: str = "right"):
    if not isinstance(other, OnePort):
        raise TypeError(
            f"{side} operand of {op!r} must be a OnePort (R, L, C, or a combination); "
            f"got {other!r} ({type(other).__name__})"
        )
    return other


def normalise_rational(num, den, reduce: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Tidy a rational function ``num(s) / den(s)`` (coefficients highest power first).

    Removes exactly-zero leading coefficients, and with ``reduce`` the common power of ``s`` (exactly-zero
    trailing coefficients of both, an exact cancellation); then scales so that ``den[0] == 1``. Nothing else
    is cancelled: common factors that are equal only to rounding (e.g. from ``Z | Z``) are kept, see
    docs/circuits.md.

    Parameters
    ----------
    num, den : array_like
        Coefficients of numerator and denominator, highest power of ``s`` first.
    reduce : bool
        Cancel the common power of ``s`` (default True).

    Returns
    -------
    num, den : ndarray
        Tidied coefficients with ``den[0] == 1``; ``([0], [1])`` for an identically zero numerator.

    Raises
    ------
    ValueError
        ``den`` is identically zero (an identically infinite impedance).
    """
    num = trim(num)
    den = trim(den)
    if not np.any(den):
        raise ValueError(
            "the denominator is identically zero: the one-port is an open circuit at every "
            "frequency (e.g. C | C' with C' = -C)"
        )
    if not np.any(num):
        return np.zeros(1), np.ones(1)
    if reduce:
        k = min(num.size - np.flatnonzero(num)[-1] - 1, den.size - np.flatnonzero(den)[-1] - 1)
        if k:
            num, den = num[:-k], den[:-k]
    lead = den[0]
    return num / lead + 0.0, den / lead + 0.0  # + 0.0 turns -0.0 into 0.0


class OnePort:
    """Base class of every two-terminal circuit (terminals ``a``, ``b``); subclasses are frozen dataclasses.

    ``x + y`` is the series connection and ``x | y`` the parallel connection; both flatten nested groups of
    the same kind, so ``a + b + c`` is one :class:`Series` of three parts. The base class has no
    parameters; the node types (:class:`Element`, :class:`Series`, :class:`Parallel`, NIC, GIC) define them.

    Raises
    ------
    TypeError
        An operand of ``+`` or ``|`` is not a OnePort.
    """

    # --- algebra -----------------------------------------------------------------------------
    def __add__(self, other: OnePort) -> Series:
        _operand("+", other)
        return Series(tuple(_flatten(Series, (self, other))))

    def __or__(self, other: OnePort) -> Parallel:
        _operand("|", other)
        return Parallel(tuple(_flatten(Parallel, (self, other))))

    def __radd__(self, other):
        _operand("+", other, "left")

    def __ror__(self, other):
        _operand("|", other, "left")

    # --- numeric -----------------------------------------------------------------------------
    def impedance(self, f) -> np.ndarray:
        """Complex impedance at frequency ``f``.

        Parameters
        ----------
        f : float or array_like
            Frequency, Hz (finite, > 0).

        Returns
        -------
        ndarray of complex
            Impedance, ohm, shape of ``f``.

        Raises
        ------
        TypeError, ValueError
            ``f`` is not a valid frequency (non-empty, finite, > 0 Hz).
        """
        f = v.frequency(f)
        return np.asarray(self.impedance_s(2j * np.pi * f), dtype=complex)

    def admittance(self, f) -> np.ndarray:
        """Complex admittance ``1 / Z`` at frequency ``f``.

        Parameters
        ----------
        f : float or array_like
            Frequency, Hz (finite, > 0).

        Returns
        -------
        ndarray of complex
            Admittance, S, shape of ``f``.

        Raises
        ------
        TypeError, ValueError
            ``f`` is not a valid frequency (non-empty, finite, > 0 Hz).
        """
        return 1.0 / self.impedance(f)

    def impedance_s(self, s):
        """Impedance at complex frequency ``s``, numpy-vectorised, unchecked (the hot path). Subclasses implement.

        Parameters
        ----------
        s : complex or array_like
            Laplace variable, rad/s.

        Returns
        -------
        complex or ndarray
            Impedance, ohm, shape of ``s``.

        Raises
        ------
        NotImplementedError
            On the abstract base class.
        """
        raise NotImplementedError

    # --- rational function -------------------------------------------------------------------
    def polynomials(self, reduce: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Impedance as a rational function ``Z(s) = num(s) / den(s)`` of the Laplace variable ``s`` (rad/s).

        Returns ``(num, den)``: float ndarrays of coefficients, highest power first (``numpy.polyval``
        convention), with ``den[0] == 1``. Built by recursive numpy polynomial arithmetic from the element
        tree (no sympy): exact for R, L, C, series, parallel and NICs (ideal, flat finite gain or single-pole
        op-amp). Exactly-zero leading coefficients are dropped; with ``reduce`` (default) the common power of
        ``s`` is cancelled too (exact). No other common factor is cancelled: e.g. ``Z | Z`` keeps the factor
        of ``Z``'s numerator in both (a hidden mode of the two branches), see docs/circuits.md.
        Units: ``num/den`` is in ohm for ``s`` in rad/s.

        Parameters
        ----------
        reduce : bool
            Cancel the common power of ``s`` (default True).

        Returns
        -------
        num, den : ndarray
            Coefficients, highest power first, ``den[0] == 1``.

        Raises
        ------
        ValueError
            The impedance is identically infinite (e.g. ``C | C'`` with ``C' = -C``).
        """
        num, den = self._poly()
        return normalise_rational(num, den, reduce=reduce)

    def admittance_polynomials(self, reduce: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """Admittance ``Y(s) = 1 / Z(s)`` as ``(num_Y, den_Y) = (den, num)`` of :meth:`polynomials`.

        The arrays are the same as those of :meth:`polynomials`, swapped (``num_Y[0] == 1``; ``den_Y`` is not
        re-normalised).

        Parameters
        ----------
        reduce : bool
            Cancel the common power of ``s`` (default True).

        Returns
        -------
        num_Y, den_Y : ndarray
            Coefficients of ``Y(s)`` (S for ``s`` in rad/s), highest power first.

        Raises
        ------
        ValueError
            The impedance is identically zero (a short circuit) or identically infinite.
        """
        num, den = self.polynomials(reduce=reduce)
        if not np.any(num):
            raise ValueError("the impedance is identically zero (a short circuit): it has no admittance")
        return den, num

    def _poly(self) -> tuple[np.ndarray, np.ndarray]:
        raise NotImplementedError

    # --- structure -----------------------------------------------------------------------------
    def elements(self) -> list[Element]:
        """Leaf R/L/C elements, depth first, left to right (inside a NIC: the elements of its ``Zn``).

        Returns
        -------
        list of Element

        Raises
        ------
        NotImplementedError
            On the abstract base class.
        """
        raise NotImplementedError

    def actives(self) -> list:
        """Active nodes (NICs and GICs, anything with op-amps), depth first, left to right.

        Returns
        -------
        list
            NIC and GIC nodes (empty for a passive one-port).
        """
        return []

    def nics(self) -> list:
        """NIC nodes of the tree, depth first, left to right.

        Returns
        -------
        list of NIC
            Empty for a passive one-port.
        """
        return [a for a in self.actives() if getattr(a, "active_kind", None) == "NIC"]

    def gics(self) -> list:
        """GIC (synthetic inductor) nodes of the tree, depth first, left to right.

        Returns
        -------
        list of GIC
        """
        return [a for a in self.actives() if getattr(a, "active_kind", None) == "GIC"]

    @property
    def has_negative(self) -> bool:
        """True if any leaf element has a negative value (an active circuit is needed)."""
        return any(e.value < 0 for e in self.elements())

    def named(self) -> OnePort:
        """Copy in which every unnamed element gets a deterministic name (R1, R2, ..., L1, C1, ...).

        Returns
        -------
        OnePort
            The same tree with every element named (names already present are kept).

        Raises
        ------
        ValueError
            Two elements share a name but not a kind and value, or two NICs/GICs share a name.
        """
        counters: dict[str, int] = {}
        taken = {e.name for e in self.elements() if e.name}
        tree = self._named(counters, taken)
        seen: dict[str, Element] = {}
        for e in tree.elements():
            if e.name in seen and (seen[e.name].kind, seen[e.name].value) != (e.kind, e.value):
                raise ValueError(f"element name {e.name!r} is used twice with different kinds or values")
            seen[e.name] = e
        act_names = [n.name for n in tree.actives()]
        dup = sorted({n for n in act_names if act_names.count(n) > 1})
        if dup:
            raise ValueError(f"NIC/GIC names must be unique; {dup} used more than once")
        return tree

    def _named(self, counters, taken):
        raise NotImplementedError

    def values(self) -> dict[str, float]:
        """Mapping of element name -> value of the :meth:`named` tree (R/L/C leaves only).

        Returns
        -------
        dict of str to float
            Values in ohm, H or F.

        Raises
        ------
        ValueError
            As :meth:`named`.
        """
        return {e.name: e.value for e in self.named().elements()}

    def parameters(self) -> dict[str, float]:
        """All numeric parameters of the :meth:`named` tree by symbol name: the element values of
        :meth:`values` plus, for each NIC ``U``, ``R1_U``, ``R2_U`` (ohm) and, if set, ``A0_U`` and
        ``GBW_U`` (Hz); for each GIC ``G``, ``L_G`` (H), ``R_G`` (ohm) and likewise ``A0_G``, ``GBW_G``.

        These are the symbols of :attr:`expr_symbolic`.

        Returns
        -------
        dict of str to float
            Values in SI units (ohm, H, F, Hz; ``A0`` dimensionless).

        Raises
        ------
        ValueError
            A NIC/GIC symbol clashes with an element name, or as :meth:`named`.
        """
        tree = self.named()
        out = dict(tree.values())
        for n in tree.actives():
            for key, val in n.symbol_values().items():
                if key in out:
                    raise ValueError(f"NIC/GIC parameter symbol {key!r} clashes with another name")
                out[key] = val
        return out

    # --- symbolic (lcapy / sympy, imported lazily) -------------------------------------------
    def to_lcapy(self):
        """The same circuit as an lcapy one-port with symbolic element names (NICs as symbolic impedances).

        Imports lcapy (lazily, on first use).

        Returns
        -------
        lcapy.oneport.OnePort
            The lcapy network of the :meth:`named` tree.
        """
        return self.named()._lcapy()

    def _lcapy(self):
        raise NotImplementedError

    def _sympy_z(self):
        import sympy

        return sympy.cancel(sympy.together(self.to_lcapy().Z.sympy))

    @property
    def expr_symbolic(self):
        """Impedance as a sympy rational function of ``s`` (numerator / denominator, each collected in powers
        of ``s``) with the element names (and NIC parameters, see :meth:`parameters`) as symbols."""
        import sympy

        z = self._sympy_z()
        s = _find_s(z)
        num, den = sympy.fraction(z)
        if s is None:
            return num / den
        return sympy.collect(sympy.expand(num), s) / sympy.collect(sympy.expand(den), s)

    @property
    def expr(self):
        """Impedance as a sympy rational function of ``s`` with the numeric values substituted.

        The exact symbolic form is cancelled first, then values are substituted (as 17-digit Floats) and the
        result is written as ``num(s) / den(s)`` with the leading denominator coefficient 1.
        """
        import sympy

        z = self._sympy_z()
        vals = self.parameters()
        subs = {sym: sympy.Float(vals[sym.name], 17) for sym in z.free_symbols if sym.name in vals}
        z = z.subs(subs)
        s = _find_s(z)
        if s is None:
            return z
        num, den = sympy.fraction(sympy.together(z))
        pn, pd = sympy.Poly(sympy.expand(num), s), sympy.Poly(sympy.expand(den), s)
        lead = pd.LC()
        return (pn.as_expr() / lead) / (pd.as_expr() / lead).expand()

    @property
    def s(self):
        """The Laplace-variable symbol used in :attr:`expr` (lcapy's ``s``)."""
        import lcapy

        return lcapy.s.sympy


def _find_s(z):
    for sym in z.free_symbols:
        if sym.name == "s":
            return sym
    return None


def _flatten(cls, parts):
    for p in parts:
        if isinstance(p, cls):
            yield from p.parts
        else:
            yield p


@dataclass(frozen=True)
class Element(OnePort):
    """A single resistor (``kind='R'``), inductor (``'L'``) or capacitor (``'C'``).

    Parameters
    ----------
    kind : {"R", "L", "C"}
        Element type.
    value : float
        Resistance (ohm), inductance (H) or capacitance (F); finite and non-zero, negative allowed.
    name : str, optional
        A safe identifier (see :func:`check_name`); unnamed elements get names from :meth:`OnePort.named`.

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        Unknown ``kind``, ``value`` zero or non-finite, or an unsafe ``name``.
    """

    kind: str
    value: float
    name: str | None = None

    def __post_init__(self):
        if self.kind not in ("R", "L", "C"):
            raise ValueError(f"kind must be one of 'R', 'L', 'C'; got {self.kind!r}")
        unit = {"R": "ohm", "L": "H", "C": "F"}[self.kind]
        label = self.name if isinstance(self.name, str) and NAME_RE.match(self.name) else self.kind
        object.__setattr__(self, "value", v.nonzero(f"{label} value", self.value, unit))
        if self.name is not None:
            check_name(self.name, "element name")

    def impedance_s(self, s):
        """Impedance ``R``, ``s L`` or ``1/(s C)`` (ohm) at complex ``s`` (rad/s); see :meth:`OnePort.impedance_s`."""
        if self.kind == "R":
            return self.value * np.ones_like(s)
        if self.kind == "L":
            return s * self.value
        return 1.0 / (s * self.value)

    def _poly(self):
        if self.kind == "R":
            return np.array([self.value]), np.ones(1)
        if self.kind == "L":
            return np.array([self.value, 0.0]), np.ones(1)
        return np.ones(1), np.array([self.value, 0.0])

    def elements(self):
        """``[self]``; see :meth:`OnePort.elements`."""
        return [self]

    def _named(self, counters, taken):
        if self.name:
            return self
        while True:
            counters[self.kind] = counters.get(self.kind, 0) + 1
            name = f"{self.kind}{counters[self.kind]}"
            if name not in taken:
                taken.add(name)
                return Element(self.kind, self.value, name)

    def _lcapy(self):
        import lcapy

        return getattr(lcapy, self.kind)(self.name)

    def __repr__(self):
        nm = f", name={self.name!r}" if self.name else ""
        return f"{self.kind}({self.value!r}{nm})"


class _Composite(OnePort):
    parts: tuple

    def _check_parts(self):
        if isinstance(self.parts, list):  # accept a list (hashability needs a tuple)
            object.__setattr__(self, "parts", tuple(self.parts))
        if not isinstance(self.parts, tuple) or len(self.parts) < 2:
            raise ValueError(f"{type(self).__name__} needs a tuple of two or more OnePort parts; got {self.parts!r}")
        for i, p in enumerate(self.parts):
            if not isinstance(p, OnePort):
                raise TypeError(f"{type(self).__name__} part {i} must be a OnePort; got {p!r} ({type(p).__name__})")

    def elements(self):
        return [e for p in self.parts for e in p.elements()]

    def actives(self):
        return [n for p in self.parts for n in p.actives()]

    def _named(self, counters, taken):
        return type(self)(tuple(p._named(counters, taken) for p in self.parts))


@dataclass(frozen=True, repr=False)
class Series(_Composite):
    """Series connection of two or more one-ports (impedances add), chained from terminal a to terminal b in
    the order of ``parts`` (the netlist writer keeps that order; realise puts NICs last, next to b).

    Parameters
    ----------
    parts : tuple of OnePort
        Two or more parts (a list is accepted and stored as a tuple).

    Raises
    ------
    TypeError
        A part is not a OnePort.
    ValueError
        Fewer than two parts.
    """

    parts: tuple = field(default_factory=tuple)

    def __post_init__(self):
        self._check_parts()

    def impedance_s(self, s):
        """Sum of the parts' impedances (ohm) at complex ``s`` (rad/s); see :meth:`OnePort.impedance_s`."""
        return sum(p.impedance_s(s) for p in self.parts)

    def _poly(self):
        polys = [p._poly() for p in self.parts]
        num, den = polys[0]
        for n2, d2 in polys[1:]:
            num, den = padd(pmul(num, d2), pmul(n2, den)), pmul(den, d2)
        return num, den

    def _lcapy(self):
        out = self.parts[0]._lcapy()
        for p in self.parts[1:]:
            out = out + p._lcapy()
        return out

    def __repr__(self):
        return "(" + " + ".join(map(repr, self.parts)) + ")"


@dataclass(frozen=True, repr=False)
class Parallel(_Composite):
    """Parallel connection of two or more one-ports (admittances add), all between terminals a and b.

    Parameters
    ----------
    parts : tuple of OnePort
        Two or more parts (a list is accepted and stored as a tuple).

    Raises
    ------
    TypeError
        A part is not a OnePort.
    ValueError
        Fewer than two parts.
    """

    parts: tuple = field(default_factory=tuple)

    def __post_init__(self):
        self._check_parts()

    def impedance_s(self, s):
        """Inverse of the summed admittances (ohm) at complex ``s`` (rad/s); see :meth:`OnePort.impedance_s`."""
        return 1.0 / sum(1.0 / p.impedance_s(s) for p in self.parts)

    def _poly(self):
        polys = [p._poly() for p in self.parts]
        num, den = polys[0]
        for n2, d2 in polys[1:]:
            # 1/Z = D1/N1 + D2/N2
            num, den = pmul(num, n2), padd(pmul(den, n2), pmul(d2, num))
        return num, den

    def _lcapy(self):
        out = self.parts[0]._lcapy()
        for p in self.parts[1:]:
            out = out | p._lcapy()
        return out

    def __repr__(self):
        return "(" + " | ".join(map(repr, self.parts)) + ")"


def R(value: float, name: str | None = None) -> Element:
    """Resistor: an :class:`Element` of kind ``"R"``.

    Parameters
    ----------
    value : float
        Resistance, ohm (finite, non-zero; negative allowed).
    name : str, optional
        A safe identifier (see :func:`check_name`).

    Returns
    -------
    Element

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        ``value`` zero or non-finite, or an unsafe ``name``.
    """
    return Element("R", value, name)


def L(value: float, name: str | None = None) -> Element:
    """Inductor: an :class:`Element` of kind ``"L"``.

    Parameters
    ----------
    value : float
        Inductance, H (finite, non-zero; negative allowed).
    name : str, optional
        A safe identifier (see :func:`check_name`).

    Returns
    -------
    Element

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        ``value`` zero or non-finite, or an unsafe ``name``.
    """
    return Element("L", value, name)


def C(value: float, name: str | None = None) -> Element:
    """Capacitor: an :class:`Element` of kind ``"C"``.

    Parameters
    ----------
    value : float
        Capacitance, F (finite, non-zero; negative allowed).
    name : str, optional
        A safe identifier (see :func:`check_name`).

    Returns
    -------
    Element

    Raises
    ------
    TypeError
        ``value`` is not a real number.
    ValueError
        ``value`` zero or non-finite, or an unsafe ``name``.
    """
    return Element("C", value, name)


__all__ = ["OnePort", "Element", "Series", "Parallel", "R", "L", "C", "check_name", "normalise_rational"]
