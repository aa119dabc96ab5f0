"""Running ngspice: the only module that starts it. AC impedance of a netlisted one-port, binary rawfile
reader, batch runner, and :func:`run_deck` for decks with their own ``.control`` block.

Two runners, same deck, same answer:

``pyspice``
    ngspice's shared library through PySpice's :class:`NgSpiceShared` (one instance, started once per process
    and reused, so later sweeps do not pay for the start). PySpice's subprocess backend is broken
    with ngspice 39 + numpy 2 and is not used. The harmless "Unsupported Ngspice version" log line is filtered;
    the rest of ngspice's output is captured and put into :class:`SpiceError` messages instead of the log.
``batch``
    ``ngspice -b -n deck.cir`` in a private temporary directory (so no ``.spiceinit`` of the caller's directory
    is read), results written with ``write`` as a binary rawfile and read by :func:`read_raw` (full double
    precision; ``wrdata`` text would give only ~1e-8).

Every ``ngspice -b`` run (:func:`run_batch`, :func:`run_deck`) gets ``-n``, a private temporary directory as
working directory and as ``HOME`` (so neither a ``.spiceinit`` of the caller's directory nor the user's is
read), a timeout, and no shell.

Frequencies are never interpolated: the sorted, duplicate-free request is cut into the longest runs that
ngspice can sweep exactly (:func:`sweep_plan`): linear runs become ``ac lin``, log runs ``ac dec`` (ngspice 39
spreads ``floor(N * decades)`` equal log steps from start to stop, so a log run needs an integer N that gives
its point count; any run under a decade has one; ``ac oct`` is not used, it does not end at the stop).
ngspice's frequencies then equal the requested ones to ~1e-13 relative (accumulated rounding of its steps); we
check 1e-11, retry once without whole-decade edge cases and then fall back to ``ac lin 1 f f`` per point if
ngspice ever disagrees. :func:`log_grid` builds log grids that take one command. SI units: Hz, ohm.
"""

from __future__ import annotations

import logging
import math
import os
import re
import shutil
import subprocess
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.spice.reader import read_netlist_checked
from shuntcircuit.spice.writer import R_LEAK, ac_testbench

RUNNERS = ("pyspice", "batch")
FREQ_RTOL = 1e-11


class SpiceError(RuntimeError):
    """ngspice is missing or failed; the message carries ngspice's own output."""


# ---------------------------------------------------------------------------------------------------------
# binary rawfile reader
@dataclass
class RawPlot:
    """One plot of a rawfile: header fields and vectors (names lower-cased, e.g. ``'frequency'``, ``'v(a)'``).

    Attributes
    ----------
    title, plotname, flags : str
        The rawfile header fields of the plot.
    vectors : dict of str to ndarray
        Lower-case vector name -> values (float64, or complex128 for a complex plot), in ngspice's units
        (Hz, s, V, A).
    """

    title: str
    plotname: str
    flags: str
    vectors: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def is_complex(self) -> bool:
        """Whether the plot holds complex vectors (an AC analysis)."""
        return "complex" in self.flags


