"""The whole system as one ngspice deck: modal plate, N piezoelectric patches and their shunt netlists.

Each mode of the modal basis (:func:`shuntcircuit.mechanics.modal_basis.modal_basis`: retained plate modes
plus the residual modes) becomes a series branch in the *impedance analogy*: force -> voltage (1 V = 1 N),
velocity -> current (1 A = 1 m/s), modal mass ``M`` -> inductance (H), stiffness ``M Omega_i^2`` ->
``1/C`` (F), viscous damping ``2 zeta Omega_i M`` -> resistance (ohm). Per patch ``k``:

* the electrical port ``p<k>``: the blocked capacitance ``Cp_k`` to ground and one CCCS per mode drawing
  ``-gamma_k psi_ik u_i`` (``u_i`` the modal velocity, the current of the mode's sense source), so that the
  current into the patch is ``I_k = s Cp_k V_k - gamma_k s Theta_k``, ``Theta_k = sum_i psi_ik q_i``;
* the edge line moment ``m<k>`` (a 1-ohm summing node fed by VCCSs): ``M_k = -gamma_k V_k - K_k Theta_k``,
  with ``Theta_k`` read from the modal spring forces ``k_i q_i`` (the capacitor voltages), so no node floats
  at DC;
* in every mode branch a VCVS ``psi_ik M_k``: ``M (s^2 + 2 zeta Omega_i s + Omega_i^2) q_i = sum_k psi_ik M_k
  + F_i``, exactly the equations of :mod:`shuntcircuit.stability.coupled` and
  :class:`shuntcircuit.stability.nyquist_matrix.PlateSourceMatrix` (same basis, same
  :func:`shuntcircuit.transducer.piezo.patch_parameters`).

The per-mode sums (port currents, moments) run through 1-ohm summing nodes and the moments and forces reach
the modes through unity VCVS buffers, :data:`FAN` modes per node, so that no row or column of the matrix is
dense (dense rows let ngspice's ordering fill in).

The truncated modes enter through the basis's N residual modes (their exact static compliance and second
moment), written as ordinary branches: the deck's short-circuit admittance matrix is then the Python
``Y_s(s) = s diag(Cp) + s Gamma S (I + K S)^-1 Gamma`` to rounding. Point forces ``F_j`` at ``(x_j, y_j)``
drive the retained plate modes through ``phi_i(x_j, y_j)`` (one VCVS per mode and force, controlled by the
force's source node ``f<j>``); the residual modes are not driven (as in Python), unless the basis comes from
:func:`reduce_basis` and the deck is built with ``drive_residual=True``: then they carry the lumped plate
modes' cross term between the forces and the patches (:class:`ReducedBasis`, ``docs/system.md``).

Loss: viscous modal damping ``zeta`` (default ``plate.eta / 2``) is a resistor, exact in AC and transient.
The hysteretic loss factor ``K (1 + j eta)`` of :func:`shuntcircuit.stability.coupled.frequency_response`
has no exact time-domain form (it is not causal); it is not offered here.

Shunts are whole netlist files (the design job's ``P*.cir``, ``P*_build.cir`` or a user's), screened by the
reader's whitelist (:func:`shuntcircuit.spice.reader.check_netlist_text`) and embedded in the deck (not
``.include``-d by path: what ngspice reads is what was screened); subcircuit names defined by more than one
file are renamed with a per-file suffix. Terminal ``a`` of a shunt sits on the patch port, ``b`` on ground.

Rain on the roof (:func:`ac_rain`): the point forces as uncorrelated sources, one sweep each, powers summed;
on the grid of :func:`rain_points` this is exactly the spatially white excitation of the Python model for the
retained modes. :func:`reduce_basis` keeps only the plate modes in a frequency window and lumps the others
into residual modes (fewer branches; its accuracy is measured in ``docs/system.md``). :func:`band_power` and
:func:`pwl_force_psd` turn a transient under :func:`random_forces` into band energies with batch-means errors
comparable with AC; :func:`force_rms_for_velocity` gives the force level of a band-rms plate velocity. With
``modal_drive`` / ``modal_signals`` every retained plate mode has its own force source instead: independent
modal forces of equal variance are rain on the roof for those modes (AC: one sweep per mode; transient: seeded
samples, optionally band-passed, at the level of :func:`modal_rms_for_velocity`).

Deck: plain SPICE3 elements (R, L, C, V, E, F, G, X and the shunts' own cards; the catalogue op-amp
macro-models bring ngspice B sources), optionally ``.options noopac``, and in a transient deck the XSPICE
``filesource`` code model reading the sampled forces from tables beside the deck (:attr:`SystemDeck.files`:
ngspice's PWL source costs ~samples^2); the analyses are added by
:func:`shuntcircuit.spice.runner.run_batch`. Derivation and costs: ``docs/system.md``. SI units.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shuntcircuit import __version__
from shuntcircuit import _validation as v
from shuntcircuit.mechanics.modal_basis import (
    ModalBasis,
    _residual_modes,
    basis_for,
    mode_indices,
    patch_geometries,
)
from shuntcircuit.mechanics.plate import Plate
from shuntcircuit.spice.reader import NetlistError, check_netlist_text, parse_netlist, pick_subckt
from shuntcircuit.spice.runner import SpiceError, run_batch, sweep_plan
from shuntcircuit.spice.writer import check_comment, format_samples, format_value
from shuntcircuit.transducer.piezo import patch_parameters

__all__ = [
    "ShuntFile",
    "SystemDeck",
    "build_system",
    "half_sine_amplitude",
    "ImpactRun",
    "impact_transient",
    "impact_threshold",
    "open_circuit_voltages",
    "ac_admittance_matrix",
    "ac_response",
    "ACResponse",
    "OPEN",
    "point_mode_shapes",
    "rain_points",
    "ac_rain",
    "RainResponse",
    "reduce_basis",
    "ReducedBasis",
    "random_forces",
    "sample_step",
    "TransientResult",
    "transient",
    "pwl_force_psd",
    "force_rms_for_velocity",
    "modal_rms_for_velocity",
    "BandPower",
    "band_power",
]

#: relative frequency agreement required between the requested and the simulated AC points
FREQ_RTOL = 1e-11
#: growth: the late/early rms ratio of the patch voltages above which a transient counts as growing
GROWTH_RATIO = 10.0
#: runaway: any node voltage above this (V) counts as unbounded (a linear unstable loop reaches 1e17 V and more)
RUNAWAY_V = 1e4
#: clipping: an op-amp output within this fraction of its rail counts as clipped
CLIP_FRACTION = 0.98
#: modes per summing node / buffer: bounds the entries of any row or column of the deck's matrix
FAN = 32
#: a shunt entry that leaves the port open (a leak resistor ``open_leak`` to ground keeps its DC node defined)
OPEN = "open"
#: waveforms per XSPICE filesource table (``signals<g>.txt`` beside the deck; :attr:`SystemDeck.files`): rows of
#: 17 numbers of <= 19 characters stay below the code model's ~500-character row limit
TABLE_COLUMNS = 16
#: default leak across an open port, ohm (``1 / (omega Cp R)`` ~ 1e-7 at 20 Hz for 100 nF)
OPEN_LEAK = 1e12


# ------------------------------------------------------------------------------------------ shunts


@dataclass(frozen=True)
class ShuntFile:
    """One shunt netlist to embed: its screened text and the two-terminal subcircuit to instantiate.

    Parameters
    ----------
    path : str or Path
        Netlist file (ASCII; screened by :func:`shuntcircuit.spice.reader.check_netlist_text`).
    subckt : str, optional
        The subcircuit (with or without ``SHUNT_``); default: the only top-level two-terminal ``SHUNT_*``.

    Attributes
    ----------
    text : str
        The screened file text.
    name : str
        Upper-case name of the chosen subcircuit.
    defined : tuple of str
        Upper-case names of every subcircuit the file defines.
    opamps : tuple of (str, str, str)
        ``(instance, out node, ref node)`` of the op-amp instances (four-pin subcircuits) directly inside
        the shunt, node names lower-case as in the file (``a``/``b`` the terminals).
    rails : tuple of float or None
        The output swing ``hi`` (V, relative to ``ref``) of each op-amp's soft rail clamp, None if it has
        none (ideal op-amps).
    """

    path: str
    subckt: str | None = None
    text: str = field(init=False, repr=False)
    name: str = field(init=False)
    defined: tuple = field(init=False)
    opamps: tuple = field(init=False)
    rails: tuple = field(init=False)

    def __post_init__(self):
        p = Path(self.path)
        if not p.is_file():
            raise FileNotFoundError(f"shunt netlist {str(p)!r} not found")
        try:
            text = p.read_text(encoding="ascii")
        except UnicodeDecodeError as exc:
            raise NetlistError(f"{p}: netlist must be ASCII text ({exc})") from None
        check_netlist_text(text, source=str(p))
        subs = parse_netlist(text)
        top = pick_subckt(subs, self.subckt)
        opamps, rails = [], []
        for c in top.cards:
            if c.kind == "X" and len(subs[c.extra[0]].ports) == 4:
                opamps.append((c.name.lower(), c.nodes[2], c.nodes[3]))
                rails.append(_rail_of(text, c.extra[0]))
        object.__setattr__(self, "path", str(p))
        object.__setattr__(self, "text", text)
        object.__setattr__(self, "name", top.name.upper())
        object.__setattr__(self, "defined", tuple(k for k in subs if k))
        object.__setattr__(self, "opamps", tuple(opamps))
        object.__setattr__(self, "rails", tuple(rails))


_RAIL_RE = re.compile(r"max\(\(V\(\w+,\w+\)-\(([-+0-9.e]+)\)\)", re.I)


def _rail_of(text: str, sub: str) -> float | None:
    """The upper output swing (V) of the catalogue macro-model ``sub`` (its soft rail B source), if any."""
    body = re.search(rf"^\.subckt\s+{re.escape(sub)}\s.*?^\.ends", text, re.I | re.M | re.S)
    if body is None:
        return None
    m = _RAIL_RE.search(body.group(0))
    return float(m.group(1)) if m else None


def _renamed(text: str, names: dict[str, str]) -> str:
    """``text`` with every whole token equal (case-insensitive) to a key of ``names`` replaced.

    Tokens are renamed wherever they occur in a card (subcircuit definitions, ``.ends`` and instance lines):
    consistent renaming inside one file keeps its meaning even where a node shares a subcircuit's name.
    """
    if not names:
        return text
    pat = re.compile(r"(?<![\w.])(" + "|".join(re.escape(k) for k in names) + r")(?![\w.])", re.I)
    out = []
    for line in text.splitlines():
        if line.lstrip().startswith("*"):
            out.append(line)
        else:
            out.append(pat.sub(lambda m: names[m.group(1).upper()], line))
    return "\n".join(out)


def _is_open(s) -> bool:
    return isinstance(s, str) and not isinstance(s, Path) and s == OPEN


def _shunt_list(shunts, n: int) -> list:
    if shunts is None:
        return [None] * n
    if isinstance(shunts, str | Path | ShuntFile):
        shunts = [shunts] * n
    shunts = list(shunts)
    if len(shunts) != n:
        raise ValueError(f"shunts must be None, 'open', one netlist or one per patch ({n}); got {len(shunts)}")
    return [s if s is None or _is_open(s) or isinstance(s, ShuntFile) else ShuntFile(s) for s in shunts]


def _embed(shunts: list) -> tuple[list[str], list[str | None]]:
    """Deck lines of the distinct shunt files and the (possibly renamed) subcircuit of each patch."""
    files: list[ShuntFile] = []
    for s in shunts:
        if isinstance(s, ShuntFile) and not any(f.text == s.text and f.name == s.name for f in files):
            files.append(s)
    count: dict[str, int] = {}
    for f in files:
        for d in f.defined:
            count[d] = count.get(d, 0) + 1
    lines: list[str] = []
    names: dict[int, dict[str, str]] = {}
    for j, f in enumerate(files, start=1):
        ren = {d: f"{d}_F{j}" for d in f.defined if count[d] > 1}
        names[j] = ren
        lines.append(f"* ---- shunt file {j}: {Path(f.path).name}" + (f" (renamed: {', '.join(ren)})" if ren else ""))
        body = [ln for ln in _renamed(f.text, ren).splitlines() if ln.strip().lower() != ".end"]
        lines += body
    final = [names[j].get(d, d) for j, f in enumerate(files, start=1) for d in f.defined]
    if len(set(final)) != len(final):
        dup = sorted({d for d in final if final.count(d) > 1})
        raise ValueError(f"shunts: subcircuit names still clash after renaming: {', '.join(dup)}; rename them")
    subckt: list[str | None] = []
    for s in shunts:
        if not isinstance(s, ShuntFile):
            subckt.append(None if s is None else OPEN)
            continue
        j = next(i for i, f in enumerate(files, start=1) if f.text == s.text and f.name == s.name)
        subckt.append(names[j].get(s.name, s.name))
    return lines, subckt


# ------------------------------------------------------------------------------------------ the deck


@dataclass(frozen=True)
class SystemDeck:
    """An ngspice deck of the modal plate with N patches (build with :func:`build_system`).

    Attributes
    ----------
    text : str
        The deck (title, cards, ``.end``; no analysis: :func:`shuntcircuit.spice.runner.run_batch` adds it).
    basis : ModalBasis
        The modal basis written (retained and residual modes).
    Cp, gamma, stiffness : ndarray, shape (N,)
        Blocked capacitances (F), couplings (N/V), edge-rotation stiffnesses (N/m).
    zeta : float
        Viscous modal damping ratio.
    forces : ndarray, shape (n_forces, 2)
        Force points ``(x, y)``, m.
    shunts : tuple of str or None
        Per patch: the subcircuit instantiated on its port, None for a short (the port's 0 V source
        ``VP<k>``, whose current is measured) or :data:`OPEN` (the leak ``open_leak`` only).
    open_leak : float
        Resistance across an open port, ohm (its admittance ``1 / open_leak`` is the port's whole shunt).
    opamp_nodes : tuple of tuple
        Per patch: ``(out, ref)`` ngspice node names of its shunt's op-amps (lower case).
    opamp_rails : tuple of tuple
        Per patch: the rail swing (V) of each op-amp, None for ideal ones.
    n_elements : int
        Number of element cards written for the plate and patches (shunts not counted).
    drive_residual : bool
        The point forces drive the residual modes too (:func:`point_mode_shapes` with ``residual=True``).
    modal_drive : bool
        Every retained plate mode ``i`` has its own modal force source ``VQ<i>`` (1 V = 1 N of generalised
        force) in its branch: AC magnitude 0 (set per sweep by :func:`ac_rain`) or a sampled waveform.
    files : tuple of (str, str)
        Data files the deck reads by relative name, as ``(name, text)``: the waveform tables
        ``signals<g>.txt`` of a transient deck (XSPICE ``filesource``). Keep them beside the deck.
    """

    text: str
    basis: ModalBasis
    Cp: np.ndarray
    gamma: np.ndarray
    stiffness: np.ndarray
    zeta: float
    forces: np.ndarray
    shunts: tuple
    opamp_nodes: tuple
    opamp_rails: tuple
    n_elements: int
    open_leak: float = OPEN_LEAK
    drive_residual: bool = False
    modal_drive: bool = False
    files: tuple = ()

    @property
    def n_patches(self) -> int:
        """Number of patches N."""
        return self.Cp.size

    def mode_shapes(self) -> np.ndarray:
        """``phi_i(x_j, y_j)`` of every mode at every force point, shape (n_modes, n_forces); the residual rows
        are 0 unless the deck drives them (``drive_residual``, see :func:`point_mode_shapes`)."""
        return _mode_shapes(self.basis, self.forces, self.drive_residual)


def point_mode_shapes(basis: ModalBasis, forces, residual: bool = False) -> np.ndarray:
    """``phi_i(x_j, y_j)`` of every mode of ``basis`` at the points ``forces`` (m), shape (n_modes, n_forces).

    Residual modes have no shape (0) by default: the point forces do not drive them, in the deck as in
    Python. With ``residual`` (a basis from :func:`reduce_basis` only) their rows are the force couplings of
    the lumped plate modes, ``ReducedBasis.force_map @ phi_lumped(x_j, y_j)``: the residual modes then carry
    the lumped modes' static (high lump) or mass-like (low lump) response between the forces and the patches.

    Parameters
    ----------
    basis : ModalBasis
        The modal basis.
    forces : sequence of (x, y)
        Points strictly inside the plate, m.
    residual : bool
        Give the residual modes their force couplings (default False; needs a :class:`ReducedBasis`).

    Returns
    -------
    ndarray
        Dimensionless mode shapes (residual rows: generalised forces per newton).

    Raises
    ------
    ValueError
        A point outside the plate, a malformed array, or ``residual`` with a basis that is not a
        :class:`ReducedBasis`.
    """
    return _mode_shapes(basis, _forces(basis.plate, forces), residual)


def _sines(plate: Plate, m, n, forces: np.ndarray) -> np.ndarray:
    x, y = forces[:, 0], forces[:, 1]
    return np.sin(np.pi * np.asarray(m)[:, None] * x[None, :] / plate.Lx) * np.sin(
        np.pi * np.asarray(n)[:, None] * y[None, :] / plate.Ly
    )


def _mode_shapes(basis: ModalBasis, forces: np.ndarray, residual: bool = False) -> np.ndarray:
    out = np.zeros((basis.n_modes, forces.shape[0]))
    if residual and not isinstance(basis, ReducedBasis):
        raise ValueError(
            "residual=True (drive_residual) needs a basis from reduce_basis (a ReducedBasis, which knows the "
            f"lumped modes); got a {type(basis).__name__}: the residual of modal_basis is not driven by forces, "
            "in Python either"
        )
    if forces.size:
        out[: basis.n_plate] = _sines(basis.plate, basis.m, basis.n, forces)
        if residual and basis.force_map.size:
            out[basis.n_plate :] = basis.force_map @ _sines(basis.plate, basis.lumped_m, basis.lumped_n, forces)
    return out


def _forces(plate: Plate, forces) -> np.ndarray:
    f = np.asarray(forces if forces is not None else np.zeros((0, 2)), dtype=float)
    if f.ndim == 1 and f.size == 2:
        f = f[None, :]
    if f.ndim != 2 or f.shape[1] != 2:
        raise ValueError(f"forces must be a sequence of (x, y) points in m; got an array of shape {f.shape}")
    for j, (x, y) in enumerate(f):
        if not (0.0 < x < plate.Lx and 0.0 < y < plate.Ly):
            raise ValueError(
                f"forces[{j}] = ({x!r}, {y!r}) m must lie inside the plate (0 < x < {plate.Lx!r}, 0 < y < {plate.Ly!r})"
            )
    return f


def _signal_sources(t: np.ndarray, signals: list) -> tuple[list[str], tuple]:
    """XSPICE ``filesource`` devices driving every ``(node, waveform)`` of ``signals`` against ground, and their
    tables ``(name, text)``, :data:`TABLE_COLUMNS` waveforms per table.

    ngspice's PWL source searches its table from the start at every evaluation and every accepted step, so a
    transient of n samples costs ~n^2 (37 s for 20 sources of 10 000 samples, 150 s for 20 000); the code model
    keeps its place in the table (0.7 s and 2.8 s). It sets no breakpoints: the largest time step (the sample
    step by default) keeps the steps on the samples' scale. Two limits of ngspice 39's code model, measured:
    it reads rows of up to ~500 characters (longer rows come back as garbage: hence a few columns per table), and
    its output falls to 0 over the last interval of the table (hence one more row, the last values held).
    """
    # one more row, the last values held, so that the run's end lies inside the table
    tt = np.append(t, 2 * t[-1] - t[-2])
    lines = []
    tables = []
    for g, c0 in enumerate(range(0, len(signals), TABLE_COLUMNS), start=1):
        part = signals[c0 : c0 + TABLE_COLUMNS]
        k = len(part)
        W = np.stack([np.append(np.asarray(w, dtype=float), float(w[-1])) for _, w in part])
        name = f"signals{g}.txt"
        nodes = " ".join(n for n, _ in part)
        lines.append(f"* waveform table {name}: time (s) then {k} columns (N), linear between rows")
        lines.append(f"ASIG{g} %v([{nodes}]) sigtable{g}")
        lines.append(f'.model sigtable{g} filesource (file="{name}" timeoffset=0 timescale=1')
        lines.append("+ timerelative=false amplstep=false")
        lines.append(f"+ amploffset=[{' '.join(['0'] * k)}] amplscale=[{' '.join(['1'] * k)}])")
        cells = np.array(format_samples(np.vstack([tt[None, :], W]).T.ravel(), "signals"), dtype=object)
        table = "\n".join(" ".join(r) for r in cells.reshape(tt.size, k + 1).tolist()) + "\n"
        tables.append((name, table))
    return lines, tuple(tables)


def half_sine_amplitude(impulse: float, duration: float) -> float:
    """Peak force of a half-sine pulse of ``impulse`` (N s) over ``duration`` (s): ``pi J / (2 T)``, N."""
    return math.pi * v.finite("impulse", impulse, "N s") / (2.0 * v.positive("duration", duration, "s"))


def build_system(
    plate: Plate,
    patches,
    shunts=None,
    *,
    f_cut: float | None = None,
    basis: ModalBasis | None = None,
    Cp=None,
    gamma=None,
    stiffness=None,
    model: str = "spring",
    residual: bool = True,
    zeta: float | None = None,
    forces=None,
    force_signals=None,
    impacts=None,
    modal_drive: bool = False,
    modal_signals=None,
    noopac: bool = False,
    open_leak: float = OPEN_LEAK,
    pivrel: bool = False,
    drive_residual: bool = False,
    title: str = "shuntcircuit system: modal plate with piezoelectric patches",
) -> SystemDeck:
    """One ngspice deck of ``plate`` with ``patches``, their ``shunts`` and point forces (module docstring).

    Parameters
    ----------
    plate : Plate
        Simply supported plate (``eta`` sets the default damping ``zeta = eta / 2``).
    patches : sequence of PatchGeometry or piezo.Patch
        The N patches (disjoint, inside the plate).
    shunts : None, "open", a netlist path, ShuntFile, or a sequence of one per patch (each one of these)
        None: the port is short-circuited by a 0 V source ``VP<k>`` (AC magnitude 0, set per run by
        :func:`ac_admittance_matrix`); :data:`OPEN` (the string ``"open"``): open circuit, only the leak
        ``open_leak``; else the shunt's subcircuit (terminal ``a`` on the port).
    f_cut : float, optional
        Retained modes up to ``f_cut`` (Hz); or give ``basis``.
    basis : ModalBasis, optional
        Use this basis (e.g. ``plate_source_matrix(...).basis``); then ``f_cut`` must be None.
    Cp, gamma, stiffness, model
        Patch parameters as :func:`shuntcircuit.transducer.piezo.patch_parameters` (F, N/V, N/m).
    residual : bool
        Add the residual modes (default True; ``f_cut`` only).
    zeta : float, optional
        Viscous modal damping ratio (>= 0; default ``plate.eta / 2``).
    forces : sequence of (x, y), optional
        Point-force positions, m (strictly inside the plate). Each is a voltage source ``VF<j>`` on node
        ``f<j>`` (1 V = 1 N): AC magnitude 1 without ``force_signals``.
    impacts : sequence of (float, float), optional
        Per force point a half-sine pulse ``(impulse J in N s, duration T in s)``: ``F(t) = (pi J / (2 T))
        sin(pi t / T)`` for ``0 <= t <= T``, zero after (:func:`half_sine_amplitude`), written exactly as two
        series SIN sources, the second delayed by ``T`` (their sum vanishes after ``T``; ngspice places a
        breakpoint there). Not with ``force_signals``.
    force_signals : (t, w), optional
        Transient force waveforms: ``t`` (s, shape (n_t,), increasing from 0) and ``w`` (N, shape
        (n_forces, n_t)), joined linearly (e.g. from :func:`random_forces`): one XSPICE ``filesource`` reads
        them from the tables ``signals<g>.txt`` (:attr:`SystemDeck.files`) onto the nodes ``f<j>``.
    modal_drive : bool
        A modal force source ``VQ<i>`` in the branch of every retained plate mode (default False). In AC each
        is off (magnitude 0) until :func:`ac_rain` switches it on; independent modal forces of equal variance
        ``Lx Ly / 4`` per unit intensity are exactly rain on the roof for the retained modes (the grid of
        :func:`rain_points` without its ~modes x forces couplings). Not with ``drive_residual``.
    modal_signals : (t, W), optional
        Transient modal forces (implies ``modal_drive``): ``t`` (s, shape (n_t,), increasing from 0) and ``W``
        (N, shape (n_plate, n_t)), one column of the table per retained plate mode (e.g. :func:`random_forces` with
        ``n_forces = basis.n_plate``: rain on the roof of modal force rms ``W.std()``).
    noopac : bool
        Add ``.options noopac`` (default False): a linear deck's AC then skips the operating point and
        ngspice orders the AC matrix itself. With 1e9-gain ideal op-amps (the design job's ``P*.cir``)
        ngspice otherwise keeps the pivot order of the DC matrix and loses ~2.6e-7 in each shunt's
        admittance, which the near-cancelling negative-capacitance designs amplify to a few 1e-6 in the
        patch voltages; with ``noopac`` the first frequency of each sweep is exact to ~1e-12 (the order is
        reused along the sweep: ~6e-6 again two decades up). The ordering costs ~n^3: 1.8 s per sweep with
        122 modes, 19 s with 244 (docs/system.md). Not needed for the plate alone or for passive shunts
        (1e-12 without it); ignored by ngspice for non-linear decks (catalogue op-amp macro-models).
    open_leak : float
        Resistor across each open port, ohm (> 0; default :data:`OPEN_LEAK`): without a DC path the port
        node floats and the operating point is singular.
    pivrel : bool
        Add ``pivrel=1`` (full partial pivoting; default False: it did not improve the accuracy, and costs
        about 15x the AC run time on a 500-mode deck).
    drive_residual : bool
        Let the point forces drive the residual modes of a :func:`reduce_basis` basis through the lumped plate
        modes' force couplings (default False, the Python model's convention: its residual modes are not
        driven; see :func:`point_mode_shapes` and ``docs/system.md``).
    title : str
        Deck title (one printable line).

    Returns
    -------
    SystemDeck

    Raises
    ------
    TypeError, ValueError
        Bad plate, patches, patch parameters, ``zeta``, forces or signals; neither or both of ``f_cut`` and
        ``basis``; ``drive_residual`` without a :class:`ReducedBasis`; a shunt netlist refused by the reader's
        screen or without a unique two-terminal shunt.
    FileNotFoundError
        A shunt netlist that does not exist.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    geoms = patch_geometries(plate, patches)
    N = len(geoms)
    Cp_a, g_a, K_a = patch_parameters(plate, patches, Cp, gamma, stiffness, model)
    z = plate.eta / 2.0 if zeta is None else v.nonnegative("zeta", zeta)
    open_leak = v.positive("open_leak", open_leak, "ohm")
    basis = basis_for(plate, geoms, f_cut, basis, residual)
    F = _forces(plate, forces)
    if force_signals is not None:
        t_sig, w_sig = (np.asarray(a, dtype=float) for a in force_signals)
        if w_sig.ndim == 1:
            w_sig = w_sig[None, :]
        if t_sig.ndim != 1 or w_sig.shape != (F.shape[0], t_sig.size) or t_sig.size < 2:
            raise ValueError(
                f"force_signals must be (t, w) with t of shape (n_t >= 2,) and w of shape "
                f"(n_forces={F.shape[0]}, n_t); got t {t_sig.shape}, w {w_sig.shape}"
            )
        if t_sig[0] != 0.0 or not np.all(np.diff(t_sig) > 0) or not np.all(np.isfinite(w_sig)):
            raise ValueError("force_signals: t must start at 0 s and increase strictly; w must be finite (N)")
    if impacts is not None:
        if force_signals is not None:
            raise ValueError("give force_signals or impacts, not both")
        impacts = [tuple(x) for x in impacts]
        if len(impacts) != F.shape[0] or any(len(x) != 2 for x in impacts):
            raise ValueError(
                f"impacts must give (impulse N s, duration s) for each of the {F.shape[0]} forces; got {impacts!r}"
            )
        impacts = [
            (v.finite("impact impulse", j_, "N s"), v.positive("impact duration", d_, "s")) for j_, d_ in impacts
        ]
    modal_drive = bool(modal_drive) or modal_signals is not None
    if modal_drive and drive_residual:
        raise ValueError(
            "modal_drive (or modal_signals) drives the retained plate modes only; drive_residual needs the point "
            "forces of rain_points(basis, residual=True) instead"
        )
    if modal_signals is not None and force_signals is not None:
        raise ValueError("give force_signals or modal_signals, not both (one waveform table per deck)")
    if modal_signals is not None:
        t_q, w_q = (np.asarray(a, dtype=float) for a in modal_signals)
        if t_q.ndim != 1 or w_q.shape != (basis.n_plate, t_q.size) or t_q.size < 2:
            raise ValueError(
                f"modal_signals must be (t, W) with t of shape (n_t >= 2,) and W of shape "
                f"(n_plate={basis.n_plate}, n_t); got t {t_q.shape}, W {w_q.shape}"
            )
        if t_q[0] != 0.0 or not np.all(np.diff(t_q) > 0) or not np.all(np.isfinite(w_q)):
            raise ValueError("modal_signals: t must start at 0 s and increase strictly; W must be finite (N)")
    sh = _shunt_list(shunts, N)
    shunt_lines, sub_names = _embed(sh)

    M = basis.mass
    Om = basis.omega
    psi = basis.psi
    drive_residual = bool(drive_residual)
    phi = _mode_shapes(basis, F, drive_residual)
    kmod = M * Om**2
    fmt = format_value
    lines = [
        check_comment(title, "title"),
        f"* generated by shuntcircuit {__version__} (shuntcircuit.spice.system.build_system); do not edit by hand",
        "* impedance analogy: 1 V = 1 N (modal force, line moment per patch edge), 1 A = 1 m/s (modal velocity);",
        "* mode i: L = M (kg), R = 2 zeta Omega_i M (N s/m), C = 1/(M Omega_i^2) (m/N),",
        "* sense source VU<i> (current u_i); its capacitor voltage is the spring force M Omega_i^2 q_i",
        f"* modes: {basis.n_plate} plate (to {basis.f_cut:.6g} Hz) + {basis.n_residual} residual; "
        f"M = {M!r} kg; viscous zeta = {z!r}",
        f"* patches: {N}; port p<k> (V), line moment m<k> (1 ohm summing node); forces: {F.shape[0]} at f<j>"
        + ("; the forces drive the residual modes (lumped modes' couplings)" if drive_residual else "")
        + ("; modal force source VQ<i> in every plate mode's branch" if modal_drive else ""),
        f"* groups of {FAN} modes: port-current sums w<k>_<g>, moment sums z<k>_<g>, buffers b<k>_<g>, bf<j>_<g>",
        "* features: SPICE3 R L C V E F G X"
        + (
            "; XSPICE filesource (analog code model) reading the waveform tables signals<g>.txt"
            if force_signals is not None or modal_signals is not None
            else ""
        )
        + "; the shunt files' own cards (catalogue op-amps: ngspice B sources)",
    ]
    opts = [o for o, on in (("noopac", noopac), ("pivrel=1", pivrel)) if on]
    if opts:
        lines.append(
            "* ngspice options: noopac = AC of a linear deck without operating point, pivots from the AC matrix"
        )
        lines.append(".options " + " ".join(opts))
    n_el = 0
    # modes in groups of FAN: the per-mode sums and fan-outs go through 1-ohm summing nodes and unity
    # buffers, so no matrix row or column holds more than ~FAN entries (dense port rows let ngspice's
    # ordering fill in: minutes per sweep with 1500 modes)
    groups = [range(i0, min(i0 + FAN, basis.n_modes)) for i0 in range(0, basis.n_modes, FAN)]
    group_of = np.repeat(np.arange(len(groups)), FAN)[: basis.n_modes]
    for k in range(N):
        p, m = f"p{k + 1}", f"m{k + 1}"
        lines.append(f"* patch {k + 1}: Cp = {Cp_a[k]!r} F, gamma = {g_a[k]!r} N/V, K = {K_a[k]!r} N/m")
        lines.append(f"CP{k + 1} {p} 0 {fmt(float(Cp_a[k]))}")
        if sub_names[k] is None:
            lines.append(f"VP{k + 1} {p} 0 dc 0 ac 0")
        elif sub_names[k] == OPEN:
            lines.append(f"RL{k + 1} {p} 0 {fmt(open_leak)}")
        else:
            lines.append(f"XS{k + 1} {p} 0 {sub_names[k]}")
        lines.append(f"RM{k + 1} {m} 0 1")
        lines.append(f"GM{k + 1} 0 {m} {p} 0 {fmt(float(-g_a[k]))}")
        n_el += 4
        for c, grp in enumerate(groups, start=1):
            w, zn, bn = f"w{k + 1}_{c}", f"z{k + 1}_{c}", f"b{k + 1}_{c}"
            # w: sum of -gamma psi_ik u_i over the group, drawn from the port; z: -K psi_ik q_i into the moment
            lines.append(f"RW{k + 1}_{c} {w} 0 1")
            lines.append(f"GP{k + 1}_{c} {p} 0 {w} 0 1")
            lines.append(f"EB{k + 1}_{c} {bn} 0 {m} 0 1")
            n_el += 3
            if K_a[k] != 0.0:
                lines.append(f"RZ{k + 1}_{c} {zn} 0 1")
                lines.append(f"GZ{k + 1}_{c} 0 {m} {zn} 0 1")
                n_el += 2
            for i in grp:
                if psi[i, k] == 0.0:
                    continue
                lines.append(f"FP{k + 1}_{i + 1} 0 {w} VU{i + 1} {fmt(float(-g_a[k] * psi[i, k]))}")
                n_el += 1
                if K_a[k] != 0.0:
                    # K Theta_k from the spring force k_i q_i of mode i (its capacitor voltage)
                    gain = -K_a[k] * psi[i, k] / kmod[i]
                    lines.append(f"GK{k + 1}_{i + 1} 0 {zn} c{i + 1} s{i + 1} {fmt(float(gain))}")
                    n_el += 1
    signals = []  # (node, waveform) of the table source
    for j in range(F.shape[0]):
        if impacts is not None:
            imp, dur = impacts[j]
            amp, fr = fmt(half_sine_amplitude(imp, dur)), fmt(0.5 / dur)
            lines.append(f"* force {j + 1}: half-sine pulse, impulse {imp!r} N s over {dur!r} s")
            lines.append(f"VF{j + 1} f{j + 1} g{j + 1} dc 0 SIN(0 {amp} {fr} 0)")
            lines.append(f"VG{j + 1} g{j + 1} 0 dc 0 SIN(0 {amp} {fr} {fmt(dur)})")
            n_el += 2
        elif force_signals is None:
            lines.append(f"VF{j + 1} f{j + 1} 0 dc 0 ac 1")
            n_el += 1
        else:
            signals.append((f"f{j + 1}", w_sig[j]))
        for c in range(1, len(groups) + 1):
            lines.append(f"EBF{j + 1}_{c} bf{j + 1}_{c} 0 f{j + 1} 0 1")
            n_el += 1
    for i in range(basis.n_modes):
        kind = "plate" if i < basis.n_plate else "residual"
        lines.append(f"* mode {i + 1} ({kind}): f = {float(Om[i]) / (2 * math.pi)!r} Hz")
        prev = "0"
        c = int(group_of[i]) + 1
        src = [(f"b{k + 1}_{c}", psi[i, k]) for k in range(N)]
        src += [(f"bf{j + 1}_{c}", phi[i, j]) for j in range(F.shape[0])]
        for t, (ctl, gain) in enumerate(src):
            if gain == 0.0:
                continue
            node = f"x{i + 1}_{t + 1}"
            lines.append(f"E{i + 1}_{t + 1} {node} {prev} {ctl} 0 {fmt(float(gain))}")
            prev = node
            n_el += 1
        if modal_drive and i < basis.n_plate:
            if modal_signals is None:
                lines.append(f"VQ{i + 1} q{i + 1} {prev} dc 0 ac 0")
            else:
                lines.append(f"EQ{i + 1} q{i + 1} {prev} fq{i + 1} 0 1")
                signals.append((f"fq{i + 1}", w_q[i]))
            prev = f"q{i + 1}"
            n_el += 1
        lines.append(f"LU{i + 1} {prev} r{i + 1} {fmt(float(M))}")
        lines.append(f"RU{i + 1} r{i + 1} c{i + 1} {fmt(float(2.0 * z * Om[i] * M))}")
        lines.append(f"CU{i + 1} c{i + 1} s{i + 1} {fmt(float(1.0 / kmod[i]))}")
        lines.append(f"VU{i + 1} s{i + 1} 0 dc 0")
        n_el += 4
    files = ()
    if signals:
        src, files = _signal_sources(t_sig if force_signals is not None else t_q, signals)
        lines += src
        n_el += len(files)
    lines += shunt_lines
    lines.append(".end")
    op_nodes, op_rails = [], []
    for k, s in enumerate(sh):
        if not isinstance(s, ShuntFile):
            op_nodes.append(())
            op_rails.append(())
            continue
        loc = {"a": f"p{k + 1}", "b": "0"}

        def node(n, k=k, loc=loc):
            return loc.get(n, f"xs{k + 1}.{n}")

        op_nodes.append(tuple((node(o), node(r)) for _, o, r in s.opamps))
        op_rails.append(tuple(s.rails))
    return SystemDeck(
        text="\n".join(lines) + "\n",
        basis=basis,
        Cp=v.readonly(Cp_a),
        gamma=v.readonly(g_a),
        stiffness=v.readonly(K_a),
        zeta=z,
        forces=v.readonly(F),
        shunts=tuple(sub_names),
        opamp_nodes=tuple(op_nodes),
        opamp_rails=tuple(op_rails),
        n_elements=n_el,
        open_leak=open_leak,
        drive_residual=drive_residual,
        modal_drive=modal_drive,
        files=files,
    )


# ------------------------------------------------------------------------------------------ AC runs


def _ac_runs(deck: str, f, setups: list[list[str]], vectors: list[str], timeout: float) -> list[dict]:
    """For each list of ``alter`` commands in ``setups``: the AC results at ``f`` (Hz) of ``vectors``."""
    f = v.frequency(f).ravel()
    order = np.argsort(f)
    fs = f[order]
    if np.any(np.diff(fs) <= 0):
        raise ValueError("f must not hold duplicate frequencies (Hz)")
    plan = sweep_plan(fs)
    commands = []
    for alters in setups:
        for i, (cmd, _) in enumerate(plan):
            # alter lines go with the first sweep of their setup, so each command still writes one plot;
            # plots already written are destroyed (each kept plot made every later analysis slower: 36 sweeps
            # of a 2000-card deck took 4.4 s with, 1.9 s without)
            drop = ["destroy all"] if commands else []
            commands.append("\n".join(drop + (alters if i == 0 else []) + [cmd]))
    plots = run_batch(deck, commands, ["frequency"] + vectors, timeout=timeout)
    out = []
    for s in range(len(setups)):
        parts: dict[str, list] = {name: [] for name in vectors}
        for i, (cmd, expected) in enumerate(plan):
            pl = plots[s * len(plan) + i]
            got = np.real(pl.vectors["frequency"])[: expected.size]
            if got.size != expected.size or not np.allclose(got, expected, rtol=FREQ_RTOL, atol=0):
                raise RuntimeError(
                    f"ngspice '{cmd}' returned frequencies other than those requested; not interpolating"
                )
            for name in vectors:
                parts[name].append(np.asarray(pl.vectors[name.lower()], dtype=complex)[: expected.size])
        res = {}
        for name in vectors:
            arr = np.empty(f.size, dtype=complex)
            arr[order] = np.concatenate(parts[name])
            res[name] = arr
        out.append(res)
    return out


def ac_admittance_matrix(sd: SystemDeck, f, timeout: float = 600.0) -> np.ndarray:
    """The patch short-circuit admittance matrix ``Y_s`` (S) from ngspice AC: one sweep per column.

    Column ``l``: 1 V AC on port ``l`` (its source ``VP<l>``), the other ports shorted; ``Y[k, l] = -i(VP<k>)``
    (ngspice's branch current flows into the source's + node). The forces are switched off.

    Parameters
    ----------
    sd : SystemDeck
        Built without shunts (every port a short).
    f : float or array_like
        Frequencies, Hz (> 0, distinct).
    timeout : float
        Seconds allowed for the ngspice run.

    Returns
    -------
    ndarray of complex, shape (f.size, N, N)

    Raises
    ------
    ValueError
        A port carries a shunt, or bad frequencies.
    SpiceError
        ngspice failed.
    """
    if any(s is not None for s in sd.shunts):
        raise ValueError("ac_admittance_matrix needs every port short-circuited (build the deck with shunts=None)")
    N = sd.n_patches
    off = [f"alter @vf{j + 1}[acmag]=0" for j in range(sd.forces.shape[0])]
    setups = [off + [f"alter @vp{k + 1}[acmag]={1 if k == col else 0}" for k in range(N)] for col in range(N)]
    vec = [f"i(vp{k + 1})" for k in range(N)]
    runs = _ac_runs(sd.text, f, setups, vec, timeout)
    nf = runs[0][vec[0]].size
    Y = np.empty((nf, N, N), dtype=complex)
    for col, r in enumerate(runs):
        for k in range(N):
            Y[:, k, col] = -r[vec[k]]
    return Y


@dataclass(frozen=True)
class ACResponse:
    """AC response of a system deck to its point forces (1 N each, in phase).

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz.
    voltages : ndarray, shape (nf, N)
        Patch voltages ``V_k`` (V).
    currents : ndarray, shape (nf, N)
        Current into each short-circuited patch (A); NaN on shunted ports.
    velocities : ndarray, shape (nf, n_modes)
        Modal velocities ``u_i`` (m/s), retained and residual modes.
    kinetic : ndarray
        Time-averaged kinetic energy of the retained plate modes, ``M/4 sum |u_i|^2`` (J).
    potential : ndarray
        Time-averaged strain energy of the retained plate modes, ``M Omega_i^2 /4 sum |u_i / omega|^2`` (J).
    residual_kinetic, residual_potential : ndarray
        The same sums over the residual modes (J; zero without them).
    """

    f: np.ndarray
    voltages: np.ndarray
    currents: np.ndarray
    velocities: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    residual_kinetic: np.ndarray
    residual_potential: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """Kinetic + strain energy of all modes, retained and residual (J; Python's ``FrequencyResponse.total``)."""
        return self.kinetic + self.potential + self.residual_kinetic + self.residual_potential


def _energies(b: ModalBasis, U: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, ...]:
    """Time-averaged kinetic and strain energies (J) of the retained and the residual modes from the modal
    velocity phasors ``U`` (nf, n_modes), m/s, at ``w`` (rad/s)."""
    u2 = np.abs(U) ** 2
    kin = 0.25 * b.mass * u2
    pot = kin * b.omega[None, :] ** 2 / w[:, None] ** 2
    n = b.n_plate
    return kin[:, :n].sum(1), pot[:, :n].sum(1), kin[:, n:].sum(1), pot[:, n:].sum(1)


def ac_response(sd: SystemDeck, f, timeout: float = 600.0) -> ACResponse:
    """Patch voltages, currents and modal velocities under the deck's point forces (1 N AC each).

    Parameters
    ----------
    sd : SystemDeck
        A deck with at least one force.
    f : float or array_like
        Frequencies, Hz (> 0, distinct).
    timeout : float
        Seconds allowed for the ngspice run.

    Returns
    -------
    ACResponse

    Raises
    ------
    ValueError
        The deck has no force, or bad frequencies.
    SpiceError
        ngspice failed.
    """
    if sd.forces.shape[0] == 0:
        raise ValueError("ac_response needs a deck with forces (build it with forces=[(x, y), ...])")
    N = sd.n_patches
    nm = sd.basis.n_modes
    vec = [f"v(p{k + 1})" for k in range(N)] + [f"i(vu{i + 1})" for i in range(nm)]
    short = [k for k in range(N) if sd.shunts[k] is None]
    vec += [f"i(vp{k + 1})" for k in short]
    r = _ac_runs(sd.text, f, [[]], vec, timeout)[0]
    fv = v.frequency(f).ravel()
    V = np.stack([r[f"v(p{k + 1})"] for k in range(N)], axis=1)
    I = np.full(V.shape, np.nan + 0j)
    for k in short:
        I[:, k] = -r[f"i(vp{k + 1})"]
    U = np.stack([r[f"i(vu{i + 1})"] for i in range(nm)], axis=1)
    kin, pot, rkin, rpot = _energies(sd.basis, U, 2 * np.pi * fv)
    return ACResponse(
        f=fv,
        voltages=V,
        currents=I,
        velocities=U,
        kinetic=kin,
        potential=pot,
        residual_kinetic=rkin,
        residual_potential=rpot,
    )


# ------------------------------------------------------------------------------------------ rain on the roof


def rain_points(basis: ModalBasis, residual: bool = False) -> tuple[np.ndarray, float]:
    """Point forces that are exactly rain on the roof for the retained modes of ``basis``, and their weight.

    A grid of ``P_x x P_y`` interior points ``x_j = j Lx / (P_x + 1)``, ``y_l = l Ly / (P_y + 1)`` with ``P_x``
    the largest ``m``, ``P_y`` the largest ``n`` of the retained modes. The discrete orthogonality of the
    sines (``sum_j sin(m pi j / (P + 1)) sin(m' pi j / (P + 1)) = (P + 1)/2 delta_mm'`` for ``m, m' <= P``) makes
    uncorrelated forces of variance ``w = Lx Ly / ((P_x + 1)(P_y + 1))`` (the area per point) drive the
    retained modes with uncorrelated modal forces of variance ``Lx Ly / 4``: the spatially white pressure of
    unit intensity of :class:`shuntcircuit.stability.coupled.FrequencyResponse`, exactly (not in the mean).

    With ``residual`` (a :class:`ReducedBasis`) the grid also covers the lumped plate modes' indices, so that
    the forces are white for them too and the residual modes they drive (``drive_residual``) receive the
    generalised-force covariance ``(Lx Ly / 4) force_map force_map^T`` of white pressure, exactly.

    Parameters
    ----------
    basis : ModalBasis
        The basis (its retained modes' indices ``m``, ``n``).
    residual : bool
        Cover the lumped modes of a :class:`ReducedBasis` too (default False).

    Returns
    -------
    points : ndarray, shape (P_x P_y, 2)
        Force positions ``(x, y)``, m.
    weight : float
        Variance per force per unit rain intensity, m^2 (the area per point); the ``weight`` of
        :func:`ac_rain`.

    Raises
    ------
    ValueError
        ``residual`` with a basis that is not a :class:`ReducedBasis`.
    """
    pl = basis.plate
    m, n = basis.m, basis.n
    if residual:
        if not isinstance(basis, ReducedBasis):
            raise ValueError(f"residual=True needs a basis from reduce_basis; got a {type(basis).__name__}")
        m, n = np.concatenate([m, basis.lumped_m]), np.concatenate([n, basis.lumped_n])
    px, py = int(np.max(m)), int(np.max(n))
    x = np.arange(1, px + 1) * pl.Lx / (px + 1)
    y = np.arange(1, py + 1) * pl.Ly / (py + 1)
    X, Y = np.meshgrid(x, y, indexing="ij")
    return np.stack([X.ravel(), Y.ravel()], axis=1), pl.Lx * pl.Ly / ((px + 1) * (py + 1))


@dataclass(frozen=True)
class RainResponse:
    """Expected AC response of a system deck to its point forces taken as uncorrelated (rain on the roof).

    Each force is its own sweep (the others at zero) and the powers are summed, times ``weight`` (the
    variance of each force), as the columns of ``Y_s`` are summed into a matrix.

    Attributes
    ----------
    f : ndarray
        Frequencies, Hz.
    voltage_power : ndarray, shape (nf, N)
        ``E|V_k|^2``, V^2 per unit of the excitation.
    kinetic, potential : ndarray
        Expected time-averaged kinetic and strain energies of the retained plate modes, J per unit of the
        excitation.
    residual_kinetic, residual_potential : ndarray
        The same for the residual modes, J.
    weight : float
        The variance per force used.
    """

    f: np.ndarray
    voltage_power: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    residual_kinetic: np.ndarray
    residual_potential: np.ndarray
    weight: float

    @property
    def total(self) -> np.ndarray:
        """Kinetic + strain energy of all modes (J), the ``E`` of Eq. 2 (Python's ``FrequencyResponse.total``)."""
        return self.kinetic + self.potential + self.residual_kinetic + self.residual_potential


def ac_rain(sd: SystemDeck, f, weight: float = 1.0, timeout: float = 600.0) -> RainResponse:
    """Patch voltage powers and plate energies under the deck's point forces as uncorrelated sources.

    One ngspice run: one sweep per force (its AC magnitude 1, the others 0), powers summed times ``weight``.
    With the points and weight of :func:`rain_points` this is the rain-on-the-roof response per unit rain
    intensity of the Python model (:func:`shuntcircuit.stability.coupled.responses_on_basis`, viscous
    damping) on the same basis. A deck built with ``modal_drive`` is swept over its modal force sources
    ``VQ<i>`` instead (its point forces, if any, stay off): with ``weight = Lx Ly / 4`` the same rain on the
    roof, in one sweep per retained mode and without the grid's couplings.

    Parameters
    ----------
    sd : SystemDeck
        A deck with at least one force, or built with ``modal_drive``.
    f : float or array_like
        Frequencies, Hz (> 0, distinct).
    weight : float
        Variance of each force per unit of the excitation (> 0; e.g. m^2 per unit rain intensity).
    timeout : float
        Seconds allowed for the ngspice run.

    Returns
    -------
    RainResponse

    Raises
    ------
    ValueError
        The deck has no force, bad frequencies or weight.
    SpiceError
        ngspice failed.
    """
    src, n_f = ("vq", sd.basis.n_plate) if sd.modal_drive else ("vf", sd.forces.shape[0])
    if n_f == 0:
        raise ValueError(
            "ac_rain needs a deck with forces (build it with forces=rain_points(basis)[0]) or modal_drive=True"
        )
    weight = v.positive("weight", weight)
    N, nm = sd.n_patches, sd.basis.n_modes
    # every force off in the text, then two alters per sweep: ngspice's alter costs grow with the deck, and
    # n_f alters per sweep made 36 sweeps cost 5 s instead of 0.3 s
    text = re.sub(r"^(VF\d+ f\d+ 0 dc 0) ac 1$", r"\1 ac 0", sd.text, flags=re.M)
    setups = [
        ([f"alter @{src}{col}[acmag]=0"] if col else []) + [f"alter @{src}{col + 1}[acmag]=1"] for col in range(n_f)
    ]
    vec = [f"v(p{k + 1})" for k in range(N)] + [f"i(vu{i + 1})" for i in range(nm)]
    runs = _ac_runs(text, f, setups, vec, timeout)
    fv = v.frequency(f).ravel()
    w = 2 * np.pi * fv
    vp = np.zeros((fv.size, N))
    en = [np.zeros(fv.size) for _ in range(4)]
    for r in runs:
        vp += np.abs(np.stack([r[f"v(p{k + 1})"] for k in range(N)], axis=1)) ** 2
        U = np.stack([r[f"i(vu{i + 1})"] for i in range(nm)], axis=1)
        for acc, e in zip(en, _energies(sd.basis, U, w), strict=True):
            acc += e
    return RainResponse(
        f=fv,
        voltage_power=weight * vp,
        kinetic=weight * en[0],
        potential=weight * en[1],
        residual_kinetic=weight * en[2],
        residual_potential=weight * en[3],
        weight=weight,
    )


# ------------------------------------------------------------------------------------------ deck reduction


@dataclass(frozen=True)
class ReducedBasis(ModalBasis):
    """A :class:`~shuntcircuit.mechanics.modal_basis.ModalBasis` from :func:`reduce_basis`, which also knows the
    plate modes it lumped into its residual modes and how a point force reaches those residual modes.

    Attributes
    ----------
    lumped_m, lumped_n : ndarray of int
        Indices of the lumped plate modes: first those above ``f_hi``, then those below ``f_lo``.
    force_map : ndarray, shape (n_residual, lumped_m.size)
        Residual-mode generalised forces per unit modal force of each lumped mode: a point force ``F`` at
        ``(x, y)`` gives the residual modes ``force_map @ phi_lumped(x, y) F`` (:func:`point_mode_shapes` with
        ``residual=True``). Block-diagonal: the high residual modes carry the high lump, the low ones the low
        lump; the basis's own residual modes (not driven in the basis it came from) contribute nothing.
    """

    lumped_m: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    lumped_n: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=int))
    force_map: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


