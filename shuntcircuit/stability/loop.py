"""Stability of a shunted piezoelectric patch: loop poles, verdicts with evidence.

A shunt with negative elements is active and can oscillate. The natural frequencies of the electrical loop
with the patch mechanically blocked are the roots of ``s Cp + Y_sh(s) = 0``; with the patch on a plate they
are the eigenvalues of the coupled model (:mod:`shuntcircuit.coupled`, when present). Every verdict lists
which checks ran; a check that was asked for and did not run never yields "stable".

Two Python methods, built from the same one-port tree but sharing no arithmetic:

* ``"rational"``: ``Y_sh = N/D`` as polynomials, roots of ``s Cp D + N`` with ``s`` scaled by a
  characteristic frequency, common pole-zero factors of ``N/D`` removed (and reported);
* ``"mna"``: the tree flattened into a nodal netlist, natural frequencies = finite generalised eigenvalues
  of the modified-nodal-analysis pencil ``G + s C``. It also sees modes hidden from the port.

See docs/stability.md for definitions, Routh-Hurwitz derivations and the paper's Table 1 finding.
SI units: F, H, ohm; poles in 1/s (rad/s), frequencies in Hz, growth rates in 1/s.
"""

from __future__ import annotations

import math
import types
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series

#: relative tolerance (of the pole's magnitude, or of the loop's frequency scale) below which a real part
#: counts as zero (on the imaginary axis) rather than as growth or decay
REL_TOL = 1e-9

STATUSES = ("stable", "marginal", "unstable", "unconfirmed")


# ---------------------------------------------------------------------------------------------------------
# polynomial algebra (numpy coefficient arrays, highest power first)
# ---------------------------------------------------------------------------------------------------------
def _trim(p) -> np.ndarray:
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    return p[nz[0]:] if nz.size else np.zeros(1)


def _padd(a, b):
    return _trim(np.polyadd(a, b))


def _pmul(a, b):
    return _trim(np.polymul(a, b))


def admittance_polynomials(shunt: OnePort) -> tuple[np.ndarray, np.ndarray]:
    """``Y_sh(s) = num/den`` (numpy coefficients, highest power first, s in rad/s).

    From :meth:`OnePort.admittance_polynomials <shuntcircuit.circuits.oneport.OnePort.admittance_polynomials>`
    (exact recursive arithmetic on the element tree: R, L, C, series, parallel, NICs, GICs), zero leading
    coefficients trimmed.
    """
    if not isinstance(shunt, OnePort):
        raise TypeError(f"shunt must be a OnePort; got {type(shunt).__name__}")
    num, den = shunt.admittance_polynomials()
    return _trim(num), _trim(den)


def _scaled_roots(p) -> tuple[np.ndarray, float, int]:
    """Roots of polynomial ``p`` (highest first) with s scaled by w0 = geometric mean of the root magnitudes.

    Exact zero roots (trailing zero coefficients) are split off first; returns (roots, w0, their count).
    """
    p = _trim(p)
    nz = np.flatnonzero(p)
    k0 = len(p) - 1 - nz[-1]  # number of exact zero roots
    q = p[: len(p) - k0]
    n = len(q) - 1
    if n <= 0:
        return np.zeros(k0, dtype=complex), 1.0, k0
    w0 = abs(q[-1] / q[0]) ** (1.0 / n)
    if not (np.isfinite(w0) and w0 > 0):
        w0 = 1.0
    qs = q * w0 ** np.arange(n, -1, -1)  # coefficient of z^k gets w0^k (s = w0 z)
    qs = qs / np.max(np.abs(qs))
    r = np.roots(qs) * w0
    return np.concatenate([r.astype(complex), np.zeros(k0, dtype=complex)]), w0, k0


def _match(a: np.ndarray, b: np.ndarray, rtol: float, scale: float):
    """Greedy one-to-one matching of complex values; returns (pairs, unmatched_a, unmatched_b)."""
    a = list(np.asarray(a, dtype=complex))
    b = list(np.asarray(b, dtype=complex))
    pairs = []
    for x in sorted(a, key=abs):
        if not b:
            break
        d = [abs(x - y) for y in b]
        j = int(np.argmin(d))
        if d[j] <= rtol * max(abs(x), abs(b[j]), scale):
            pairs.append((x, b.pop(j)))
    ua = list(a)
    for x, _ in pairs:
        for i, y in enumerate(ua):
            if y == x:
                ua.pop(i)
                break
    return pairs, np.array(ua, dtype=complex), np.array(b, dtype=complex)


