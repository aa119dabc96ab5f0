"""Read a user's SPICE shunt netlist back into a one-port (or a linear network) for stability checks.

A netlist from disk is untrusted: ngspice can run shell commands from ``.control`` blocks and reads other
files through ``.include``/``.lib``. This reader is a whitelist parser; anything it does not understand is
refused with a clear :class:`NetlistError` before anything runs, and the user's text itself is never given
to ngspice: checks run on a deck regenerated from the parsed elements.

Accepted (case-insensitive):

* comment lines ``*``, inline comments after ``;`` or `` $ ``, continuation lines ``+``, blank lines;
* ``.subckt NAME n1 n2 ...`` / ``.ends [NAME]``, ``.end``, ``.title ...``;
* ``.param name=value ...`` with plain numeric values only (SPICE suffixes allowed);
* ``R``, ``L``, ``C`` (value, optional ``ic=<number>``, ignored), ``E`` / ``G`` linear controlled sources
  (``Ename n+ n- nc+ nc- gain``), ``V`` / ``I`` independent sources with a plain DC value (a V source is a
  short and an I source an open for small signals), ``X`` subcircuit instances of subcircuits defined in
  the same text (nesting <= 8);
* ``B`` sources only in the two forms :mod:`shuntcircuit.netlist` writes for op-amp limits, linearised
  inside the limits: ``V = max(min(V(x,r), hi), lo)`` (unity buffer) and ``I = i0*tanh(V(p,q)/v0)``
  (conductance i0/v0).

Values: a number with an optional SPICE suffix (f p n u m k meg g t mil; ``m`` and ``M`` are both milli,
as in SPICE) and optional trailing unit letters, or ``{name}`` / ``name`` of a numeric ``.param``.
A purely R/L/C subcircuit is reduced by series/parallel steps to a :class:`~shuntcircuit.circuits.OnePort`;
otherwise :func:`assess_netlist` uses the MNA pencil of the network plus the ngspice checks. SI units.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field

from shuntcircuit.circuits.oneport import Element, OnePort, Parallel, Series

_SUFFIX = {"f": 1e-15, "p": 1e-12, "n": 1e-9, "u": 1e-6, "m": 1e-3, "k": 1e3, "meg": 1e6, "g": 1e9,
           "t": 1e12, "mil": 25.4e-6}
_VALUE_RE = re.compile(r"^([+-]?(?:\d+\.?\d*|\.\d+)(?:e[+-]?\d+)?)(meg|mil|[fpnumkgt])?([a-z]{0,5})$", re.I)
_NAME_RE = re.compile(r"^[A-Za-z][A-Za-z0-9_]{0,63}$")
_NODE_RE = re.compile(r"^[A-Za-z0-9_]{1,64}$")
_FORBIDDEN = re.compile(r"(^|\s)\.(control|endc|include|inc|lib|exec|shell|func|measure|meas|option|options|"
                        r"model|global|save|print|plot|tran|ac|dc|op|pz|noise|four|probe|csparam|if|else|"
                        r"endif|temp|nodeset|ic|width|csparam|alter|data|endl)\b|\bshell\b|\bsystem\s*\(",
                        re.I)
_B_CLIP = re.compile(r"^v\s*=\s*max\s*\(\s*min\s*\(\s*v\s*\(\s*(\w+)\s*,\s*(\w+)\s*\)\s*,\s*([-+0-9.e]+)\s*\)"
                     r"\s*,\s*([-+0-9.e]+)\s*\)$", re.I)
_B_TANH = re.compile(r"^i\s*=\s*([-+0-9.e]+)\s*\*\s*tanh\s*\(\s*v\s*\(\s*(\w+)\s*,\s*(\w+)\s*\)\s*/\s*"
                     r"([-+0-9.e]+)\s*\)$", re.I)
MAX_DEPTH = 8
MAX_ELEMENTS = 10_000


class NetlistError(ValueError):
    """The netlist is refused or malformed; the message names the line."""


class NotReducible(ValueError):
    """The subcircuit is not a series/parallel R/L/C network (it holds sources, op-amps or bridges)."""


def parse_value(text: str, params: dict | None = None, what: str = "value") -> float:
    """Parse ``'90.86n'``, ``'2.755k'``, ``'1e-9'``, ``'10uF'`` or a numeric ``.param`` name to a float
    (SI)."""
    t = str(text).strip()
    params = params or {}
    if t.startswith("{") and t.endswith("}"):
        t = t[1:-1].strip()
    if t.lower() in params:
        return params[t.lower()]
    m = _VALUE_RE.match(t)
    if not m:
        raise NetlistError(f"{what}: {text!r} is not a number in SI or SPICE notation (e.g. 90.86n, 2.755k, "
                           f"1meg, 1e-9) nor a numeric .param; expressions are not accepted")
    x = float(m.group(1)) * _SUFFIX.get((m.group(2) or "").lower(), 1.0)
    if not math.isfinite(x):
        raise NetlistError(f"{what}: {text!r} is not finite")
    return x


@dataclass(frozen=True)
class Card:
    """One parsed element: ``kind`` (R L C E G V I X B), name, nodes, value, extra (ctrl nodes / subckt)."""

    kind: str
    name: str
    nodes: tuple
    value: float = 0.0
    extra: tuple = ()
    line: int = 0


@dataclass
class Subckt:
    name: str
    ports: tuple
    cards: list = field(default_factory=list)


def _logical_lines(text: str):
    out: list[tuple[int, str]] = []
    for i, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0]
        line = re.split(r"\s\$\s", " " + line + " ", maxsplit=1)[0].strip()
        if not line or line.startswith("*"):
            continue
        if line.startswith("+"):
            if not out:
                raise NetlistError(f"line {i}: continuation '+' with nothing to continue")
            out[-1] = (out[-1][0], out[-1][1] + " " + line[1:].strip())
        else:
            out.append((i, line))
    return out


def _check_safe(lines) -> None:
    # comments never reach ngspice (decks are regenerated), so only logical lines are screened
    for i, raw in lines:
        if _FORBIDDEN.search(raw):
            raise NetlistError(f"line {i}: refused: {raw.strip()[:80]!r} holds a command or directive that "
                               f"is not accepted (.control/.endc, shell, .exec, .include/.lib, analyses, "
                               f".option, .model, ...); only R, L, C, E, G, V, I, X, B cards, .subckt/.ends "
                               f"and numeric .param")


def parse_netlist(text: str) -> dict[str, Subckt]:
    """Whitelist-parse ``text``; return the subcircuits by upper-case name (top level under ``""``).

    Raises
    ------
    NetlistError
        On any card, directive, name or value outside the accepted set (nothing is run).
    """
    if not isinstance(text, str):
        raise TypeError(f"netlist text must be a str; got {type(text).__name__}")
    if "\x00" in text:
        raise NetlistError("netlist contains NUL bytes")
    lines = _logical_lines(text)
    _check_safe(lines)
    params: dict[str, float] = {}
    subs: dict[str, Subckt] = {"": Subckt("", ())}
    cur = subs[""]
    n_cards = 0
    for k, (ln, line) in enumerate(lines):
        tok = line.split()
        head = tok[0].lower()
        if head.startswith("."):
            if head == ".subckt":
                if cur.name:
                    raise NetlistError(f"line {ln}: nested .subckt definitions are not accepted")
                if len(tok) < 3 or not _NAME_RE.match(tok[1]) or not all(_NODE_RE.match(t) for t in tok[2:]):
                    raise NetlistError(f"line {ln}: .subckt needs a name and node names (letters, digits, "
                                       f"'_'); parameters are not accepted: {line[:80]!r}")
                key = tok[1].upper()
                if key in subs:
                    raise NetlistError(f"line {ln}: subcircuit {tok[1]!r} defined twice")
                cur = subs[key] = Subckt(tok[1], tuple(t.lower() for t in tok[2:]))
            elif head == ".ends":
                if not cur.name:
                    raise NetlistError(f"line {ln}: .ends without .subckt")
                cur = subs[""]
            elif head == ".end":
                break
            elif head == ".title":
                continue
            elif head == ".param":
                body = " ".join(tok[1:])
                for m in re.finditer(r"(\S+?)\s*=\s*(\S+)", body):
                    if not _NAME_RE.match(m.group(1)):
                        raise NetlistError(f"line {ln}: bad .param name {m.group(1)!r}")
                    what = f"line {ln}: .param {m.group(1)}"
                    params[m.group(1).lower()] = parse_value(m.group(2), None, what)
                if not re.fullmatch(r"(\s*\S+?\s*=\s*\S+)+\s*", body):
                    raise NetlistError(f"line {ln}: .param accepts only name=number pairs: {line[:80]!r}")
            else:
                raise NetlistError(f"line {ln}: directive {tok[0]!r} is not accepted")
            continue
        if k == 0 and not re.match(r"^[RLCEGVIXB][A-Za-z0-9_]*$", tok[0], re.I):
            continue  # SPICE title line
        n_cards += 1
        if n_cards > MAX_ELEMENTS:
            raise NetlistError(f"more than {MAX_ELEMENTS} elements: refused")
        cur.cards.append(_parse_card(ln, tok, line, params))
    if cur.name:
        raise NetlistError(f".subckt {cur.name} has no .ends")
    return subs


def _parse_card(ln: int, tok: list[str], line: str, params) -> Card:
    name = tok[0]
    kind = name[0].upper()
    if not _NAME_RE.match(name):
        raise NetlistError(f"line {ln}: bad element name {name!r}")
    where = f"line {ln} ({name})"

    def nodes(ts):
        for t in ts:
            if not _NODE_RE.match(t):
                raise NetlistError(f"{where}: bad node name {t!r} (letters, digits, '_')")
        return tuple(t.lower() for t in ts)

    if kind in "RLC":
        if len(tok) < 4:
            raise NetlistError(f"{where}: needs two nodes and a value")
        rest = tok[4:]
        for r in rest:
            if not (kind in "LC" and re.fullmatch(r"ic=\S+", r, re.I)):
                raise NetlistError(f"{where}: parameter {r!r} not accepted (only ic=<number> on L and C)")
            parse_value(r.split("=", 1)[1], params, where)
        val = parse_value(tok[3], params, where)
        if val == 0:
            raise NetlistError(f"{where}: a zero {kind} value is not accepted")
        return Card(kind, name, nodes(tok[1:3]), val, line=ln)
    if kind in "EG":
        if len(tok) != 6:
            raise NetlistError(f"{where}: only the linear form '{kind}name n+ n- nc+ nc- value' is accepted")
        return Card(kind, name, nodes(tok[1:3]), parse_value(tok[5], params, where), nodes(tok[3:5]), ln)
    if kind in "VI":
        rest = tok[3:]
        if rest and rest[0].lower() == "dc":
            rest = rest[1:]
        if len(rest) > 1:
            raise NetlistError(f"{where}: only a plain DC source is accepted (no AC/transient functions)")
        val = parse_value(rest[0], params, where) if rest else 0.0
        return Card(kind, name, nodes(tok[1:3]), val, line=ln)
    if kind == "X":
        if len(tok) < 3 or "=" in line:
            raise NetlistError(f"{where}: subcircuit instance needs nodes and a subcircuit name "
                               f"(no parameters)")
        if not _NAME_RE.match(tok[-1]):
            raise NetlistError(f"{where}: bad subcircuit name {tok[-1]!r}")
        return Card("X", name, nodes(tok[1:-1]), extra=(tok[-1].upper(),), line=ln)
    if kind == "B":
        if len(tok) < 4:
            raise NetlistError(f"{where}: B source needs two nodes and an expression")
        expr = " ".join(tok[3:])
        m = _B_CLIP.match(expr)
        if m:
            x, r, hi, lo = m.groups()
            if float(lo) >= float(hi):
                raise NetlistError(f"{where}: clip limits must satisfy lo < hi")
            return Card("E", name, nodes(tok[1:3]), 1.0, nodes((x, r)), ln)  # small signal: unity buffer
        m = _B_TANH.match(expr)
        if m:
            i0, p, q, v0 = m.groups()
            gm = float(i0) / float(v0)
            if not (math.isfinite(gm) and gm > 0):
                raise NetlistError(f"{where}: tanh limit needs positive finite i0 and v0")
            return Card("G", name, nodes(tok[1:3]), gm, nodes((p, q)), ln)  # small signal: i0/v0 S
        raise NetlistError(f"{where}: B-source expression {expr[:60]!r} not accepted (only the op-amp clip "
                           f"'V = max(min(V(x,r), hi), lo)' and limit 'I = i0*tanh(V(p,q)/v0)' forms)")
    raise NetlistError(f"{where}: element type {kind!r} is not accepted (R, L, C, E, G, V, I, X, B)")


def pick_subckt(subs: dict[str, Subckt], name: str | None = None) -> Subckt:
    """The two-terminal subcircuit to check: ``name`` (case-insensitive, with or without ``SHUNT_``), or
    the only ``SHUNT_*`` one, or the only two-terminal one."""
    cands = {k: s for k, s in subs.items() if k}
    if name is not None:
        for key in (name.upper(), "SHUNT_" + name.upper()):
            if key in cands:
                s = cands[key]
                break
        else:
            raise NetlistError(f"subckt {name!r} not found; defined: {', '.join(sorted(cands)) or 'none'}")
    else:
        shunts = [s for k, s in cands.items() if k.startswith("SHUNT_") and len(s.ports) == 2]
        if len(shunts) != 1:
            shunts = [s for s in cands.values() if len(s.ports) == 2]
        used = {c.extra[0] for s in cands.values() for c in s.cards if c.kind == "X"}
        top = [s for s in shunts if s.name.upper() not in used]
        if len(top) == 1:
            s = top[0]
        elif len(shunts) == 1:
            s = shunts[0]
        else:
            raise NetlistError(f"give --subckt: {len(shunts)} two-terminal subcircuits found "
                               f"({', '.join(x.name for x in shunts) or 'none'})")
    if len(s.ports) != 2:
        raise NetlistError(f"subckt {s.name!r} has {len(s.ports)} terminals; a shunt has 2")
    return s


def flatten(subs: dict[str, Subckt], top: Subckt) -> list[Card]:
    """Expand X instances; internal nodes become ``path.node``; the top's ports become ``a`` and ``b``."""
    out: list[Card] = []

    def walk(sub: Subckt, mapping: dict, prefix: str, depth: int):
        if depth > MAX_DEPTH:
            raise NetlistError(f"subcircuit nesting deeper than {MAX_DEPTH} (recursive definition?)")

        def nd(n):
            if n == "0" or n == "gnd":
                raise NetlistError(f"subckt {sub.name}: global ground node {n!r} inside a shunt is not "
                                   f"accepted")
            return mapping.get(n, prefix + n)

        for c in sub.cards:
            if c.kind == "X":
                key = c.extra[0]
                if key not in subs or not key:
                    raise NetlistError(f"line {c.line} ({c.name}): subcircuit {key!r} is not defined in "
                                       f"the file")
                child = subs[key]
                if len(child.ports) != len(c.nodes):
                    raise NetlistError(f"line {c.line} ({c.name}): {key} has {len(child.ports)} terminals, "
                                       f"{len(c.nodes)} given")
                walk(child, {p: nd(n) for p, n in zip(child.ports, c.nodes, strict=True)},
                     prefix + c.name.lower() + ".", depth + 1)
            else:
                out.append(Card(c.kind, prefix + c.name, tuple(nd(n) for n in c.nodes), c.value,
                                tuple(nd(n) for n in c.extra), c.line))
                if len(out) > MAX_ELEMENTS:
                    raise NetlistError(f"more than {MAX_ELEMENTS} elements after expansion: refused")

    walk(top, {top.ports[0]: "a", top.ports[1]: "b"}, "", 0)
    return out