def _force_map(psi_r: np.ndarray, d_r: np.ndarray, psi_l: np.ndarray, d_l: np.ndarray) -> np.ndarray:
    """``T`` (n_r, n_l) with ``psi_r^T diag(d_r) T = psi_l^T diag(d_l)`` of least ``d_r``-weighted norm.

    ``d`` is the compliance weight of each mode (``1/K`` for the quasi-static high lump, ``1/M`` for the
    mass-like low lump): the residual modes driven by ``T F_l`` reproduce the lumped modes' cross term
    ``psi_l^T diag(d_l) F_l`` between modal forces and patch rotations exactly (N residual modes of rank N).
    """
    sq = np.sqrt(d_r)
    return (1.0 / sq)[:, None] * (np.linalg.pinv(psi_r.T * sq[None, :]) @ (psi_l.T * d_l[None, :]))


def reduce_basis(basis: ModalBasis, f_lo: float | None = None, f_hi: float | None = None) -> ReducedBasis:
    """``basis`` with only the plate modes in ``[f_lo, f_hi]`` kept; the others lumped into residual modes.

    Modes above ``f_hi`` (and the basis's own residual modes) become N residual modes with their exact static
    compliance ``sum psi psi^T / K`` and second moment ``sum psi psi^T M / K^2``, as
    :func:`shuntcircuit.mechanics.modal_basis.modal_basis` builds its residual above ``f_cut`` (the same
    construction): the short-circuit admittance is exact at DC and to first order in ``(omega /
    Omega)^2`` for the lumped modes. Modes below ``f_lo`` become N low residual modes with their inverse-mass
    moment ``sum psi psi^T / M`` and stiffness moment ``sum psi psi^T Omega^2 / M`` (the mass-like asymptote
    ``-sum psi psi^T / (M omega^2) (1 + Omega^2 / omega^2)`` well above them). By default the residual modes
    are not driven by the point forces (as in Python), so the forced response of the lumped modes is lost;
    the returned basis also carries the lumped plate modes' force couplings (:attr:`ReducedBasis.force_map`),
    which ``build_system(..., drive_residual=True)`` writes into the deck: then the residual modes reproduce
    the lumped modes' static (high) or mass-like (low) cross term between forces and patch rotations. Both
    measured in ``docs/system.md``.

    Parameters
    ----------
    basis : ModalBasis
        The full basis (e.g. modes to twice the band top, with its residual).
    f_lo : float, optional
        Lowest plate mode kept, Hz (>= 0; None: keep all low modes).
    f_hi : float, optional
        Highest plate mode kept, Hz (> f_lo, <= basis.f_cut; None: ``basis.f_cut``).

    Returns
    -------
    ReducedBasis
        Kept plate modes, then the high residual modes, then the low ones; ``f_cut = f_hi``.

    Raises
    ------
    ValueError
        ``f_lo``/``f_hi`` out of range or no plate mode left between them.
    """
    if not isinstance(basis, ModalBasis):
        raise TypeError(f"basis must be a modal_basis.ModalBasis; got {type(basis).__name__}")
    lo = 0.0 if f_lo is None else v.nonnegative("f_lo", f_lo, "Hz")
    hi = basis.f_cut if f_hi is None else v.positive("f_hi", f_hi, "Hz")
    if not lo < hi <= basis.f_cut * (1 + 1e-12):
        raise ValueError(f"need 0 <= f_lo < f_hi <= basis.f_cut = {basis.f_cut!r} Hz; got f_lo={lo!r}, f_hi={hi!r}")
    M, lam, psi, n = basis.mass, basis.omega**2, basis.psi, basis.n_plate
    fp = basis.omega[:n] / (2 * math.pi)
    keep = (fp >= lo) & (fp <= hi)
    if not np.any(keep):
        raise ValueError(f"no plate mode of the basis lies in [f_lo, f_hi] = [{lo!r}, {hi!r}] Hz")
    high = np.concatenate([fp > hi, np.ones(basis.n_residual, bool)])
    low = np.concatenate([fp < lo, np.zeros(basis.n_residual, bool)])
    lam_keep = lam[:n][keep]
    parts_psi, parts_lam, maps = [psi[:n][keep]], [lam_keep], []
    hp, lp = fp > hi, fp < lo  # the lumped plate modes (the basis's own residual modes are not driven)
    if np.any(high):
        ph, lh = psi[high], lam[high]
        r0 = (ph / (M * lh)[:, None]).T @ ph
        r1 = (ph / (M * lh**2)[:, None]).T @ ph
        psi_r, lam_r = _residual_modes(0.5 * (r0 + r0.T), 0.5 * (r1 + r1.T), M, float(lam_keep.max()))
        parts_psi.append(psi_r)
        parts_lam.append(lam_r)
        maps.append(_force_map(psi_r, 1.0 / (M * lam_r), psi[:n][hp], 1.0 / (M * lam[:n][hp])))
    if np.any(low):
        pl_, ll = psi[low], lam[low]
        psi_r, lam_r = _low_modes(pl_.T @ pl_ / M, (pl_ * (ll / M)[:, None]).T @ pl_, M, float(lam_keep.min()))
        parts_psi.append(psi_r)
        parts_lam.append(lam_r)
        maps.append(_force_map(psi_r, np.full(lam_r.size, 1.0 / M), pl_, np.full(ll.size, 1.0 / M)))
    psi_all, lam_all = np.vstack(parts_psi), np.concatenate(parts_lam)
    fmap = np.zeros((sum(t.shape[0] for t in maps), sum(t.shape[1] for t in maps)))
    r = c = 0
    for t in maps:
        fmap[r : r + t.shape[0], c : c + t.shape[1]] = t
        r, c = r + t.shape[0], c + t.shape[1]
    return ReducedBasis(
        plate=basis.plate,
        m=basis.m[keep],
        n=basis.n[keep],
        omega=np.sqrt(lam_all),
        psi=psi_all,
        mass=M,
        n_plate=int(np.count_nonzero(keep)),
        n_residual=int(lam_all.size - np.count_nonzero(keep)),
        f_cut=float(hi),
        lumped_m=np.concatenate([basis.m[hp], basis.m[lp]]),
        lumped_n=np.concatenate([basis.n[hp], basis.n[lp]]),
        force_map=fmap,
    )