def _loop_poles_rational(shunt: OnePort, Cp: float):
    yn, yd = admittance_polynomials(shunt)
    char = _padd(_pmul([Cp, 0.0], yd), yn)
    if np.all(char == 0):
        raise ValueError("the loop s Cp + Y_sh(s) is identically zero (e.g. Cp + Cn = 0 with nothing else)")
    roots, w0, k0 = _scaled_roots(char)
    zeros = _scaled_roots(yn)[0]
    poles = _scaled_roots(yd)[0]
    # a common factor of N and D is a root of s Cp D + N too, but no mode of the port: remove it, report it
    common, _, _ = _match(zeros, poles, 1e-7, 1e-9 * w0)
    cancelled = []
    for z, _p in common:
        pairs, rest, _ = _match(roots, np.array([z]), 1e-6, 1e-9 * w0)
        if pairs:
            roots = rest
            cancelled.append(pairs[0][0])
            if pairs[0][0] == 0:
                k0 -= 1
    return np.sort_complex(roots), np.array(cancelled, dtype=complex), w0, k0


# ---------------------------------------------------------------------------------------------------------
# MNA pencil (second, independent method; also used by the netlist reader for controlled sources)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Branch:
    """A linear netlist element for :func:`mna_poles`. Nodes are ints, 0 = ground.

    kind: ``"R"``, ``"L"``, ``"C"`` (value in ohm/H/F), ``"V"`` (0 V short), ``"E"`` (VCVS, value = gain,
    ``ctrl`` = (nc+, nc-)), ``"G"`` (VCCS, value = transconductance S), ``"OPAMP"`` (nodes = (in+, in-),
    ``ctrl`` = (out, ref), value = A0 or inf for a nullor, ``tau`` = A0 / (2 pi GBW) in s).
    """

    kind: str
    n1: int
    n2: int
    value: float = 0.0
    ctrl: tuple[int, int] | None = None
    tau: float = 0.0


def _flatten(port: OnePort, a: int, b: int, nodes: list[int], out: list[Branch]) -> None:
    from shuntcircuit.circuits.nic import NIC

    def new():
        nodes[0] += 1
        return nodes[0]

    if isinstance(port, Element):
        out.append(Branch(port.kind, a, b, port.value))
    elif isinstance(port, Series):
        prev = a
        for i, p in enumerate(port.parts):
            nxt = b if i == len(port.parts) - 1 else new()
            _flatten(p, prev, nxt, nodes, out)
            prev = nxt
    elif isinstance(port, Parallel):
        for p in port.parts:
            _flatten(p, a, b, nodes, out)
    elif isinstance(port, NIC):
        o, m = new(), new()
        _flatten(port.Zn, o, a, nodes, out)  # Zn: output -> p
        out.append(Branch("R", o, m, port.R2))
        out.append(Branch("R", m, b, port.R1))
        a0 = math.inf if port.A0 is None else port.A0
        tau = 0.0 if port.GBW is None else port.A0 / (2.0 * math.pi * port.GBW)
        # "scs": + input at p, - input at m; "ocs": inputs swapped; output referenced to n in both
        ins = (a, m) if getattr(port, "orientation", "scs") == "scs" else (m, a)
        out.append(Branch("OPAMP", *ins, a0, (o, b), tau))
    elif getattr(port, "active_kind", None) == "GIC":
        # Antoniou GIC (circuits/gic.py): a-Z1-2-Z2-3-Z3-4-Z4(C)-5-Z5-b; OA1 out 2 (+5, -3), OA2 out 4 (+a, -3)
        n2, n3, n4, n5 = new(), new(), new(), new()
        for p_, q_, kind, val in ((a, n2, "R", port.R), (n2, n3, "R", port.R), (n3, n4, "R", port.R),
                                  (n4, n5, "C", port.C), (n5, b, "R", port.R)):
            out.append(Branch(kind, p_, q_, val))
        a0 = math.inf if port.A0 is None else port.A0
        tau = 0.0 if port.GBW is None else port.A0 / (2.0 * math.pi * port.GBW)
        out.append(Branch("OPAMP", n5, n3, a0, (n2, b), tau))
        out.append(Branch("OPAMP", a, n3, a0, (n4, b), tau))
    else:
        raise TypeError(f"shunt: cannot flatten {type(port).__name__} into a netlist")


def oneport_branches(shunt: OnePort, Cp: float | None = None) -> tuple[list[Branch], int]:
    """Flatten a one-port between node 1 (a) and ground, plus ``Cp`` across it.

    Returns (branches, number of non-ground nodes)."""
    nodes = [1]
    out: list[Branch] = []
    _flatten(shunt, 1, 0, nodes, out)
    if Cp is not None:
        out.append(Branch("C", 1, 0, Cp))
    return out, nodes[0]