def read_raw(path) -> list[RawPlot]:
    """Read an ngspice *binary* rawfile (one or more plots, e.g. written with ``set appendwrite``).

    Real plots hold one little-endian float64 per variable and point, complex plots two (re, im); the
    abscissa is stored the same way.

    Parameters
    ----------
    path : path-like
        The rawfile.

    Returns
    -------
    list of RawPlot
        The plots in file order.

    Raises
    ------
    SpiceError
        An ASCII rawfile, or a truncated or malformed header or data block.
    OSError
        The file cannot be read.
    """
    data = Path(path).read_bytes()
    plots, pos = [], 0
    while pos < len(data):
        hdr: dict[str, str] = {}
        names: list[str] = []
        in_vars = False
        while True:
            end = data.find(b"\n", pos)
            if end < 0:
                raise SpiceError(f"{path}: truncated rawfile header")
            line = data[pos:end].decode("ascii", "replace")
            pos = end + 1
            if line.startswith("Binary:"):
                break
            if line.startswith("Values:"):
                raise SpiceError(f"{path}: ASCII rawfile; set filetype=binary before write")
            if in_vars and line[:1] in ("\t", " ") and line.strip():
                parts = line.split()
                names.append(parts[1].lower())
                continue
            key, _, val = line.partition(":")
            hdr[key.strip()] = val.strip()
            in_vars = key.strip() == "Variables"
        try:
            nvar, npts = int(hdr["No. Variables"]), int(hdr["No. Points"])
        except (KeyError, ValueError) as exc:
            raise SpiceError(f"{path}: malformed rawfile header {hdr!r}") from exc
        if len(names) != nvar:
            raise SpiceError(f"{path}: header lists {len(names)} variables, expected {nvar}")
        cplx = "complex" in hdr.get("Flags", "")
        count = nvar * npts * (2 if cplx else 1)
        if pos + 8 * count > len(data):
            raise SpiceError(f"{path}: truncated rawfile data ({len(data) - pos} bytes, need {8 * count})")
        arr = np.frombuffer(data, dtype="<f8", count=count, offset=pos)
        pos += 8 * count
        arr = arr.view("<c16").reshape(npts, nvar) if cplx else arr.reshape(npts, nvar)
        plots.append(
            RawPlot(
                hdr.get("Title", ""),
                hdr.get("Plotname", ""),
                hdr.get("Flags", ""),
                {nm: np.array(arr[:, k]) for k, nm in enumerate(names)},
            )
        )
        while pos < len(data) and data[pos : pos + 1] in (b"\n", b"\r"):
            pos += 1
    return plots


# ---------------------------------------------------------------------------------------------------------
# sweep planning: hit the requested frequencies exactly
def _fmt(x: float) -> str:
    return repr(float(x))


def log_grid(fmin: float, fmax: float, points_per_decade: int) -> np.ndarray:
    """Log-spaced frequencies (Hz) from ``fmin`` to ``fmax`` (both included), about ``points_per_decade``.

    Exactly the grid of ngspice's ``ac dec points_per_decade fmin fmax`` (ngspice 39 takes
    ``floor(points_per_decade * decades)`` equal log steps ending at ``fmax``), so :func:`ac_impedance` runs
    it as one sweep.

    Parameters
    ----------
    fmin, fmax : float
        First and last frequency, Hz (``0 < fmin < fmax``).
    points_per_decade : int
        Points per decade (>= 1).

    Returns
    -------
    ndarray
        Frequencies, Hz, ascending.

    Raises
    ------
    TypeError
        ``fmin`` or ``fmax`` is not a real number.
    ValueError
        ``fmin`` or ``fmax`` not finite and > 0, ``fmax <= fmin``, or ``points_per_decade`` not a positive
        integer.
    """
    fmin, fmax = v.positive("fmin", fmin, "Hz"), v.positive("fmax", fmax, "Hz")
    if not fmax > fmin:
        raise ValueError(f"fmax must be > fmin; got fmin={fmin!r}, fmax={fmax!r}")
    if isinstance(points_per_decade, bool) or int(points_per_decade) != points_per_decade or points_per_decade < 1:
        raise ValueError(f"points_per_decade must be a positive integer; got {points_per_decade!r}")
    steps = max(1, math.floor(int(points_per_decade) * math.log10(fmax / fmin)))
    return np.geomspace(fmin, fmax, steps + 1)


def _point_plan(f):
    return [(f"ac lin 1 {_fmt(x)} {_fmt(x)}", f[i : i + 1]) for i, x in enumerate(f)]