def _low_modes(s0: np.ndarray, s1: np.ndarray, mass: float, lam_max: float) -> tuple[np.ndarray, np.ndarray]:
    """Modes (psi_r (n_r, N), lam_r) with ``psi_r^T psi_r / M = s0`` and ``psi_r^T diag(lam_r) psi_r / M = s1``."""
    s0 = 0.5 * (s0 + s0.T)
    w, Q = np.linalg.eigh(s0)
    keep = w > 1e-12 * float(w.max()) if w.size and w.max() > 0 else np.zeros(w.size, bool)
    if not np.any(keep):
        return np.zeros((0, s0.shape[0])), np.zeros(0)
    w, Q = w[keep], Q[:, keep]
    Lh, Li = Q * np.sqrt(w), Q / np.sqrt(w)  # s0 ~ Lh Lh^T, Li^T Lh = I
    lam_r, B = np.linalg.eigh(Li.T @ (0.5 * (s1 + s1.T)) @ Li)
    lam_r = np.clip(lam_r, lam_max * 1e-6, lam_max)  # rounding: stay a positive mode below the kept ones
    return math.sqrt(mass) * (B.T @ Lh.T), lam_r


# ------------------------------------------------------------------------------------------ transient


#: force samples per period of the deck's highest retained plate mode (:func:`sample_step`)
SAMPLES_PER_PERIOD = 20