def mna_poles(branches: Sequence[Branch], n_nodes: int | None = None, return_nullity: bool = False):
    """Natural frequencies (1/s) of a linear network: finite eigenvalues of ``(G + s C) x = 0``.

    The pencil is scaled (frequency and row/column equilibration) before the QZ solve; infinite
    eigenvalues (algebraic constraints) are discarded. With ``return_nullity`` also the nullity of ``G``
    (the geometric multiplicity of s = 0: independent conserved charges/fluxes).
    """
    import scipy.linalg

    if n_nodes is None:
        n_nodes = max(max(b.n1, b.n2, *(b.ctrl or (0, 0))) for b in branches)
    extra = [b for b in branches if b.kind in ("L", "V", "E", "OPAMP")]
    n = n_nodes + len(extra)
    G = np.zeros((n, n))
    Cm = np.zeros((n, n))

    def stamp(M, i, j, val):
        if i > 0 and j > 0:
            M[i - 1, j - 1] += val

    k = n_nodes
    for br in branches:
        p, q = br.n1, br.n2
        if br.kind in ("R", "C"):
            M, val = (G, 1.0 / br.value) if br.kind == "R" else (Cm, br.value)
            stamp(M, p, p, val)
            stamp(M, q, q, val)
            stamp(M, p, q, -val)
            stamp(M, q, p, -val)
        elif br.kind == "G":
            cp, cq = br.ctrl
            for node, sg in ((p, 1.0), (q, -1.0)):
                stamp(G, node, cp, sg * br.value)
                stamp(G, node, cq, -sg * br.value)
        else:
            row = k
            k += 1
            if br.kind == "OPAMP":
                o, r = br.ctrl  # source branch from r to o; its current enters o
                kcl = (o, r)
            else:
                kcl = (p, q)
            if kcl[0] > 0:
                G[kcl[0] - 1, row] += 1.0
            if kcl[1] > 0:
                G[kcl[1] - 1, row] -= 1.0
            if br.kind == "L":  # v_p - v_q - s L i = 0
                stamp(G, row + 1, p, 1.0)
                stamp(G, row + 1, q, -1.0)
                Cm[row, row] = -br.value
            elif br.kind == "V":
                stamp(G, row + 1, p, 1.0)
                stamp(G, row + 1, q, -1.0)
            elif br.kind == "E":  # v_p - v_q - gain (v_c+ - v_c-) = 0
                cp, cq = br.ctrl
                stamp(G, row + 1, p, 1.0)
                stamp(G, row + 1, q, -1.0)
                stamp(G, row + 1, cp, -br.value)
                stamp(G, row + 1, cq, br.value)
            else:  # op-amp: ideal v+ = v-; finite (1 + s tau)(v_o - v_r) = A0 (v+ - v-)
                o, r = br.ctrl
                if math.isinf(br.value):
                    stamp(G, row + 1, p, 1.0)
                    stamp(G, row + 1, q, -1.0)
                else:
                    stamp(G, row + 1, o, 1.0)
                    stamp(G, row + 1, r, -1.0)
                    stamp(Cm, row + 1, o, br.tau)
                    stamp(Cm, row + 1, r, -br.tau)
                    stamp(G, row + 1, p, -br.value)
                    stamp(G, row + 1, q, br.value)
    # frequency scale: ratio of typical G to typical C entries
    gs = np.abs(G[G != 0])
    cs = np.abs(Cm[Cm != 0])
    if cs.size == 0:
        return (np.zeros(0, dtype=complex), 0) if return_nullity else np.zeros(0, dtype=complex)
    w0 = math.exp(np.mean(np.log(gs)) - np.mean(np.log(cs))) if gs.size else 1.0
    Cs = Cm * w0
    for _ in range(4):  # equilibrate rows and columns of |G| + |Cs|
        r = np.sqrt(np.maximum(np.abs(G).max(axis=1), np.abs(Cs).max(axis=1)))
        r[r == 0] = 1.0
        G, Cs = G / r[:, None], Cs / r[:, None]
        c = np.sqrt(np.maximum(np.abs(G).max(axis=0), np.abs(Cs).max(axis=0)))
        c[c == 0] = 1.0
        G, Cs = G / c[None, :], Cs / c[None, :]
    # (G + z Cs) x = 0  <=>  G x = z (-Cs) x
    w = scipy.linalg.eigvals(G, -Cs, homogeneous_eigvals=True)
    alpha, beta = w[0], w[1]
    finite = np.abs(beta) > 1e-11 * np.abs(alpha)
    z = alpha[finite] / beta[finite]
    z = z[np.abs(z) < 1e9]
    if return_nullity:
        return np.sort_complex(z * w0), _nullity(G)
    return np.sort_complex(z * w0)


def _nullity(M: np.ndarray, rtol: float = 1e-9) -> int:
    if M.size == 0:
        return 0
    sv = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(sv <= rtol * sv.max())) if sv.max() > 0 else M.shape[0]