def _log_command(f0: float, f1: float, n: int, strict: bool = False) -> str | None:
    """``ac dec`` that ngspice 39 turns into exactly ``n`` log-spaced points f0..f1, if one exists.

    ngspice 39 takes ``steps = floor(N * D)`` (D decades) equal log steps ending at the stop frequency (observed;
    its ``oct`` still steps by ``2**(1/N)`` without ending at the stop, so it is not used); we need an integer N
    with ``steps = n - 1``. ``N * D`` landing exactly on ``n - 1`` (a grid spanning whole decades) works for
    exact spans like 10 Hz..10 kHz; ``strict`` refuses it, for the retry after ngspice rounded such a case
    the other way. Never for two points: if ngspice's floor gives 0 steps it loops forever (seen with
    ``ac dec 1 37.3 373``, memory growing without bound).
    """
    lo = (n - 1) + (1e-9 if strict or n <= 2 else -1e-9)
    D = math.log10(f1 / f0)
    N = math.ceil(lo / D)
    if N >= 1 and lo <= N * D < n - 1e-6:
        return f"ac dec {N} {_fmt(f0)} {_fmt(f1)}"
    return None


def _uniform_run(x: np.ndarray, i: int) -> int:
    """Largest j such that x[i..j] is uniformly spaced (tolerance 1e-13 of max |x|); vectorised."""
    n = x.size
    if i >= n - 1:
        return i
    d = x[i + 1] - x[i]
    tail = x[i:]
    bad = np.abs(tail - (x[i] + np.arange(tail.size) * d)) > 1e-13 * max(1.0, float(np.max(np.abs(x))))
    first_bad = int(np.argmax(bad)) if bad.any() else tail.size
    return i + first_bad - 1


def sweep_plan(f_sorted: np.ndarray, strict: bool = False) -> list[tuple[str, np.ndarray]]:
    """ngspice ``ac`` commands that produce exactly the sorted, unique frequencies ``f_sorted`` (Hz).

    Returns ``[(command, frequencies_expected), ...]``. The frequencies are cut, left to right, into the
    longest runs that are linear grids of three or more points (one ``ac lin``; ngspice turns ``lin 2`` into a
    single point) or log grids ngspice can reproduce (one ``ac dec``; any log run spanning less
    than a decade qualifies, two points included); a point left alone is ``ac lin 1 f f``. A whole linear
    grid, or a log grid with an integer number of points per decade (e.g. :func:`log_grid`), is a single
    command; ``np.geomspace(10, 1e4, 2000)`` is three.

    Parameters
    ----------
    f_sorted : array_like
        Frequencies, Hz: sorted ascending, without duplicates, > 0.
    strict : bool
        Refuse ``ac dec`` runs whose ``N * decades`` lands exactly on the integer (for the retry after
        ngspice rounded such a case the other way).

    Returns
    -------
    list of (str, ndarray)
        ``(command, frequencies_expected)`` pairs, covering ``f_sorted`` in order.
    """
    f = np.asarray(f_sorted, dtype=float)
    n = f.size
    lf = np.log(f)
    plan: list[tuple[str, np.ndarray]] = []
    i = 0
    while i < n:
        if i == n - 1:
            plan += _point_plan(f[i:])
            break
        j_lin = _uniform_run(f, i)
        if j_lin - i + 1 < 3:
            j_lin = i
        j_log = _uniform_run(lf, i)
        while True:
            cmd_log = _log_command(f[i], f[j_log], j_log - i + 1, strict)
            if cmd_log is not None or j_log == i + 1:
                break
            # no integer points-per-decade for this run: shrink it towards under a decade (always possible,
            # unless one step alone spans a decade or more)
            j_log = max(i + 1, min(j_log - 1, int(np.searchsorted(lf, lf[i] + math.log(10.0) * 0.999)) - 1))
        if cmd_log is None:
            j_log = i
        if j_lin == i and j_log == i:
            plan += _point_plan(f[i : i + 1])
            i += 1
        elif j_lin >= j_log:
            plan.append((f"ac lin {j_lin - i + 1} {_fmt(f[i])} {_fmt(f[j_lin])}", f[i : j_lin + 1]))
            i = j_lin + 1
        else:
            plan.append((cmd_log, f[i : j_log + 1]))
            i = j_log + 1
    return plan


class _GridMismatch(SpiceError):
    pass