def sample_step(basis: ModalBasis) -> float:
    """Default force sample step (s) of a transient on ``basis``: 1/:data:`SAMPLES_PER_PERIOD` of the period of
    its highest retained plate mode, rounded down to 1, 2 or 5 x 10^k.

    The linearly joined samples then hold the force spectrum within 2 % of flat up to that mode (their exact
    shape, :func:`pwl_force_psd`, enters every prediction); the sample step is also the largest time step, so
    the run time is about inversely proportional to it, and ngspice's own truncation-error control refines
    the step further where the response needs it.

    Parameters
    ----------
    basis : ModalBasis
        The deck's basis.

    Returns
    -------
    float
        The step, s.
    """
    f_top = float(np.max(basis.omega[: basis.n_plate])) / (2 * math.pi) if basis.n_plate else float(basis.f_cut)
    raw = 1.0 / (SAMPLES_PER_PERIOD * f_top)
    k = math.floor(math.log10(raw))
    return max(c * 10.0**k for c in (1.0, 2.0, 5.0) if c * 10.0**k <= raw * (1 + 1e-12))


def random_forces(
    n_forces: int, t_stop: float, dt: float, rms: float, seed: int, band=None
) -> tuple[np.ndarray, np.ndarray]:
    """Independent Gaussian force samples (rain on the roof at points, or modal forces), joined linearly.

    White samples at step ``dt`` joined linearly: a noise with its spectrum rolling off above ``~1/(2 dt)``
    (:func:`pwl_force_psd`). With ``band`` the samples are band-passed (an ideal filter on the whole record's
    discrete Fourier transform): the spectrum inside ``band`` is that of the white samples, outside it none, so an
    excitation level defined over a band (``[excitation] velocity_rms`` over the MOF > 2 band) drives nothing
    below or above it (the plate's lowest modes, whose decay times are seconds, stay quiet).

    Parameters
    ----------
    n_forces : int
        Number of forces (>= 1).
    t_stop : float
        Duration, s (> 0).
    dt : float
        Sample step, s (> 0, < t_stop).
    rms : float
        Standard deviation of each sample, N (> 0).
    seed : int
        Seed of :func:`numpy.random.default_rng` (>= 0).
    band : (float, float), optional
        ``(f_lo, f_hi)``, Hz (``0 <= f_lo < f_hi``): keep only these frequencies; ``rms`` is then that of the
        white samples before the filter (their in-band spectrum).

    Returns
    -------
    t : ndarray, shape (n_t,)
        Times, s, from 0.
    w : ndarray, shape (n_forces, n_t)
        Forces, N (the first sample 0, so the run starts at rest).

    Raises
    ------
    ValueError
        A value out of range.
    """
    if isinstance(n_forces, bool) or int(n_forces) != n_forces or n_forces < 1:
        raise ValueError(f"n_forces must be an integer >= 1; got {n_forces!r}")
    t_stop = v.positive("t_stop", t_stop, "s")
    dt = v.positive("dt", dt, "s")
    if not dt < t_stop:
        raise ValueError(f"dt must be below t_stop = {t_stop!r} s; got dt={dt!r} s")
    rms = v.positive("rms", rms, "N")
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be an integer >= 0; got {seed!r}")
    if band is not None:
        if not isinstance(band, tuple | list) or len(band) != 2:
            raise ValueError(f"band must be a pair (f_lo, f_hi) in Hz; got {band!r}")
        b_lo, b_hi = v.nonnegative("band[0]", band[0], "Hz"), v.positive("band[1]", band[1], "Hz")
        if not b_lo < b_hi:
            raise ValueError(f"band must satisfy f_lo < f_hi (Hz); got {band!r}")
    n_t = int(math.floor(t_stop / dt + 1e-9)) + 1
    t = np.arange(n_t) * dt
    w = np.random.default_rng(int(seed)).normal(0.0, rms, size=(int(n_forces), n_t))
    if band is not None:
        f = np.fft.rfftfreq(n_t, dt)
        keep = (f >= b_lo) & (f <= b_hi)
        w = np.fft.irfft(np.fft.rfft(w, axis=1) * keep[None, :], n=n_t, axis=1)
    w[:, 0] = 0.0
    return t, w