# ---------------------------------------------------------------------------------------------------------
# public API
# ---------------------------------------------------------------------------------------------------------
def loop_poles(shunt: OnePort, Cp: float, method: str = "rational") -> np.ndarray:
    """Natural frequencies of the shunt on the mechanically blocked patch: roots of ``s Cp + Y_sh(s) = 0``.

    Parameters
    ----------
    shunt : OnePort
        Shunt network (R, L, C, series/parallel, NIC; negative values allowed). SI units.
    Cp : float
        Patch capacitance in F (> 0): the blocked (clamped) one for the blocked loop.
    method : {"rational", "mna"}
        ``"rational"``: roots of the port's characteristic polynomial (pole-zero cancellations removed);
        ``"mna"``: eigenvalues of the flattened network (includes modes hidden from the port).

    Returns
    -------
    ndarray of complex
        Poles in 1/s (rad/s), sorted. A simple pole at ``s = 0`` is a conserved charge (no DC path through
        the shunt across a capacitor) and neither grows nor decays.
    """
    Cp = v.positive("Cp", Cp, "F")
    if method == "rational":
        return _loop_poles_rational(shunt, Cp)[0]
    if method == "mna":
        br, n = oneport_branches(shunt, Cp)
        return mna_poles(br, n)
    raise ValueError(f"method must be 'rational' or 'mna'; got {method!r}")


@dataclass(frozen=True)
class UnstablePole:
    """An unstable natural frequency: ``pole`` (1/s), ``frequency`` = |Im|/(2 pi) (Hz), ``growth_rate`` =
    Re (1/s); the amplitude grows as exp(growth_rate t)."""

    pole: complex
    frequency: float
    growth_rate: float


def classify(poles, margin: float = 0.0, scale: float | None = None, semisimple_zeros: int = 1,
             n_neutral: int | None = None) -> dict:
    """Split poles into neutral (s = 0), unstable, marginal; return status and margin.

    ``margin`` (1/s, >= 0) is the required decay rate: stable iff every non-neutral pole has
    ``Re <= -margin`` and lies strictly in the left half plane (beyond ``REL_TOL`` of its magnitude).

    Neutral poles (s = 0: conserved charges or fluxes, neither growing nor decaying) are excluded from the
    margin. Their number is ``n_neutral`` when known structurally (exact zero roots of the characteristic
    polynomial, or the nullity of a state matrix): the ``n_neutral`` smallest poles. Otherwise poles with
    ``|s| <= 1e-9 scale`` (default scale: median |s|) count as neutral. More neutral poles than
    ``semisimple_zeros`` (the geometric multiplicity of s = 0: 1 for a port-based, minimal realisation)
    would be a Jordan block (a ramp) and make the verdict "marginal".
    """
    p = np.asarray(poles, dtype=complex).ravel()
    mag = np.abs(p)
    if scale is None:
        scale = float(np.median(mag[mag > 0])) if np.any(mag > 0) else 1.0
    if n_neutral is None:
        is_zero = mag <= 1e-9 * scale
    else:
        # the structurally counted zeros are the smallest poles; keep only those that are numerically
        # small too, so that a miscount can never hide a real (possibly unstable) slow pole
        is_zero = np.zeros(p.size, dtype=bool)
        idx = np.argsort(mag, kind="stable")[: max(0, min(int(n_neutral), p.size))]
        is_zero[idx[mag[idx] <= 1e-9 * scale]] = True
    nonzero = p[~is_zero]
    tol = REL_TOL * np.abs(nonzero)
    unstable = nonzero[nonzero.real > tol]
    on_axis = nonzero[np.abs(nonzero.real) <= tol]
    n_zero = int(is_zero.sum())
    max_re = float(nonzero.real.max()) if nonzero.size else -math.inf
    if unstable.size:
        status = "unstable"
    elif on_axis.size or n_zero > max(1, semisimple_zeros):
        status = "marginal"  # lossless oscillation, or a defective (ramp) pole at 0
    elif max_re > -margin:
        status = "marginal"  # decays, but slower than the required margin
    else:
        status = "stable"
    ups = tuple(
        UnstablePole(complex(x), abs(x.imag) / (2 * math.pi), float(x.real))
        for x in sorted(unstable, key=lambda z: -z.real)
        if x.imag >= 0
    )
    return {"status": status, "max_re": max_re, "unstable": ups, "n_zero": n_zero,
            "on_axis": on_axis, "scale": scale}


@dataclass(frozen=True)
class Verdict:
    """Stability verdict with evidence.

    Attributes
    ----------
    stable : bool
        True only if every check that was asked for ran and all agree the loop decays with the margin.
    status : str
        ``"stable"``, ``"marginal"`` (on the imaginary axis or slower than the margin), ``"unstable"``,
        ``"unconfirmed"`` (a check did not run, or two checks disagree).
    margin : float
        Largest real part (1/s) of the poles, neutral s = 0 modes excluded (negative = decaying).
    required_margin : float
        Required decay rate (1/s).
    poles : ndarray
        Poles used for the verdict (1/s): coupled ones if that check ran, else the blocked loop's.
    unstable : tuple of UnstablePole
        One entry per unstable pole (conjugate pairs once), frequency in Hz, growth rate in 1/s.
    evidence : Mapping
        One entry per check: whether it ran, its result, and why not if it did not.
    summary : str
        Short human-readable summary.
    """

    stable: bool
    status: str
    margin: float
    required_margin: float
    poles: np.ndarray
    unstable: tuple
    evidence: Mapping = field(default_factory=dict)
    summary: str = ""

    def to_dict(self) -> dict:
        """JSON-ready dictionary (complex numbers as [re, im])."""
        return _jsonable({
            "stable": self.stable, "status": self.status, "margin": self.margin,
            "required_margin": self.required_margin, "poles": self.poles,
            "unstable": [{"pole": u.pole, "frequency_hz": u.frequency, "growth_rate": u.growth_rate}
                         for u in self.unstable],
            "evidence": dict(self.evidence), "summary": self.summary,
        })