def _match(got_f: np.ndarray, expected: np.ndarray, cmd: str) -> slice:
    got_f = np.real(np.asarray(got_f))
    n = expected.size
    if got_f.size < n or not np.allclose(got_f[:n], expected, rtol=FREQ_RTOL, atol=0):
        worst = np.max(np.abs(got_f[:n] / expected[: got_f[:n].size] - 1)) if got_f.size else float("nan")
        raise _GridMismatch(
            f"ngspice '{cmd}' returned {got_f.size} frequencies that do not match the {n} requested "
            f"(worst relative difference {worst:.3g}); not interpolating"
        )
    return slice(0, n)


# ---------------------------------------------------------------------------------------------------------
# shared-library runner (PySpice)
class _PySpiceLogFilter(logging.Filter):
    """Drop PySpice's 'Unsupported Ngspice version' always, and everything while we capture output."""

    capturing = False

    def filter(self, record):
        if "Unsupported Ngspice version" in record.getMessage():
            return False
        return not self.capturing


_LOG_FILTER = _PySpiceLogFilter()
_LOCK = threading.RLock()
_SHARED = None


def _install_log_filter():
    for name in ("PySpice.Spice.NgSpice.Shared.NgSpiceShared", "PySpice.Spice.NgSpice.Shared", "PySpice"):
        lg = logging.getLogger(name)
        if _LOG_FILTER not in lg.filters:
            lg.addFilter(_LOG_FILTER)


def shared_ngspice():
    """The process-wide PySpice :class:`NgSpiceShared` instance (started on first use, then reused).

    Returns
    -------
    PySpice.Spice.NgSpice.Shared.NgSpiceShared

    Raises
    ------
    SpiceError
        PySpice is not importable or the ngspice shared library cannot be loaded (the message says what to
        install).
    """
    global _SHARED
    with _LOCK:
        if _SHARED is None:
            _install_log_filter()
            try:
                from PySpice.Spice.NgSpice.Shared import NgSpiceShared
            except ImportError as exc:
                raise SpiceError(f"PySpice is not importable ({exc}); install it or use runner='batch'") from exc
            try:
                _SHARED = NgSpiceShared.new_instance()
            except OSError as exc:
                raise SpiceError(
                    f"cannot load the ngspice shared library ({exc}); install libngspice0-dev "
                    f"(apt-get install libngspice0-dev) or set NGSPICE_LIBRARY_PATH"
                ) from exc
        return _SHARED


_NOISE = (
    "note: no compatibility mode",
    "circuit:",
    "doing analysis at temp",
    "no. of data rows",
    "binary raw file",
    "linear circuit, option noopac",
    'note: no ".plot"',
    "reference value",
    "using sparse",
    "total analysis time",
    "total elapsed time",
    "ngspice-",
    "******",
)


def _errors(lines) -> str:
    """ngspice's own output without the routine chatter (last 40 lines)."""
    keep = [ln.rstrip() for ln in lines if ln.strip() and not ln.strip().lower().startswith(_NOISE)]
    return "\n".join(keep[-40:]) or "(ngspice printed nothing)"


def _run_shared(deck: str, plan, vector: str) -> list[tuple[np.ndarray, np.ndarray]]:
    from PySpice.Spice.NgSpice.Shared import ffi

    ns = shared_ngspice()
    lib = ns._ngspice_shared  # PySpice's cffi handle; exec_command() raises on any stderr note
    out = []
    with _LOCK:
        _LOG_FILTER.capturing = True
        try:
            ns.clear_output()
            arr, keep = _circ_array(ffi, deck)
            rc = lib.ngSpice_Circ(arr)
            del arr, keep
            if rc or any(ln.lower().lstrip().startswith("error") for ln in ns._stderr + ns._stdout):
                raise SpiceError(
                    "ngspice (shared library) could not load the testbench:\n" + _errors(ns._stderr + ns._stdout)
                )
            for cmd, _expected in plan:
                ns.clear_output()
                before = set(ns.plot_names)
                lib.ngSpice_Command(cmd.encode("ascii"))
                cur = ffi.string(lib.ngSpice_CurPlot()).decode()
                if not cur.startswith("ac") or cur in before:  # never read somebody else's old plot
                    raise SpiceError(
                        f"ngspice (shared library) '{cmd}' produced no AC plot:\n" + _errors(ns._stderr + ns._stdout)
                    )
                try:
                    out.append(tuple(_shared_vector(lib, ffi, cur, name, cmd, ns) for name in ("frequency", vector)))
                finally:
                    lib.ngSpice_Command(f"destroy {cur}".encode("ascii"))
        finally:
            # ours is the current circuit, loaded or broken (a failed load leaves a "(null)" circuit
            # current); remcirc removes it and makes the previously loaded circuit current again
            lib.ngSpice_Command(b"remcirc")
            ns.clear_output()
            _LOG_FILTER.capturing = False
    return out