@dataclass(frozen=True)
class TransientResult:
    """A transient of a system deck: raw evidence and simple statistics (no stability verdict).

    Attributes
    ----------
    t : ndarray
        Times, s (ngspice's own steps).
    voltages : ndarray, shape (n_t, N)
        Patch voltages, V.
    opamp_out : tuple of ndarray
        Per patch, an array (n_t, n_opamps) of op-amp output voltages relative to their ``ref`` pin, V.
    growth_ratio : float
        rms of all patch voltages over the last quarter of the run divided by that over the second quarter
        (about 1 for a bounded stationary response; large for a growing one).
    max_abs_voltage : float
        Largest |patch voltage| or |op-amp output| seen, V.
    clipping : tuple of tuple of float
        Per patch and op-amp: fraction of the (time-weighted) run with the output within
        :data:`CLIP_FRACTION` of its rail (NaN for an op-amp without rails).
    growing : bool
        ``growth_ratio > GROWTH_RATIO`` or ``max_abs_voltage > RUNAWAY_V`` or non-finite values.
    latched : bool
        Some op-amp clipped over more than half of the last quarter of the run.
    wall_time : float
        Seconds the ngspice run took.
    ngspice_ok : bool
        ngspice finished the run (False when it aborted, e.g. timestep too small after a runaway).
    velocities : ndarray, shape (n_t, n_modes), or None
        Modal velocities ``u_i`` (m/s) when asked for (``velocities=True``).
    options : tuple of (str, str)
        The ngspice ``.options`` the run used.
    probes : dict of str to ndarray
        The node voltages asked for with ``probes`` (V), by the name given.
    """

    t: np.ndarray
    voltages: np.ndarray
    opamp_out: tuple
    growth_ratio: float
    max_abs_voltage: float
    clipping: tuple
    growing: bool
    latched: bool
    wall_time: float
    ngspice_ok: bool
    velocities: np.ndarray | None = None
    options: tuple = ()
    probes: dict = field(default_factory=dict)

    @property
    def n_steps(self) -> int:
        """Number of time points ngspice returned."""
        return int(self.t.size)