def _jsonable(x):
    if isinstance(x, Mapping | types.MappingProxyType):
        return {str(k): _jsonable(val) for k, val in x.items()}
    if isinstance(x, np.ndarray):
        return [_jsonable(y) for y in x.tolist()]
    if isinstance(x, list | tuple):
        return [_jsonable(y) for y in x]
    if isinstance(x, complex | np.complexfloating):
        return [float(x.real), float(x.imag)]
    if isinstance(x, np.floating | float):
        return float(x) if math.isfinite(x) else str(float(x))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _fmt_unstable(ups, show: int = 3) -> str:
    txt = ", ".join((f"{u.frequency:.4g} Hz" if u.frequency > 0 else "non-oscillatory (real)")
                    + f" growing at {u.growth_rate:.4g} 1/s" for u in ups[:show])
    return txt + (f" and {len(ups) - show} more" if len(ups) > show else "")


def assess(shunt: OnePort, Cp: float, plate=None, patches=None, margin: float = 0.0, *,
           spice: bool = False, coupled_kwargs: Mapping | None = None, spice_kwargs: Mapping | None = None
           ) -> Verdict:
    """Stability verdict of ``shunt`` on a patch of capacitance ``Cp`` (F), with evidence.

    Checks: the blocked loop by two Python methods (rational roots and the MNA pencil; disagreement ->
    "unconfirmed"); with ``spice=True`` ngspice ``.pz`` and a transient kick (see
    :mod:`shuntcircuit.spice_checks`); with ``plate`` and ``patches`` the coupled plate model
    ``shuntcircuit.coupled.coupled_poles(plate, patches, shunts, **coupled_kwargs)`` when that module
    exists (otherwise the verdict cannot be "stable" and the evidence says why).

    Parameters
    ----------
    shunt : OnePort
        Shunt network, or a sequence of one shunt per patch (each gets its own blocked-loop checks; the
        coupled check gets them all; a single shunt is used on every patch).
    Cp : float
        Blocked patch capacitance, F.
    plate, patches : optional
        Host plate and patches for the coupled check (both or neither).
    margin : float
        Required decay rate, 1/s (>= 0).
    spice : bool
        Also run the ngspice checks.
    """
    Cp = v.positive("Cp", Cp, "F")
    margin = v.nonnegative("margin", margin, "1/s")
    shunts = list(shunt) if isinstance(shunt, Sequence) else [shunt]
    if not shunts or not all(isinstance(s, OnePort) for s in shunts):
        raise TypeError("shunt must be a OnePort (or a non-empty sequence of OnePorts, one per patch)")
    if (plate is None) != (patches is None):
        raise ValueError("plate and patches must be given together (coupled check) or not at all")
    evidence: dict = {}
    statuses: list[str] = []
    notes: list[str] = []
    poles_used = None
    margins = []
    unstable_all: list = []

    for i, sh in enumerate(shunts):
        tag = "blocked_loop" if len(shunts) == 1 else f"blocked_loop[{i}]"
        roots, cancelled, w0, k0 = _loop_poles_rational(sh, Cp)
        cls = classify(roots, margin, n_neutral=k0)
        ev = {"ran": True, "method": "roots of s Cp D + N (s scaled by w0), common factors removed",
              "Cp": Cp, "w0": w0, "poles": roots, "max_re": cls["max_re"], "status": cls["status"],
              "neutral_zero_poles": cls["n_zero"], "cancelled_factors": cancelled}
        if np.any(cancelled.real > REL_TOL * np.maximum(np.abs(cancelled), w0)):
            ev["hidden_rhp_factor"] = True
            cls["status"] = "unstable" if cls["status"] == "unstable" else "unconfirmed"
            notes.append("a cancelled pole-zero pair lies in the right half plane (possible hidden mode)")
        evidence[tag] = ev
        # second Python method: MNA pencil of the flattened network
        try:
            br, n = oneport_branches(sh, Cp)
            mp, nul = mna_poles(br, n, return_nullity=True)
            mcls = classify(mp, margin, semisimple_zeros=nul, n_neutral=nul)
            r_rest = roots[np.argsort(np.abs(roots), kind="stable")[k0:]]
            m_rest = mp[np.argsort(np.abs(mp), kind="stable")[nul:]]
            pairs, ur, um = _match(r_rest, m_rest, 1e-5, 1e-12 * w0)
            agree = ur.size == 0 and mcls["status"] == cls["status"]
            evidence[tag + "_mna"] = {"ran": True, "poles": mp, "max_re": mcls["max_re"],
                                      "status": mcls["status"], "agrees_with_rational": bool(agree),
                                      "extra_modes": um}
            if not agree:
                if "unstable" in (cls["status"], mcls["status"]):
                    cls["status"] = "unstable"
                else:
                    cls["status"] = "unconfirmed"
                notes.append("rational and MNA pole sets differ")
        except TypeError as exc:
            evidence[tag + "_mna"] = {"ran": False, "reason": str(exc)}
        statuses.append(cls["status"])
        margins.append(cls["max_re"])
        unstable_all.extend(cls["unstable"])
        if poles_used is None:
            poles_used = roots

    if spice:
        from shuntcircuit.spice import checks as spice_checks

        for i, sh in enumerate(shunts):
            tag = "" if len(shunts) == 1 else f"[{i}]"
            ref = evidence["blocked_loop" if len(shunts) == 1 else f"blocked_loop[{i}]"]["poles"]
            try:
                res = spice_checks.confirm(sh, Cp, python_poles=ref, python_status=statuses[i],
                                           **(spice_kwargs or {}))
            except (TypeError, ValueError, RuntimeError, OSError) as exc:  # no deck, no simulator
                res = {"ngspice_pz": {"ran": False, "reason": f"{type(exc).__name__}: {exc}"},
                       "ngspice_transient": {"ran": False, "reason": f"{type(exc).__name__}: {exc}"}}
            for key, val in res.items():
                evidence[key + tag] = val
                if key.startswith("ngspice"):
                    if not val.get("ran"):
                        statuses.append("unconfirmed")
                        notes.append(f"{key} did not run: {val.get('reason')}")
                    elif val.get("status") == "unconfirmed":
                        statuses.append("unconfirmed")
                        notes.append(f"{key} disagrees with the Python poles")
                    elif val.get("status") == "unstable":
                        statuses.append("unstable")

    if plate is not None:
        try:
            from shuntcircuit.stability import coupled  # noqa: F401
            have = hasattr(coupled, "coupled_poles")
        except ImportError as exc:
            have, why = False, f"shuntcircuit.coupled is not available ({exc})"
        else:
            why = "shuntcircuit.coupled has no coupled_poles()"
        if not have:
            evidence["coupled"] = {"ran": False, "reason": why}
            statuses.append("unconfirmed")
            notes.append("coupled plate check asked for but not run")
        else:
            pats = list(patches) if isinstance(patches, Sequence) else [patches]
            shs = shunts if len(shunts) == len(pats) else shunts[:1] * len(pats)
            kw = dict(coupled_kwargs or {})
            try:
                if hasattr(coupled, "coupled_state_space"):
                    A = np.asarray(coupled.coupled_state_space(plate, pats, shs, **kw).A)
                    cp = np.linalg.eigvals(A)
                    nul: int | None = _nullity(A)
                else:
                    cp = np.asarray(coupled.coupled_poles(plate, pats, shs, **kw), dtype=complex)
                    nul = None
            except (ValueError, TypeError) as exc:
                evidence["coupled"] = {"ran": False, "reason": f"{type(exc).__name__}: {exc}"}
                statuses.append("unconfirmed")
                notes.append("coupled plate check asked for but failed")
                return combine(statuses, margins, unstable_all, poles_used, evidence, notes, margin)
            ccls = classify(cp, margin, semisimple_zeros=1 if nul is None else nul, n_neutral=nul)
            evidence["coupled"] = {"ran": True, "n_poles": int(cp.size), "max_re": ccls["max_re"],
                                   "status": ccls["status"], "neutral_zero_poles": ccls["n_zero"],
                                   "poles": cp, "kwargs": {k: repr(x) for k, x in kw.items()}}
            statuses.append(ccls["status"])
            margins.append(ccls["max_re"])
            unstable_all.extend(ccls["unstable"])
            poles_used = cp

    return combine(statuses, margins, unstable_all, poles_used, evidence, notes, margin)