def _shared_vector(lib, ffi, plot: str, name: str, cmd: str, ns) -> np.ndarray:
    info = lib.ngGet_Vec_Info(f"{plot}.{name}".encode("ascii"))
    if info == ffi.NULL or info.v_length == 0:
        raise SpiceError(f"ngspice (shared library) '{cmd}': no vector {name!r}:\n" + _errors(ns._stderr + ns._stdout))
    nn = info.v_length
    if info.v_compdata != ffi.NULL:
        return np.frombuffer(ffi.buffer(info.v_compdata, 16 * nn), dtype="<c16").copy()
    return np.frombuffer(ffi.buffer(info.v_realdata, 8 * nn), dtype="<f8").copy()


def _circ_array(ffi, deck: str):
    lines = [ln for ln in deck.splitlines() if ln] + [""]
    keep = [ffi.new("char[]", ln.encode("ascii")) for ln in lines] + [ffi.NULL]
    return ffi.new("char *[]", keep), keep  # the C array points into the buffers in keep


# ---------------------------------------------------------------------------------------------------------
# batch runner (ngspice -b, binary rawfile)
def ngspice_executable() -> str:
    """Path of the ``ngspice`` program on ``PATH``.

    Returns
    -------
    str

    Raises
    ------
    SpiceError
        ngspice is not on ``PATH`` (the message says how to install it).
    """
    exe = shutil.which("ngspice")
    if exe is None:
        raise SpiceError("the ngspice program was not found on PATH; install it (Debian: apt-get install ngspice)")
    return exe


def run_batch(deck: str, commands: list[str], vectors: list[str], timeout: float = 120.0, files=None) -> list[RawPlot]:
    """Run ``deck`` (text, ending with ``.end``) with ``ngspice -b``: each command, then ``write`` ``vectors``.

    Returns the plots read back from the binary rawfile, one per command. The deck is written to a private
    temporary directory and passed by file; no shell is involved.

    Parameters
    ----------
    deck : str
        ASCII deck text ending with ``.end`` (no ``.control`` block: this function adds one).
    commands : list of str
        ngspice analysis commands (e.g. ``"tran 1u 5m uic"``, ``"ac lin 3 10 30"``), run in order.
    vectors : list of str
        Vectors to write after each command (e.g. ``["time", "v(a)"]``).
    timeout : float
        Seconds allowed for the run.
    files : mapping of str to str, optional
        Data files the deck reads by relative name (e.g. an XSPICE ``filesource`` table), written as ASCII
        beside it in the run's directory. Names: letters, digits, ``_ . -``, not ``deck.cir`` or ``out.raw``.

    Returns
    -------
    list of RawPlot
        One plot per command, vectors in ngspice's units (Hz, s, V, A).

    Raises
    ------
    ValueError
        ``deck`` does not end with ``.end``; a bad data file name.
    SpiceError
        ngspice is missing, cannot be started, times out, exits non-zero, writes no rawfile or the wrong
        number of plots (the message carries ngspice's output).
    """
    exe = ngspice_executable()
    if not deck.rstrip().lower().endswith(".end"):
        raise ValueError("deck must end with a .end line")
    body = deck.rstrip()[: -len(".end")].rstrip("\n")
    ctl = [".control", "set filetype=binary", "set appendwrite"]
    for cmd in commands:
        ctl.append(cmd)
        ctl.append("write out.raw " + " ".join(vectors))
    ctl += ["quit", ".endc", ".end"]
    data = dict(files or {})
    for name in data:
        if not isinstance(name, str) or not _DATA_NAME.fullmatch(name) or name in ("deck.cir", "out.raw"):
            raise ValueError(f"files: {name!r} is not a plain data file name (letters, digits, _ . -)")
    with tempfile.TemporaryDirectory(prefix="shuntcircuit-ngspice-") as tmp:
        deck_path = Path(tmp) / "deck.cir"
        deck_path.write_text(body + "\n" + "\n".join(ctl) + "\n", encoding="ascii")
        for name, text in data.items():
            (Path(tmp) / name).write_text(text, encoding="ascii")
        proc = _ngspice_batch(exe, tmp, deck_path.name, timeout)
        raw = Path(tmp) / "out.raw"
        msg = (proc.stderr or "") + (proc.stdout or "")
        if proc.returncode != 0 or not raw.exists():
            raise SpiceError(
                f"ngspice -b failed (exit code {proc.returncode}):\n"
                + _errors([ln for ln in msg.splitlines() if ln.strip()])
            )
        plots = read_raw(raw)
    if len(plots) != len(commands):
        raise SpiceError(
            f"ngspice -b wrote {len(plots)} plots for {len(commands)} commands:\n" + _errors(msg.splitlines())
        )
    return plots