#: ngspice transient options :func:`transient` accepts (numbers > 0, ``method`` one of TRAN_METHODS)
TRAN_OPTIONS = ("reltol", "abstol", "vntol", "chgtol", "trtol", "maxord", "method")
TRAN_METHODS = ("trap", "gear")


def _tran_options(options) -> tuple:
    if options is None:
        return ()
    out = []
    for k, val in dict(options).items():
        if k not in TRAN_OPTIONS:
            raise ValueError(f"options: {k!r} is not one of {', '.join(TRAN_OPTIONS)}")
        if k == "method":
            if val not in TRAN_METHODS:
                raise ValueError(f"options['method'] must be one of {', '.join(TRAN_METHODS)}; got {val!r}")
            out.append((k, str(val)))
        else:
            out.append((k, format_value(v.positive(f"options[{k!r}]", val))))
    return tuple(out)


def _rms(t: np.ndarray, x: np.ndarray, lo: float, hi: float) -> float:
    sel = (t >= lo) & (t <= hi)
    if np.count_nonzero(sel) < 2:
        return math.nan
    tt, xx = t[sel], x[sel]
    with np.errstate(over="ignore", invalid="ignore"):  # a runaway reaches 1e300 V: inf is the honest rms
        y = np.sum(xx**2, axis=1) if xx.ndim == 2 else xx**2
        return math.sqrt(float(np.trapezoid(y, tt) / (tt[-1] - tt[0])))


def transient(
    sd: SystemDeck,
    t_stop: float,
    t_step: float,
    timeout: float = 600.0,
    *,
    max_step: float | None = None,
    options=None,
    velocities: bool = False,
    probes=(),
) -> TransientResult:
    """Transient of ``sd`` (built with ``force_signals``) from rest to ``t_stop``.

    Parameters
    ----------
    sd : SystemDeck
        The deck (its sampled forces drive it).
    t_stop : float
        Simulated time, s (> 0).
    t_step : float
        Print step, s (> 0); also the largest time step unless ``max_step`` is given.
    timeout : float
        Seconds allowed for the ngspice run.
    max_step : float, optional
        Largest time step, s (> 0; default ``t_step``; the waveform table sets no breakpoints, so keep it at
        or below the sample step).
    options : mapping, optional
        ngspice ``.options`` for the run: ``reltol``, ``abstol``, ``vntol``, ``chgtol``, ``trtol``, ``maxord``
        (numbers > 0) and ``method`` ("trap" or "gear"). Costs and accuracy: ``docs/system.md``.
    velocities : bool
        Also return the modal velocities (all modes; for energies from the time series).
    probes : sequence of str
        Further node voltages to return (:attr:`TransientResult.probes`), as ngspice names them, e.g.
        ``"xs1.sv_fsq"`` (the fail-safe's switch control in patch 1's shunt); identifiers and dots only.

    Returns
    -------
    TransientResult

    Raises
    ------
    ValueError
        Bad times.
    SpiceError
        ngspice could not be started or timed out.
    """
    t_stop = v.positive("t_stop", t_stop, "s")
    t_step = v.positive("t_step", t_step, "s")
    if not t_step < t_stop:
        raise ValueError(f"t_step must be below t_stop = {t_stop!r} s; got {t_step!r} s")
    t_max = t_step if max_step is None else v.positive("max_step", max_step, "s")
    opts = _tran_options(options)
    deck = sd.text
    if opts:
        body = deck.rstrip()[: -len(".end")]
        deck = body + ".options " + " ".join(f"{k}={val}" for k, val in opts) + "\n.end\n"
    N = sd.n_patches
    vec = ["time"] + [f"v(p{k + 1})" for k in range(N)]
    op_vec = []
    for k in range(N):
        for o, r in sd.opamp_nodes[k]:
            op_vec.append((f"v({o})", f"v({r})" if r != "0" else None))
    for o, r in op_vec:
        vec.append(o)
        if r is not None and r not in vec:
            vec.append(r)
    nm = sd.basis.n_modes
    if velocities:
        vec += [f"i(vu{i + 1})" for i in range(nm)]
    probes = tuple(probes)
    for p_ in probes:
        if not isinstance(p_, str) or not re.fullmatch(r"[A-Za-z_][\w.]*", p_):
            raise ValueError(f"probes: each must be a node name (letters, digits, _ and .); got {p_!r}")
    vec += [f"v({p_.lower()})" for p_ in probes]
    cmd = f"tran {format_value(t_step)} {format_value(t_stop)} 0 {format_value(t_max)} uic"
    t0 = time.perf_counter()
    ok = True
    try:
        pl = run_batch(deck, [cmd], vec, timeout=timeout, files=dict(sd.files))[0]
    except SpiceError as exc:
        raise SpiceError(f"transient of the system deck ({t_stop!r} s) failed: {exc}") from exc
    wall = time.perf_counter() - t0
    t = np.real(pl.vectors["time"])
    if t.size < 2 or t[-1] < t_stop * (1 - 1e-9):
        ok = False
    V = np.stack([np.real(pl.vectors[f"v(p{k + 1})"]) for k in range(N)], axis=1)
    outs, clips = [], []
    idx = 0
    big = float(np.nanmax(np.abs(V))) if V.size else 0.0
    n_late = t >= t[0] + 0.75 * (t[-1] - t[0])
    latched = False
    for k in range(N):
        cols, cl = [], []
        for rail in sd.opamp_rails[k]:
            o, r = op_vec[idx]
            idx += 1
            x = np.real(pl.vectors[o]) - (np.real(pl.vectors[r]) if r else 0.0)
            cols.append(x)
            big = max(big, float(np.nanmax(np.abs(x))))
            if rail is None:
                cl.append(math.nan)
                continue
            hit = (np.abs(x) >= CLIP_FRACTION * rail).astype(float)
            dtw = np.gradient(t)
            cl.append(float(np.sum(hit * dtw) / np.sum(dtw)))
            if np.sum(hit[n_late] * dtw[n_late]) > 0.5 * np.sum(dtw[n_late]):
                latched = True
        outs.append(np.stack(cols, axis=1) if cols else np.zeros((t.size, 0)))
        clips.append(tuple(cl))
    T = t[-1]
    r_early = _rms(t, V, 0.25 * T, 0.5 * T)
    r_late = _rms(t, V, 0.75 * T, T)
    ratio = r_late / r_early if r_early > 0 else math.inf
    if math.isnan(ratio):
        ratio = math.inf
    finite = bool(np.all(np.isfinite(V)))
    growing = (not finite) or ratio > GROWTH_RATIO or big > RUNAWAY_V
    return TransientResult(
        t=t,
        voltages=V,
        opamp_out=tuple(outs),
        growth_ratio=float(ratio),
        max_abs_voltage=big,
        clipping=tuple(clips),
        growing=bool(growing),
        latched=latched,
        wall_time=wall,
        ngspice_ok=ok,
        velocities=np.stack([np.real(pl.vectors[f"i(vu{i + 1})"]) for i in range(nm)], axis=1) if velocities else None,
        options=opts,
        probes={p_: np.real(pl.vectors[f"v({p_.lower()})"]) for p_ in probes},
    )