def to_oneport(cards: list[Card]) -> OnePort:
    """Series/parallel reduction of a flat R/L/C network between ``a`` and ``b`` (V sources = shorts,
    I sources = opens). Raises :class:`NotReducible` otherwise."""
    edges: list[list] = []
    alias: dict[str, str] = {}

    def root(n):
        while n in alias:
            n = alias[n]
        return n

    for c in cards:
        if c.kind in "EGB":
            raise NotReducible(f"{c.name}: controlled source (op-amp/NIC circuit): not a passive one-port")
        if c.kind == "V":
            p, q = root(c.nodes[0]), root(c.nodes[1])
            if p != q:
                keep, drop = (p, q) if p in ("a", "b") else (q, p)
                if drop in ("a", "b"):
                    raise NotReducible("a voltage source shorts the terminals a and b")
                alias[drop] = keep
    for c in cards:
        if c.kind in "RLC":
            edges.append([root(c.nodes[0]), root(c.nodes[1]), Element(c.kind, c.value)])
    edges = [e for e in edges if e[0] != e[1]]  # elements shorted by V sources carry nothing
    changed = True
    while changed:
        changed = False
        # parallel merge
        groups: dict[frozenset, list] = {}
        for e in edges:
            groups.setdefault(frozenset(e[:2]), []).append(e)
        if any(len(g) > 1 for g in groups.values()):
            edges = []
            for g in groups.values():
                if len(g) == 1:
                    edges.append(g[0])
                else:
                    edges.append([g[0][0], g[0][1], Parallel(tuple(x[2] for x in g))])
            changed = True
        deg: dict[str, list] = {}
        for e in edges:
            for n in e[:2]:
                deg.setdefault(n, []).append(e)
        for n, es in deg.items():
            if n in ("a", "b"):
                continue
            if len(es) == 1:  # dangling: carries no current
                edges.remove(es[0])
                changed = True
                break
            if len(es) == 2:
                e1, e2 = es
                o1 = e1[1] if e1[0] == n else e1[0]
                o2 = e2[1] if e2[0] == n else e2[0]
                edges.remove(e1)
                edges.remove(e2)
                # orient the chain so that series parts read from the side nearer a
                edges.append([o1, o2, Series((e1[2], e2[2]))])
                changed = True
                break
    if len(edges) == 1 and set(edges[0][:2]) == {"a", "b"}:
        return edges[0][2]
    if not edges:
        raise NotReducible("no element connects a and b (open circuit)")
    raise NotReducible("the network is not series/parallel reducible (bridge) between a and b")