def combine(statuses, margins, unstable_all, poles, evidence, notes, margin: float = 0.0) -> Verdict:
    """Fold per-check statuses into one :class:`Verdict`: any "unstable" wins, then "unconfirmed", then
    "marginal"; "stable" only if every check said so. ``margins``: max Re per pole set (1/s)."""
    if "unstable" in statuses:
        status = "unstable"
    elif "unconfirmed" in statuses:
        status = "unconfirmed"
    elif "marginal" in statuses:
        status = "marginal"
    else:
        status = "stable"
    worst = max(margins)
    unstable_all = sorted(set(unstable_all), key=lambda u: -u.growth_rate)
    if status == "unstable":
        summary = (f"UNSTABLE: {len(unstable_all)} growing mode(s): {_fmt_unstable(unstable_all)}; "
                   f"max Re(s) = {worst:.4g} 1/s")
    elif status == "stable":
        summary = f"stable: max Re(s) = {worst:.4g} 1/s (required <= {-margin:.4g})"
    elif status == "marginal":
        summary = (f"marginal (not asymptotically stable with margin {margin:g} 1/s): "
                   f"max Re(s) = {worst:.4g} 1/s")
    else:
        summary = f"UNCONFIRMED (not reported stable): max Re(s) = {worst:.4g} 1/s"
    ran = [k for k, e in evidence.items() if isinstance(e, Mapping) and e.get("ran")]
    summary += f"; checks run: {', '.join(ran)}"
    if notes:
        summary += "; " + "; ".join(dict.fromkeys(notes))
    poles_arr = np.asarray(poles, dtype=complex).copy()
    poles_arr.setflags(write=False)
    return Verdict(status == "stable", status, worst, margin, poles_arr, tuple(unstable_all),
                   types.MappingProxyType(evidence), summary)