# ------------------------------------------------------------------------------------------ impact on the plate


#: an op-amp output within this many volts of its rail is "on the rail" (V; as spice.checks.RAIL_MARGIN)
IMPACT_RAIL_MARGIN = 0.5


@dataclass(frozen=True)
class ImpactRun:
    """One impact transient of the whole system (:func:`impact_transient`). SI units.

    Attributes
    ----------
    impulse, duration : float
        The half-sine pulse: impulse (N s) and duration (s).
    point : (float, float)
        Where it strikes, m.
    state : str
        ``"recovered"``: no op-amp output on its rail and no latch supervisor's or fail-safe's switch closed in the
        last quarter of the run, not growing; ``"latched"``: some output on its rail through the last quarter;
        ``"held"``: a supervisor's switches still closed in the last quarter; ``"growing"``; ``"undecided"``;
        ``"aborted"`` (ngspice stopped early).
    last_on_rail : float
        The last instant any op-amp output was within :data:`IMPACT_RAIL_MARGIN` of its rail, s (0 if never).
    last_reset : float
        The last instant any latch supervisor's switches were closed, s (0 if never or none).
    settled : float
        The last instant any op-amp output was beyond 1 V, s.
    peak_patch, peak_output : float
        Largest ``|V|`` of any patch and of any op-amp output (against its reference), V.
    t_end : float
        Simulated time reached, s.
    failsafe_tripped : bool
        A fail-safe (:class:`shuntcircuit.spice.writer.FailSafe`) in some shunt latched.
    """

    impulse: float
    duration: float
    point: tuple
    state: str
    last_on_rail: float
    last_reset: float
    settled: float
    peak_patch: float
    peak_output: float
    t_end: float
    failsafe_tripped: bool = False

    @property
    def recovery_time(self) -> float:
        """When the shunts were back in normal operation: the later of the last instant on a rail and the last
        instant a supervisor's switches were closed, s."""
        return max(self.last_on_rail, self.last_reset)


def _impact_deck(plate, patches, shunts, impulse, duration, point, **kw) -> tuple[SystemDeck, list]:
    sd = build_system(plate, patches, shunts, forces=[point], impacts=[(impulse, duration)], **kw)
    sh = _shunt_list(shunts, sd.n_patches)
    probes = []
    for k, s in enumerate(sh):
        if isinstance(s, ShuntFile):
            low = s.text.lower()
            if "\nbsv_st " in low:
                probes.append((f"xs{k + 1}.sv_q", "reset"))
            if "\nbsv_fsst " in low:
                probes.append((f"xs{k + 1}.sv_fsq", "failsafe"))
    return sd, probes


def impact_transient(
    plate: Plate,
    patches,
    shunts,
    impulse: float,
    duration: float,
    point,
    t_stop: float,
    *,
    max_step: float = 2e-4,
    timeout: float = 600.0,
    **deck_options,
) -> ImpactRun:
    """An impact on the plate: a half-sine force pulse at ``point`` in the whole-system deck with the shunts,
    from rest, in ngspice; does every shunt come back to normal operation?

    Parameters
    ----------
    plate : Plate
    patches : sequence of PatchGeometry or piezo.Patch
    shunts
        As for :func:`build_system` (e.g. the netlists for building, with their latch supervisors).
    impulse : float
        Impulse of the pulse, N s.
    duration : float
        Its duration, s (> 0).
    point : (float, float)
        Where it strikes, m (strictly inside the plate).
    t_stop : float
        Simulated time, s; the final state is judged on the last quarter, so give at least four times the
        recovery expected (about 50 ms after a latch reset).
    max_step : float
        Largest time step and print step, s (if ngspice stops early: again with Gear integration and
        ``trtol=1``, then Gear with ``reltol=1e-4``).
    timeout : float
        Seconds allowed for each ngspice run.
    **deck_options
        Further keywords of :func:`build_system` (``basis`` or ``f_cut``, ``Cp``, ``gamma``, ``stiffness``,
        ``zeta``, ...).

    Returns
    -------
    ImpactRun

    Raises
    ------
    TypeError, ValueError
        As :func:`build_system`; bad times.
    SpiceError
        ngspice could not be started or timed out.
    """
    t_stop = v.positive("t_stop", t_stop, "s")
    max_step = v.positive("max_step", max_step, "s")
    pt = tuple(float(x) for x in point)
    sd, probes = _impact_deck(plate, patches, shunts, impulse, duration, pt, **deck_options)
    # ngspice may stop with "timestep too small" where the op-amps leave their rails or a supervisor's switches
    # close: again with Gear integration and a loose truncation-error tolerance, then Gear with a tight reltol
    # (on the benchmark a 0.02 N s knock needed the second: the first and plain Gear stopped at 29 ms)
    ladder = (
        (None, max_step),
        ({"method": "gear", "trtol": 1}, max_step),
        ({"method": "gear", "reltol": 1e-4}, max_step),
    )
    for opts, step in ladder:
        tr = transient(sd, t_stop, step, timeout=timeout, options=opts, probes=[p for p, _ in probes])
        if tr.ngspice_ok:
            break
    t = tr.t
    on = np.zeros(t.size, dtype=bool)
    big = np.zeros(t.size, dtype=bool)
    peak_out = 0.0
    for outs, rails in zip(tr.opamp_out, sd.opamp_rails, strict=True):
        for i, rail in enumerate(rails):
            x = np.abs(outs[:, i])
            peak_out = max(peak_out, float(np.nanmax(x)))
            big |= x > 1.0
            if rail is not None:
                on |= x > rail - IMPACT_RAIL_MARGIN
    tail = t >= t[0] + 0.75 * (t[-1] - t[0])
    reset = np.zeros(t.size, dtype=bool)
    tripped = False
    for name, kind in probes:
        closed = tr.probes[name] > 0.5
        if kind == "reset":
            reset |= closed
        else:
            tripped |= bool(closed.any())
            reset |= closed
    if not tr.ngspice_ok:
        state = "aborted"
    elif on[tail].all():
        state = "latched"
    elif reset[tail].any():
        state = "held"
    elif tr.growing:
        state = "growing"
    elif not on[tail].any():
        state = "recovered"
    else:
        state = "undecided"
    return ImpactRun(
        impulse=float(impulse),
        duration=float(duration),
        point=pt,
        state=state,
        last_on_rail=float(t[on].max()) if on.any() else 0.0,
        last_reset=float(t[reset].max()) if reset.any() else 0.0,
        settled=float(t[big].max()) if big.any() else 0.0,
        peak_patch=float(np.nanmax(np.abs(tr.voltages))),
        peak_output=peak_out,
        t_end=float(t[-1]),
        failsafe_tripped=tripped,
    )


def impact_threshold(
    plate: Plate,
    patches,
    shunts,
    duration: float,
    point,
    t_stop: float,
    *,
    j_lo: float,
    j_hi: float,
    rel_tol: float = 0.25,
    **options,
) -> dict:
    """The largest impulse the shunts are shown to recover from, by bisection of :func:`impact_transient`
    (geometric, between ``j_lo`` and ``j_hi``), assuming one threshold (recovered below, not above); a run that
    ngspice did not finish, or that is still switching at its end, counts as not shown to recover.

    Parameters
    ----------
    plate, patches, shunts, duration, point, t_stop
        As for :func:`impact_transient`.
    j_lo, j_hi : float
        Bracket, N s (0 < j_lo < j_hi).
    rel_tol : float
        Stop when ``j_hi / j_lo <= 1 + rel_tol``.
    **options
        Further keywords of :func:`impact_transient`.

    Returns
    -------
    dict
        ``largest`` (N s: the largest impulse seen to recover; 0 if ``j_lo`` does not, ``j_hi`` if it does),
        ``bracket`` (recovered, not recovered; None for a side not seen), ``runs`` (:class:`ImpactRun`, in order),
        ``undecided`` (the smallest impulse whose run ended ``"aborted"`` or ``"undecided"``, None if none).

    Raises
    ------
    ValueError
        Bad bracket or tolerance; as :func:`impact_transient`.
    """
    j_lo = v.positive("j_lo", j_lo, "N s")
    j_hi = v.positive("j_hi", j_hi, "N s")
    rel_tol = v.positive("rel_tol", rel_tol)
    if not j_lo < j_hi:
        raise ValueError(f"j_lo must be < j_hi; got j_lo = {j_lo} N s, j_hi = {j_hi} N s")
    runs: list[ImpactRun] = []

    def ok(j):
        r = impact_transient(plate, patches, shunts, j, duration, point, t_stop, **options)
        runs.append(r)
        return r.state == "recovered"  # aborted or undecided: not shown to recover

    def undecided():
        bad = [r.impulse for r in runs if r.state in ("aborted", "undecided")]
        return min(bad) if bad else None

    # the lower end first: it is usually the stated knock, whose outcome is wanted in any case
    if not ok(j_lo):
        return {"largest": 0.0, "bracket": (None, j_lo), "runs": runs, "undecided": undecided()}
    if ok(j_hi):
        return {"largest": j_hi, "bracket": (j_hi, None), "runs": runs, "undecided": None}
    lo, hi = j_lo, j_hi
    while hi / lo > 1.0 + rel_tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return {"largest": lo, "bracket": (lo, hi), "runs": runs, "undecided": undecided()}


