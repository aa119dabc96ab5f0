"""Realise a one-port with negative elements as positive R, L, C plus NICs (the paper's Fig. 13, Eqs. 42-43).

Rules (see docs/circuits.md):

1. A sub-tree whose leaves are all negative is realised as a whole by one NIC whose ``Zn`` is the same
   sub-tree with the magnitudes ``|value|`` (a negative series group -> series of magnitudes; a negative
   parallel group -> parallel of magnitudes; a lone negative element -> one element).
2. Inside a mixed series (or parallel) group, the all-negative children are gathered into one NIC (series or
   parallel of their magnitudes): ``-Z1 - Z2 = -(Z1 + Z2)`` and ``1/(-Z1) + 1/(-Z2) = -1/(1/Z1 + 1/Z2)``.
   Mixed children are realised recursively.
3. In every series chain the NIC-holding parts come last (series order does not change the impedance), so
   that a NIC's reference terminal ``n`` (op-amp output reference) sits at the grounded terminal b when
   possible. :func:`floating_nics` lists NICs for which that was impossible.
4. NICs are named ``U1, U2, ...`` inner ones first (children before the enclosing group), which gives the
   paper's order for Eq. (38): U1 = the series group ``Co + Lo2``, U2 = ``Cn``.
5. Port orientation (``orientation="auto"``, the default): each NIC gets the orientation whose op-amp
   ("fast") pole is stable by Linvill's rule at high frequency. With a single-pole op-amp the fast pole
   of the loop "NIC port + the impedance ``Z_ext`` it faces" is, for ``GBW`` well above the circuit's own
   natural frequencies, ``s ~ -2 pi GBW (R1/(R1+R2)) (1 - rho) / (1 + rho R1/R2)`` for ``"scs"`` and the
   negative of it for ``"ocs"``, where ``rho = lim_{s -> oo} Z_ext / |Z_neg|`` and ``|Z_neg|`` is the
   magnitude network being realised (``Z_in = -|Z_neg|``). So ``"scs"`` iff
   ``(1 - rho)/(1 + rho R1/R2) > 0`` (a port facing a lower impedance than it presents: e.g. a NC across
   the patch), else ``"ocs"`` (e.g. a NC in series with R and the patch: ``rho = oo``). ``Z_ext`` is
   computed from the tree with the other negative parts at their ideal values and the host (the patch
   capacitance, unknown here) as a short across a-b: at op-amp frequencies it is the smallest impedance
   there; for a NC right across the patch the exact comparison ``|Cn| < Cp`` is the ideal stability
   condition anyway. Undecidable cases (``rho`` = 1 or ``-R2/R1``, or no polynomial form) keep "scs".
   The rule is checked against the loop poles by
   :func:`shuntcircuit.stability.assess.choose_nic_orientation` (tests/test_nic_orientation.py).

With an ideal op-amp ``Z_in = -Zn R1 / R2``; ``Zn`` is scaled by ``k = R2 / R1`` (R, L times k, C divided
by k) so that the impedance is preserved exactly for any R1, R2 (for R1 = R2 the magnitudes are used
unchanged). Element names are kept. SI units: ohm, H, F, Hz.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._poly import trim
from shuntcircuit.circuits.nic import NIC, ORIENTATIONS, _gain_params, check_orientation
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series

ORIENTATION_MODES = ("auto", *ORIENTATIONS)

_SHORT = (np.zeros(1), np.ones(1))


def _zseries(x, y):
    return trim(np.polyadd(np.polymul(x[0], y[1]), np.polymul(y[0], x[1]))), trim(np.polymul(x[1], y[1]))


def _zparallel(x, y):
    return trim(np.polymul(x[0], y[0])), trim(np.polyadd(np.polymul(x[0], y[1]), np.polymul(y[0], x[1])))


def _zpolys(node: OnePort):
    num, den = node.polynomials(reduce=False)
    return trim(num), trim(den)


def _combine(polys, series: bool):
    out = polys[0]
    for q in polys[1:]:
        out = _zseries(out, q) if series else _zparallel(out, q)
    return out


def asymptotic_ratio(za, zb) -> float:
    """High-frequency ratio ``lim_{s -> oo} Za(s) / Zb(s)`` of two impedances.

    Parameters
    ----------
    za, zb : (array_like, array_like)
        ``(num, den)`` polynomial pairs in ``s`` (rad/s), highest power first (ohm).

    Returns
    -------
    float
        0, inf, or the ratio of leading coefficients when the degrees match (dimensionless); NaN if ``Zb``
        is identically zero.
    """
    top = trim(np.polymul(za[0], zb[1]))
    bot = trim(np.polymul(za[1], zb[0]))
    if not np.any(bot):
        return float("nan")
    if not np.any(top):
        return 0.0
    d = len(top) - len(bot)
    if d > 0:
        return float("inf")
    if d < 0:
        return 0.0
    return float(top[0] / bot[0])


def linvill_orientation(rho: float, k: float = 1.0) -> str:
    """NIC orientation whose fast (op-amp) pole is stable, by Linvill's rule at high frequency.

    Parameters
    ----------
    rho : float
        ``lim_{s -> oo} Z_ext / |Z_neg|`` (dimensionless; may be inf or NaN), see :func:`asymptotic_ratio`.
    k : float
        ``R2 / R1`` of the NIC.

    Returns
    -------
    {"scs", "ocs"}
        "scs" iff ``(1 - rho)/(1 + rho/k) > 0``, "ocs" iff it is < 0, "scs" when undecidable (NaN, or a zero
        denominator).
    """
    if np.isnan(rho):
        return "scs"
    if np.isinf(rho):
        return "ocs"  # (1 - rho)/(1 + rho/k) -> -k < 0 for rho -> +oo or -oo
    g = (1.0 - rho) / (1.0 + rho / k) if 1.0 + rho / k != 0 else 0.0
    return "ocs" if g < 0 else "scs"


def _is_active(node: OnePort) -> bool:
    return getattr(node, "active_kind", None) is not None


def _kind(node: OnePort) -> str:
    """'neg' (all leaves negative, no NIC/GIC), 'pos' (all positive, no NIC/GIC) or 'mixed'."""
    if node.actives():
        return "mixed"
    signs = {e.value < 0 for e in node.elements()}
    if signs == {True}:
        return "neg"
    if signs == {False}:
        return "pos"
    return "mixed"


def _magnitude(node: OnePort, k: float) -> OnePort:
    if isinstance(node, Element):
        scale = 1.0 / k if node.kind == "C" else k
        return Element(node.kind, abs(node.value) * scale, node.name)
    if isinstance(node, Series | Parallel):
        return type(node)(tuple(_magnitude(p, k) for p in node.parts))
    raise TypeError(f"cannot take the magnitude of {type(node).__name__}")


def realise(
    oneport: OnePort,
    R1: float = 10e3,
    R2: float = 10e3,
    A0: float | None = None,
    GBW: float | None = None,
    prefix: str = "U",
    orientation="auto",
) -> OnePort:
    """Turn a one-port with negative elements into positive R/L/C elements plus NIC nodes.

    Parameters
    ----------
    oneport : OnePort
        Tree of R, L, C (values may be negative). Existing NIC nodes are kept as they are; their ``Zn``
        must be positive.
    R1, R2 : float
        NIC gain resistors, ohm (> 0), used for every NIC.
    A0, GBW : float or None
        Op-amp model of every NIC: None = ideal; A0 = flat open-loop gain; A0 and GBW (Hz) = single pole.
        Only the ideal model preserves the impedance exactly.
    prefix : str
        Op-amp names are ``prefix + 1, 2, ...``.
    orientation : {"auto", "scs", "ocs"} or Mapping
        Port orientation of every new NIC (see :class:`~shuntcircuit.circuits.nic.NIC`): "auto" (default)
        applies Linvill's high-frequency rule per NIC (module docstring, rule 5); "scs"/"ocs" force one for
        all; a mapping ``{NIC name: "scs"|"ocs"}`` sets named NICs and leaves the others "auto". It does not
        change the ideal impedance, only which circuit is built (and its stability with real op-amps).

    Returns
    -------
    OnePort
        Equivalent tree (the :meth:`OnePort.named` copy of ``oneport``, so element names are stable) in
        which every NIC's ``Zn`` has only positive elements. A passive input comes back unchanged (named).

    Raises
    ------
    TypeError
        ``oneport`` is not a OnePort, or a numeric parameter is not a real number.
    ValueError
        ``R1``, ``R2``, ``A0`` or ``GBW`` not finite and > 0; ``GBW`` without ``A0``; a bad ``prefix`` or
        ``orientation``; a mapping naming a NIC the realisation does not create; an existing NIC whose ``Zn``
        has negative elements; or duplicate names in ``oneport`` (see :meth:`OnePort.named`).
    """
    if not isinstance(oneport, OnePort):
        raise TypeError(f"oneport must be a OnePort; got {oneport!r} ({type(oneport).__name__})")
    R1 = v.positive("R1", R1, "ohm")
    R2 = v.positive("R2", R2, "ohm")
    A0, GBW = _gain_params(A0, GBW)
    if not isinstance(prefix, str) or not prefix.isidentifier() or not prefix.isascii():
        raise ValueError(f"prefix must be a short ASCII identifier such as 'U'; got {prefix!r}")
    if isinstance(orientation, Mapping):
        chosen = {str(key): check_orientation(val, f"orientation[{key!r}]") for key, val in orientation.items()}
        mode = "auto"
    elif isinstance(orientation, str) and orientation in ORIENTATION_MODES:
        chosen, mode = {}, orientation
    else:
        raise ValueError(
            f"orientation must be one of {', '.join(map(repr, ORIENTATION_MODES))} or a mapping "
            f"{{NIC name: 'scs'|'ocs'}}; got {orientation!r}"
        )
    tree = oneport.named()
    for n in tree.nics():
        if n.Zn.has_negative:
            raise ValueError(f"NIC {n.name!r} already in the tree has negative elements in Zn; realise them first")
    taken = {n.name for n in tree.actives()}
    k = R2 / R1
    count = [0]

    def pick(name: str, zneg: OnePort, zext) -> str:
        if name in chosen:
            return chosen[name]
        if mode != "auto":
            return mode
        if zext is None:
            return "scs"
        try:
            rho = asymptotic_ratio(zext, _zpolys(_magnitude(zneg, 1.0)))
        except (ValueError, ZeroDivisionError, FloatingPointError):
            return "scs"
        return linvill_orientation(rho, k)

    def new_nic(zn: OnePort, zext) -> NIC:
        while True:
            count[0] += 1
            name = f"{prefix}{count[0]}"
            if name not in taken:
                taken.add(name)
                return NIC(_magnitude(zn, k), R1, R2, name, A0, GBW, pick(name, zn, zext))

    def ext_of(node: OnePort, zext, others):
        """Impedance seen by a part of ``node`` whose siblings are ``others`` (None: unknown)."""
        if zext is None or mode != "auto":
            return None
        try:
            if not others:
                return zext
            rest = _combine([_zpolys(p) for p in others], isinstance(node, Series))
            return _zseries(zext, rest) if isinstance(node, Series) else _zparallel(zext, rest)
        except (ValueError, ZeroDivisionError, FloatingPointError):
            return None

    def walk(node: OnePort, zext) -> OnePort:
        # zext: (num, den) of the impedance the node's terminals face (host shorted at a-b), or None
        kind = _kind(node)
        if kind == "pos" or _is_active(node):
            return node
        if kind == "neg":
            return new_nic(node, zext)
        # mixed Series/Parallel: recurse into mixed children first (inner NICs get the lower numbers)
        pos = [p for p in node.parts if _kind(p) == "pos"]
        mixed = [
            walk(p, ext_of(node, zext, [q for j, q in enumerate(node.parts) if j != i]))
            for i, p in enumerate(node.parts)
            if _kind(p) == "mixed"
        ]
        neg = [p for p in node.parts if _kind(p) == "neg"]
        group = []
        if neg:
            group = [
                new_nic(
                    neg[0] if len(neg) == 1 else type(node)(tuple(neg)),
                    ext_of(node, zext, [q for q in node.parts if _kind(q) != "neg"]),
                )
            ]
        parts = pos + mixed + group
        return parts[0] if len(parts) == 1 else type(node)(tuple(parts))

    out = walk(tree, _SHORT)
    unknown = sorted(set(chosen) - {n.name for n in out.nics()})
    if unknown:
        raise ValueError(
            f"orientation names NIC(s) {unknown} that the realisation does not create; it creates "
            f"{[n.name for n in out.nics()]}"
        )
    return out


def floating_nics(oneport: OnePort) -> list[str]:
    """Names of the NICs (and GICs) whose reference terminal is not the one-port's terminal b.

    In a series chain only the last part touches b; a NIC or GIC elsewhere would need floating op-amp outputs
    (fine in SPICE with a VCVS, not on a board with one ground).

    Parameters
    ----------
    oneport : OnePort
        A (realised) tree.

    Returns
    -------
    list of str
        Names of the floating NICs/GICs, in tree order (empty when every op-amp is referenced to b).
    """
    out: list[str] = []

    def walk(node: OnePort, at_b: bool):
        if _is_active(node):
            if not at_b:
                out.append(node.name)
            if isinstance(node, NIC):
                walk(node.Zn, False)
        elif isinstance(node, Series):
            for i, p in enumerate(node.parts):
                walk(p, at_b and i == len(node.parts) - 1)
        elif isinstance(node, Parallel):
            for p in node.parts:
                walk(p, at_b)

    walk(oneport, True)
    return out


__all__ = ["realise", "floating_nics", "asymptotic_ratio", "linvill_orientation", "ORIENTATION_MODES"]