_DATA_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}")


def _ngspice_batch(exe: str, tmp: str, deck_name: str, timeout: float) -> subprocess.CompletedProcess:
    """``ngspice -b -n deck`` in the private directory ``tmp`` (also its HOME), with a timeout, no shell."""
    env = dict(os.environ, HOME=tmp)  # no user ~/.spiceinit either
    try:
        return subprocess.run(
            [exe, "-b", "-n", deck_name], cwd=tmp, capture_output=True, text=True, timeout=timeout, env=env, check=False
        )
    except subprocess.TimeoutExpired as exc:
        raise SpiceError(f"ngspice -b timed out after {timeout} s") from exc
    except OSError as exc:
        raise SpiceError(f"cannot run ngspice ({exc})") from exc


def run_deck(deck: str, timeout: float = 60.0) -> tuple[str, dict[str, str]]:
    """Run a complete deck that carries its own ``.control`` block with ``ngspice -b -n``.

    The deck is written to a private temporary directory (the working directory and ``HOME`` of the run),
    so the files its commands write (``wrdata tran.txt ...``) land there and are returned. ngspice's exit
    status is not judged here: it exits 0 for a run that grew to 1e60 V and may exit non-zero for an
    aborted transient, which is evidence for the caller, not a failure of the runner.

    Parameters
    ----------
    deck : str
        ASCII deck text (title line, cards, ``.control`` ... ``.endc``, ``.end``).
    timeout : float
        Seconds allowed for the run.

    Returns
    -------
    output : str
        ngspice's standard output followed by its standard error.
    files : dict
        File name -> text of every file the run wrote into its directory (the deck itself excluded).

    Raises
    ------
    SpiceError
        If ngspice is not installed, cannot be started or runs longer than ``timeout``.
    TypeError
        If ``timeout`` is not a real number.
    ValueError
        If ``deck`` is not ASCII text or ``timeout`` is not finite and > 0.
    """
    if not isinstance(deck, str) or not deck.isascii():
        raise ValueError("deck must be ASCII text")
    timeout = v.positive("timeout", timeout, "s")
    exe = ngspice_executable()
    with tempfile.TemporaryDirectory(prefix="shuntcircuit-ngspice-") as tmp:
        (Path(tmp) / "deck.cir").write_text(deck, encoding="ascii")
        proc = _ngspice_batch(exe, tmp, "deck.cir", timeout)
        files = {
            f.name: f.read_text(encoding="ascii", errors="replace")
            for f in sorted(Path(tmp).iterdir())
            if f.name != "deck.cir" and f.is_file()
        }
    return (proc.stdout or "") + (proc.stderr or ""), files


def _run_batch_ac(deck: str, plan, vector: str, timeout: float) -> list[tuple[np.ndarray, np.ndarray]]:
    plots = run_batch(deck, [c for c, _ in plan], ["frequency", f"v({vector})"], timeout=timeout)
    return [(p.vectors["frequency"], p.vectors[f"v({vector})"]) for p in plots]