# ---------------------------------------------------------------------------------------------------------
# single-mode patch model (Routh-Hurwitz checks, docs/stability.md)
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class SingleModePatch:
    """Patch with one structural mode: ``m q'' + c q' + k q - theta V = 0``, charge ``Q = theta q + C_S V``.

    Parameters (SI): ``C_S`` blocked (clamped) capacitance, F; ``theta`` electromechanical coupling, C/m
    (N/V); ``m`` modal mass, kg; ``c`` modal damping, N s/m (>= 0); ``k`` short-circuit modal stiffness, N/m.
    """

    C_S: float
    theta: float
    m: float
    c: float
    k: float

    def __post_init__(self):
        object.__setattr__(self, "C_S", v.positive("C_S", self.C_S, "F"))
        object.__setattr__(self, "theta", v.finite("theta", self.theta, "N/V"))
        object.__setattr__(self, "m", v.positive("m", self.m, "kg"))
        object.__setattr__(self, "c", v.nonnegative("c", self.c, "N s/m"))
        object.__setattr__(self, "k", v.positive("k", self.k, "N/m"))

    @property
    def capacitance_blocked(self) -> float:
        """Clamped capacitance C_S (F): the high-frequency capacitance, above the mode."""
        return self.C_S

    @property
    def capacitance_lowfreq(self) -> float:
        """Static capacitance on this host, C_S + theta^2 / k (F): the bonded low-frequency capacitance."""
        return self.C_S + self.theta**2 / self.k

    def admittance_polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """Patch admittance ``Y_p = s C_S + s theta^2 / (m s^2 + c s + k)`` as (num, den)."""
        mech = np.array([self.m, self.c, self.k])
        num = _padd(_pmul([self.C_S, 0.0], mech), [self.theta**2, 0.0])
        return num, mech


def parallel_nc_state_matrix(patch: SingleModePatch, Cn: float, R: float) -> np.ndarray:
    """State matrix of the patch shunted by ``Cn || R`` (states q, q', V); needs C_S + Cn != 0."""
    Cq = patch.C_S + Cn
    if Cq == 0:
        raise ValueError("C_S + Cn = 0: the parallel NC loop has no state equation (pole at infinity)")
    m, c, k, th = patch.m, patch.c, patch.k, patch.theta
    return np.array([[0.0, 1.0, 0.0],
                     [-k / m, -c / m, th / m],
                     [0.0, -th / Cq, -1.0 / (R * Cq)]])


def series_nc_state_matrix(patch: SingleModePatch, Cn: float, R: float) -> np.ndarray:
    """State matrix of the patch shunted by ``Cn + R`` in series (states q, q', Q, V_n).

    Q is the patch charge, V_n the voltage on Cn; ``Q + Cn V_n`` is conserved (one eigenvalue at 0).
    """
    m, c, k, th, Cs = patch.m, patch.c, patch.k, patch.theta, patch.C_S
    # V = (Q - th q)/C_S ; i = (V - V_n)/R ; Q' = -i ; V_n' = i / Cn ; m q'' = -c q' - k q + th V
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0] = (-k - th**2 / Cs) / m
    A[1, 1] = -c / m
    A[1, 2] = th / (Cs * m)
    dV = np.array([-th / Cs, 0.0, 1.0 / Cs, 0.0])  # V as a row of the state
    di = (dV - np.array([0.0, 0.0, 0.0, 1.0])) / R
    A[2] = -di
    A[3] = di / Cn
    return A


def single_mode_poles(patch: SingleModePatch, shunt: OnePort) -> np.ndarray:
    """Poles of a single-mode patch with any shunt: roots of ``Y_p(s) + Y_sh(s) = 0`` (1/s)."""
    pn, pd = patch.admittance_polynomials()
    yn, yd = admittance_polynomials(shunt)
    char = _padd(_pmul(pn, yd), _pmul(yn, pd))
    return np.sort_complex(_scaled_roots(char)[0])