def read_oneport(text: str, subckt: str | None = None) -> OnePort:
    """Parse ``text`` and reduce its shunt subcircuit to a one-port (raises NotReducible / NetlistError)."""
    subs = parse_netlist(text)
    return to_oneport(flatten(subs, pick_subckt(subs, subckt)))


def branches(cards: list[Card], Cp: float | None = None):
    """MNA branches (:class:`shuntcircuit.stability.Branch`) of the flat network, a = 1, b = ground."""
    from shuntcircuit.stability.loop import Branch

    names = {"b": 0, "a": 1}

    def idx(n):
        if n not in names:
            names[n] = len(names)
        return names[n]

    out = []
    for c in cards:
        p, q = idx(c.nodes[0]), idx(c.nodes[1])
        if c.kind in "RLC":
            out.append(Branch(c.kind, p, q, c.value))
        elif c.kind == "V":
            out.append(Branch("V", p, q))
        elif c.kind in "EG":
            out.append(Branch(c.kind, p, q, c.value, (idx(c.extra[0]), idx(c.extra[1]))))
        # I sources: open for small signals
    if Cp is not None:
        out.append(Branch("C", 1, 0, Cp))
    return out, len(names) - 1


def regenerated_subckt(cards: list[Card], name: str = "DUT") -> str:
    """Sanitised SPICE text of the flat network (our own names and numbers; no user text passes through)."""
    nodes = {"a": "a", "b": "b"}

    def nd(n):
        if n not in nodes:
            nodes[n] = f"n{len(nodes) - 1}"
        return nodes[n]

    lines = [f".subckt SHUNT_{name} a b"]
    for i, c in enumerate(cards, start=1):
        if c.kind in "RLC":
            lines.append(f"{c.kind}{i} {nd(c.nodes[0])} {nd(c.nodes[1])} {float(c.value)!r}")
        elif c.kind == "V":
            lines.append(f"V{i} {nd(c.nodes[0])} {nd(c.nodes[1])} 0")
        elif c.kind in "EG":
            lines.append(f"{c.kind}{i} {nd(c.nodes[0])} {nd(c.nodes[1])} {nd(c.extra[0])} {nd(c.extra[1])} "
                         f"{float(c.value)!r}")
    lines.append(f".ends SHUNT_{name}")
    return "\n".join(lines) + "\n"