# ---------------------------------------------------------------------------------------------------------
# the public entry point
def _run_plan(deck, plan, runner, timeout) -> np.ndarray:
    if runner == "pyspice":
        results = _run_shared(deck, plan, "a")
    else:
        results = _run_batch_ac(deck, plan, "a", timeout)
    parts = []
    for (cmd, expected), (fv, va) in zip(plan, results, strict=True):
        sl = _match(fv, expected, cmd)
        parts.append(np.asarray(va[sl], dtype=complex))
    return np.concatenate(parts)


def ac_impedance(
    netlist_path, subckt: str, f, runner: str = "pyspice", r_leak: float = R_LEAK, timeout: float = 120.0
) -> np.ndarray:
    """Impedance (ohm) between the two terminals of subcircuit ``subckt`` of a netlist file, from ngspice AC.

    Parameters
    ----------
    netlist_path : path
        A netlist defining ``.subckt <subckt> a b`` (e.g. written by
        :func:`shuntcircuit.spice.writer.write_netlist`).
        It is screened first (:func:`shuntcircuit.spice.reader.check_netlist_text`, the one whitelist):
        ``.control`` blocks and other executable cards are refused.
    subckt : str
        Name of the two-terminal subcircuit (e.g. ``'SHUNT_P1'``).
    f : float or array_like
        Frequencies in Hz (> 0, finite, any shape, any order). The values are computed at exactly these
        frequencies (see the module docstring).
    runner : {'pyspice', 'batch'}
        Shared library via PySpice, or ``ngspice -b`` with a binary rawfile.
    r_leak : float
        Testbench DC leak (ohm) from terminal ``a`` to ground; removed exactly: ``Z = 1/(1/Z_tb - 1/r_leak)``.
    timeout : float
        Seconds allowed for the batch runner.

    Returns
    -------
    ndarray of complex
        Z(f) in ohm, same shape as ``f``.

    Raises
    ------
    FileNotFoundError
        ``netlist_path`` is not a file.
    ValueError
        Unknown ``runner``; invalid ``f`` or ``r_leak``; the netlist is not ASCII, is refused by the whitelist
        (:class:`~shuntcircuit.spice.reader.NetlistError`) or lacks a two-pin ``subckt``; an unsafe
        ``subckt`` name or netlist path.
    SpiceError
        ngspice (or PySpice for ``runner="pyspice"``) is missing or fails, or returns a non-finite impedance.
    """
    if runner not in RUNNERS:
        raise ValueError(f"runner must be one of {', '.join(map(repr, RUNNERS))}; got {runner!r}")
    f = v.frequency(f)
    r_leak = v.positive("r_leak", r_leak, "ohm")
    read_netlist_checked(netlist_path, subckt, npins=2)
    deck = ac_testbench(netlist_path, subckt, r_leak=r_leak)
    uniq, inverse = np.unique(f.ravel(), return_inverse=True)
    plan = sweep_plan(uniq)
    try:
        z_tb = _run_plan(deck, plan, runner, timeout)
    except _GridMismatch:
        # ngspice rounded a whole-decade log grid the other way: avoid such edges, then go point by point
        try:
            z_tb = _run_plan(deck, sweep_plan(uniq, strict=True), runner, timeout)
        except _GridMismatch:
            z_tb = _run_plan(deck, _point_plan(uniq), runner, timeout)
    with np.errstate(divide="ignore", invalid="ignore"):
        z = 1.0 / (1.0 / z_tb - 1.0 / r_leak)
    if not np.all(np.isfinite(z)):
        raise SpiceError(f"ngspice returned a non-finite impedance for {subckt} (open or singular circuit?)")
    return z[inverse].reshape(f.shape)


__all__ = [
    "SpiceError",
    "RawPlot",
    "read_raw",
    "log_grid",
    "sweep_plan",
    "shared_ngspice",
    "ngspice_executable",
    "run_batch",
    "run_deck",
    "ac_impedance",
    "RUNNERS",
]