# ---------------------------------------------------------------------------------------------------------
# NIC port orientation (Linvill), checked by the loop poles with a single-pole op-amp
# ---------------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class OrientationChoice:
    """Result of :func:`choose_nic_orientation`.

    Attributes
    ----------
    best : Mapping
        ``{NIC name: "scs"|"ocs"}`` with the largest decay (most negative max Re of the loop poles).
    tree : OnePort
        The shunt realised with ``best`` and the single-pole op-amp.
    verdict : Verdict
        :func:`assess` of ``tree`` on ``Cp`` (both Python methods).
    rule : Mapping
        The orientations that ``realise(..., orientation="auto")`` picks (Linvill's high-frequency rule).
    rule_is_best : bool
        Whether the rule's assignment is the best one, or equally stable (same status, within 1e-6 of
        the best max Re).
    table : tuple
        ``(assignment, status, max Re in 1/s)`` for every assignment tried.
    """

    best: Mapping
    tree: OnePort
    verdict: Verdict
    rule: Mapping
    rule_is_best: bool
    table: tuple


def choose_nic_orientation(shunt: OnePort, Cp: float, A0: float = 1e5, GBW: float = 1e6, R1: float = 10e3,
                           R2: float = 10e3, margin: float = 0.0, max_nics: int = 8) -> OrientationChoice:
    """Try every port orientation of the shunt's NICs with a single-pole op-amp on the patch ``Cp`` (F).

    ``shunt`` holds negative elements (realised here with ``R1``, ``R2`` in ohm and the op-amp model
    ``A0``, ``GBW`` in Hz, like :func:`shuntcircuit.circuits.realise.realise`) or is already realised (its
    NICs are re-oriented, the op-amp model is kept). Each of the ``2^N`` assignments (N <= ``max_nics``) is
    judged by :func:`assess` (rational roots and MNA pencil); the one with the smallest largest real part
    wins (a stable one whenever one exists). Use it to verify the structural rule of ``realise`` on a given
    host, or to pick orientations where the rule's assumptions (GBW far above the circuit's own natural
    frequencies) fail.
    """
    import dataclasses
    import itertools

    from shuntcircuit.circuits.nic import NIC
    from shuntcircuit.circuits.realise import realise

    Cp = v.positive("Cp", Cp, "F")
    if not isinstance(shunt, OnePort):
        raise TypeError(f"shunt must be a OnePort; got {type(shunt).__name__}")
    if not isinstance(max_nics, int) or max_nics < 1:
        raise ValueError(f"max_nics must be a positive int; got {max_nics!r}")
    negative = any(e.value < 0 for e in shunt.elements())

    def build(assign):
        if negative:
            return realise(shunt, R1=R1, R2=R2, A0=A0, GBW=GBW, orientation=dict(assign))
        return _reoriented(shunt, dict(assign), NIC, dataclasses.replace)

    ruled = build({})
    rule = {n.name: n.orientation for n in ruled.nics()}
    names = sorted(rule)
    if not names:
        raise ValueError("shunt has no NIC (and no negative element to realise): nothing to orient")
    if len(names) > max_nics:
        raise ValueError(f"shunt has {len(names)} NICs; max_nics={max_nics} bounds the 2^N search")
    rows = []
    for combo in itertools.product(("scs", "ocs"), repeat=len(names)):
        assign = dict(zip(names, combo, strict=True))
        tree = build(assign)
        ver = assess(tree, Cp, margin=margin)
        rows.append((types.MappingProxyType(assign), ver.status, float(ver.margin), tree, ver))
    order = {"stable": 0, "marginal": 1, "unconfirmed": 2, "unstable": 3}
    best = min(rows, key=lambda r: (order[r[1]], r[2]))
    rule_row = next(r for r in rows if dict(r[0]) == rule)
    tol = 1e-6 * max(abs(best[2]), 1.0)
    rule_ok = rule_row[1] == best[1] and rule_row[2] <= best[2] + tol
    return OrientationChoice(best[0], best[3], best[4], types.MappingProxyType(rule), bool(rule_ok),
                             tuple((r[0], r[1], r[2]) for r in rows))


def _reoriented(node: OnePort, assign: dict, NIC, replace) -> OnePort:
    if isinstance(node, NIC):
        zn = _reoriented(node.Zn, assign, NIC, replace)
        return replace(node, Zn=zn, orientation=assign.get(node.name, node.orientation))
    if isinstance(node, Series | Parallel):
        return type(node)(tuple(_reoriented(p, assign, NIC, replace) for p in node.parts))
    return node


__all__ = ["loop_poles", "assess", "Verdict", "UnstablePole", "classify", "admittance_polynomials",
           "mna_poles", "Branch", "oneport_branches", "SingleModePatch", "parallel_nc_state_matrix",
           "series_nc_state_matrix", "single_mode_poles", "combine", "REL_TOL", "choose_nic_orientation",
           "OrientationChoice"]