def open_circuit_voltages(
    plate: Plate, patches, impulse: float, duration: float, point, t_stop: float, *, max_step: float = 2e-4, **kw
) -> np.ndarray:
    """Largest open-circuit voltage of each patch under an impact (a half-sine pulse at ``point``), V.

    The whole-system deck with every port open (:data:`OPEN`: only the leak ``open_leak``), driven by the pulse from
    rest: the patches' voltages are the modal response, ``V_k = gamma_k Theta_k / Cp_k`` with the open patches'
    own coupling included. What a patch charged by a knock brings to a hot plug.

    Parameters
    ----------
    plate, patches, impulse, duration, point, t_stop, max_step
        As for :func:`impact_transient` (no shunts).
    **kw
        Further keywords of :func:`build_system`.

    Returns
    -------
    ndarray, shape (N,)
        ``max_t |V_k(t)|``, V.
    """
    pt = tuple(float(x) for x in point)
    n = len(patch_geometries(plate, patches))
    sd = build_system(plate, patches, [OPEN] * n, forces=[pt], impacts=[(impulse, duration)], **kw)
    tr = transient(sd, v.positive("t_stop", t_stop, "s"), v.positive("max_step", max_step, "s"))
    return np.nanmax(np.abs(tr.voltages), axis=0)


# ------------------------------------------------------------------------------------------ time-series statistics


def pwl_force_psd(f, dt: float, rms: float) -> np.ndarray:
    """One-sided power spectral density (N^2/Hz) of :func:`random_forces`' signal: white samples joined linearly.

    Linear interpolation of independent samples (variance ``rms^2``, step ``dt``) is the sample train filtered
    by a triangle of half-width ``dt``: ``G(f) = 2 rms^2 dt sinc^4(f dt)`` (time-averaged; the variance
    ``int G df = 2 rms^2 / 3``).

    Parameters
    ----------
    f : float or array_like
        Frequencies, Hz (>= 0).
    dt : float
        Sample step, s (> 0).
    rms : float
        Standard deviation of each sample, N (> 0).

    Returns
    -------
    ndarray
        ``G(f)``, N^2/Hz, the shape of ``f``.
    """
    dt = v.positive("dt", dt, "s")
    rms = v.positive("rms", rms, "N")
    f = np.asarray(f, dtype=float)
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ValueError("f must be finite frequencies >= 0 Hz")
    return 2.0 * rms**2 * dt * np.sinc(f * dt) ** 4


def force_rms_for_velocity(
    plate: Plate,
    forces,
    velocity_rms: float,
    band,
    dt: float,
    *,
    f_cut: float | None = None,
    zeta: float | None = None,
    df: float = 1.0,
) -> float:
    """The rms (N) of :func:`random_forces`' samples that gives the bare plate a band-rms velocity.

    The level of ``[excitation] velocity_rms`` (:class:`shuntcircuit.config.ExcitationOptions`): the spatial
    mean square velocity of the bare plate (no patches) over ``band``. Under uncorrelated point forces at
    ``forces`` whose samples have rms ``sigma`` (PSD ``sigma^2 g(f)``, :func:`pwl_force_psd`), the plate modes
    (viscous ``zeta``, modal mass ``M = rho h Lx Ly / 4``) give ``<v^2> = (sigma^2 / 4) int_band g(f) sum_ij
    |omega phi_i(x_j) / Delta_i(omega)|^2 df`` (``int phi_i^2 dA = A / 4``), ``Delta_i = M (Omega_i^2 - omega^2 +
    2 j zeta Omega_i omega)``; ``sigma`` solves ``<v^2> = velocity_rms^2``. Closed form, no ngspice.

    Parameters
    ----------
    plate : Plate
        The plate.
    forces : sequence of (x, y)
        Force points, m (inside the plate).
    velocity_rms : float
        Spatial-average band rms velocity of the bare plate, m/s (> 0).
    band : (float, float)
        ``(f_lo, f_hi)``, Hz (``0 < f_lo < f_hi``).
    dt : float
        Sample step of the forces, s (> 0).
    f_cut : float, optional
        Plate modes summed, Hz (default twice ``f_hi``).
    zeta : float, optional
        Viscous modal damping ratio (>= 0; default ``plate.eta / 2``, the deck's).
    df : float
        Frequency step of the band integral, Hz (> 0; default 1 Hz, a fraction of the half-power width
        ``2 zeta f`` of the band's resonances).

    Returns
    -------
    float
        ``sigma``, N.

    Raises
    ------
    TypeError
        ``plate`` is not a :class:`Plate`.
    ValueError
        A value out of range, no force, or a point outside the plate.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    F = _forces(plate, forces)
    if F.shape[0] == 0:
        raise ValueError("forces must hold at least one point (x, y), m")
    return _level(plate, F, velocity_rms, band, dt, f_cut, zeta, df)


def modal_rms_for_velocity(
    plate: Plate,
    velocity_rms: float,
    band,
    dt: float,
    *,
    f_cut: float | None = None,
    zeta: float | None = None,
    df: float = 1.0,
) -> float:
    """The rms (N) of independent modal force samples (``modal_signals``) that gives the bare plate a band-rms
    velocity: rain on the roof at the level of ``[excitation] velocity_rms``.

    As :func:`force_rms_for_velocity` with ``sum_j phi_i(x_j)^2`` replaced by 1: every plate mode receives its
    own uncorrelated force of sample rms ``sigma``, so ``<v^2> = (sigma^2 / 4) int_band g(f) sum_i |omega /
    Delta_i(omega)|^2 df``. Same parameters (no ``forces``), same closed form, no ngspice.

    Returns
    -------
    float
        ``sigma``, N.

    Raises
    ------
    TypeError, ValueError
        As :func:`force_rms_for_velocity`.
    """
    return _level(plate, None, velocity_rms, band, dt, f_cut, zeta, df)


def _level(plate, F, velocity_rms, band, dt, f_cut, zeta, df) -> float:
    """Sample rms of the forces at ``F`` (None: one per plate mode) for a bare-plate band-rms velocity."""
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    vel = v.positive("velocity_rms", velocity_rms, "m/s")
    if not isinstance(band, tuple | list) or len(band) != 2:
        raise ValueError(f"band must be a pair (f_lo, f_hi) in Hz; got {band!r}")
    lo, hi = v.positive("band[0]", band[0], "Hz"), v.positive("band[1]", band[1], "Hz")
    if not lo < hi:
        raise ValueError(f"band must satisfy f_lo < f_hi (Hz); got {band!r}")
    dt = v.positive("dt", dt, "s")
    df = v.positive("df", df, "Hz")
    z = plate.eta / 2.0 if zeta is None else v.nonnegative("zeta", zeta)
    fc = 2.0 * hi if f_cut is None else v.positive("f_cut", f_cut, "Hz")
    m, n = mode_indices(plate, fc)
    if m.size == 0:
        raise ValueError(f"f_cut = {fc!r} Hz is below the first natural frequency of the plate")
    Om = 2 * math.pi * plate.natural_frequencies(m, n)
    M = plate.mass_per_area * plate.area / 4.0
    # sum over the forces of phi_i(x_j)^2; 1 per mode for independent modal forces
    phi2 = np.ones(m.size) if F is None else np.sum(_sines(plate, m, n, F) ** 2, axis=1)
    f = np.linspace(lo, hi, max(int(math.ceil((hi - lo) / df)), 2) + 1)
    w = 2 * math.pi * f
    dyn = M * (Om[None, :] ** 2 - w[:, None] ** 2 + 2j * z * Om[None, :] * w[:, None])
    per_n2 = 0.25 * np.trapezoid(
        pwl_force_psd(f, dt, 1.0) * np.sum(w[:, None] ** 2 * phi2 / np.abs(dyn) ** 2, axis=1), f
    )
    return vel / math.sqrt(float(per_n2))


@dataclass(frozen=True)
class BandPower:
    """Band-limited mean square of a time series, estimated by batch means over segments.

    Attributes
    ----------
    mean : float
        Mean over the segments of the band's mean square (units of ``x`` squared).
    stderr : float
        Standard error of ``mean`` (segment spread / sqrt(n_segments)).
    segments : ndarray
        The per-segment values.
    f_lo, f_hi : float
        The band the estimate covers, Hz: from half a bin below the first frequency bin in the requested band
        to half a bin above the last (bin width ``1 / (segment length)``); integrate predictions over it.
    """

    mean: float
    stderr: float
    segments: np.ndarray
    f_lo: float
    f_hi: float


def band_power(t, x, f_lo: float, f_hi: float, *, dt: float, t_settle: float = 0.0, n_segments: int = 8) -> BandPower:
    """Mean square of ``x`` in the band ``[f_lo, f_hi]`` from a time series, with a batch-means error.

    The series (ngspice's own steps) is resampled linearly at ``dt`` from ``t_settle`` on, prewhitened by its
    first difference, cut into ``n_segments`` equal segments, and each segment's Hann-windowed periodogram,
    recoloured by ``1 / |2 sin(pi f dt)|^2``, is summed over the band (columns of ``x`` added); the segments
    are the batches. Compare with ``int_band G(f) |H(f)|^2 df``.

    Parameters
    ----------
    t : array_like, shape (n_t,)
        Times, s (increasing).
    x : array_like, shape (n_t,) or (n_t, n)
        Samples; several columns are summed (e.g. modal velocities).
    f_lo, f_hi : float
        Band, Hz (``0 < f_lo < f_hi <= 1 / (2 dt)``).
    dt : float
        Resampling step, s (> 0).
    t_settle : float
        Start of the analysed part, s (>= 0; skips the start from rest).
    n_segments : int
        Number of segments (>= 2).

    Returns
    -------
    BandPower

    Raises
    ------
    ValueError
        Bad band, step, or too short a series for the segments.
    """
    dt = v.positive("dt", dt, "s")
    f_lo, f_hi = v.positive("f_lo", f_lo, "Hz"), v.positive("f_hi", f_hi, "Hz")
    if not f_lo < f_hi <= 0.5 / dt:
        raise ValueError(f"need 0 < f_lo < f_hi <= 1/(2 dt) = {0.5 / dt!r} Hz; got f_lo={f_lo!r}, f_hi={f_hi!r}")
    t_settle = v.nonnegative("t_settle", t_settle, "s")
    if isinstance(n_segments, bool) or int(n_segments) != n_segments or n_segments < 2:
        raise ValueError(f"n_segments must be an integer >= 2; got {n_segments!r}")
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    x = x[:, None] if x.ndim == 1 else x
    tu = np.arange(t_settle, t[-1] + 1e-12 * t[-1], dt)
    n = (tu.size - 1) // int(n_segments)
    if n < 8 or n * dt * f_lo < 2.0:
        raise ValueError(
            f"the series after t_settle = {t_settle!r} s is too short for {n_segments} segments in the band "
            f"from {f_lo!r} Hz (each segment must span at least 2 periods of f_lo)"
        )
    xu = np.stack([np.interp(tu, t, x[:, j]) for j in range(x.shape[1])], axis=1)
    # prewhiten by the first difference (|2 sin(pi f dt)|^2, undone per bin): the low plate modes carry most
    # of the power, and the window's leakage of it into the band biased the estimate by +30 %
    xu = np.diff(xu, axis=0)
    w = np.hanning(n)
    fk = np.fft.rfftfreq(n, dt)
    sel = (fk >= f_lo) & (fk <= f_hi)
    recolor = 1.0 / (2.0 * np.sin(np.pi * fk[sel] * dt)) ** 2
    seg = []
    for s in range(int(n_segments)):
        xs = xu[s * n : (s + 1) * n]
        X = np.fft.rfft(xs * w[:, None], axis=0)
        # one-sided PSD 2 |X|^2 dt / sum(w^2), times the bin width 1 / (n dt)
        seg.append(float(np.sum(2.0 * np.abs(X[sel]) ** 2 * recolor[:, None]) / (np.sum(w**2) * n)))
    seg = np.array(seg)
    return BandPower(
        mean=float(seg.mean()),
        stderr=float(seg.std(ddof=1) / math.sqrt(seg.size)),
        segments=seg,
        f_lo=float(fk[sel][0] - 0.5 / (n * dt)),
        f_hi=float(fk[sel][-1] + 0.5 / (n * dt)),
    )