def assess_netlist(text: str, Cp: float, subckt: str | None = None, spice: bool = True, margin: float = 0.0):
    """Stability verdict of the shunt in a netlist on a blocked patch of capacitance ``Cp`` (F).

    R/L/C networks go through :func:`shuntcircuit.stability.assess` (rational + MNA + ngspice); networks
    with op-amps/controlled sources through the MNA pencil (Python) and the ngspice checks on a
    regenerated deck. Disagreement or a missing check -> not "stable".
    """
    import types

    from shuntcircuit import _validation as v
    from shuntcircuit.stability import loop as st

    Cp = v.positive("Cp", Cp, "F")
    subs = parse_netlist(text)
    top = pick_subckt(subs, subckt)
    cards = flatten(subs, top)
    try:
        port = to_oneport(cards)
    except NotReducible as exc:
        reason = str(exc)
    else:
        v = st.assess(port, Cp, margin=margin, spice=spice, spice_kwargs={"writer": "own"})
        ev = dict(v.evidence)
        ev["netlist"] = {"ran": True, "subckt": top.name, "reduced_to": repr(port)}
        return st.Verdict(v.stable, v.status, v.margin, v.required_margin, v.poles, v.unstable,
                          types.MappingProxyType(ev), v.summary)
    br, n = branches(cards, Cp)
    poles, nul = st.mna_poles(br, n, return_nullity=True)
    cls = st.classify(poles, margin, semisimple_zeros=nul, n_neutral=nul)
    evidence: dict = {"netlist": {"ran": True, "subckt": top.name, "reduced_to": None, "why": reason},
                      "blocked_loop_mna": {"ran": True, "poles": poles, "max_re": cls["max_re"],
                                           "status": cls["status"]}}
    statuses = [cls["status"]]
    notes = []
    if spice:
        from shuntcircuit.spice import checks as spice_checks

        res = spice_checks.confirm_subckt(regenerated_subckt(cards), "DUT", Cp, python_poles=poles,
                                          python_status=cls["status"])
        for key, val in res.items():
            evidence[key] = val
            if not val.get("ran"):
                statuses.append("unconfirmed")
                notes.append(f"{key} did not run: {val.get('reason')}")
            else:
                statuses.append(val["status"])
                if val["status"] == "unconfirmed":
                    notes.append(f"{key} disagrees with the MNA poles")
    return st.combine(statuses, [cls["max_re"]], list(cls["unstable"]), poles, evidence, notes, margin)


__all__ = ["NetlistError", "NotReducible", "parse_value", "parse_netlist", "pick_subckt", "flatten",
           "to_oneport", "read_oneport", "branches", "regenerated_subckt", "assess_netlist"]
