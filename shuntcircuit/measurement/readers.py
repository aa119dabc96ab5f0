"""Readers of a patch's measured admittance: Touchstone one-ports and CSV/TSV exports, each returning one
:class:`MeasuredAdmittance`.

Conventions (docs/measurement.md): admittance ``Y = I / V`` in S, impedance ``Z = 1 / Y`` in ohm, SI units,
time dependence ``exp(j w t)`` (a capacitor has ``Y = j w C``, a positive susceptance). Every file is checked
line by line before anything is converted; a bad file raises ValueError naming the file, the line or field and
what was expected. Points that cannot be used (a NaN or infinite value, a zero frequency, an infinite admittance)
are dropped and counted (:attr:`MeasuredAdmittance.dropped`); anything else that is wrong is an error.
"""

from __future__ import annotations

import functools
import io
import math
import re
import types
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from shuntcircuit import _validation as v

__all__ = [
    "MeasuredAdmittance",
    "read_touchstone",
    "read_csv",
    "read_e4990a",
    "read_4294a",
    "read_mfia",
    "read_mfia_mat",
    "read_bode100",
    "read_measurement",
    "CSV_LAYOUTS",
    "E4990A_COLUMNS",
    "A4294_PARAMETERS",
    "BODE100_MEASUREMENTS",
    "FORMATS",
]


@dataclass(frozen=True, eq=False)
class MeasuredAdmittance:
    """One measured admittance spectrum of a patch.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz: one-dimensional, finite, > 0 and strictly increasing.
    Y : array_like
        Admittance ``I / V`` at each frequency, S (complex, finite, the shape of ``f``).
    sigma : array_like or None
        Standard deviation of ``abs(Y)`` at each frequency, S (finite, >= 0, the shape of ``f``), or None.
    temperature : float or None
        Temperature of the patch during the measurement, degC (> -273.15), or None when unknown.
    source : str
        Where the data came from (the file read).
    metadata : mapping
        What the file said (format, layout, reference impedance, ...); held read-only.
    dropped : int
        Number of invalid points removed when the file was read (NaN or infinite values, zero frequency).

    Notes
    -----
    The arrays are read-only copies; the instance validates itself on construction. Instances compare by
    identity (their fields are arrays).
    """

    f: np.ndarray
    Y: np.ndarray
    sigma: np.ndarray | None = None
    temperature: float | None = None
    source: str = ""
    metadata: Mapping = field(default_factory=dict)
    dropped: int = 0

    def __post_init__(self):
        f = v.frequency(self.f, "f")
        if f.ndim != 1:
            raise ValueError(f"f must be one-dimensional (Hz); got shape {f.shape}")
        if f.size > 1 and not np.all(np.diff(f) > 0):
            i = int(np.argmin(np.diff(f) > 0))
            raise ValueError(f"f must be strictly increasing (Hz); f[{i + 1}] = {f[i + 1]!r} after {f[i]!r}")
        try:
            y = np.asarray(self.Y, dtype=complex)
        except (TypeError, ValueError) as exc:
            raise TypeError(f"Y must be an array of complex admittances (S); got {self.Y!r}") from exc
        if y.shape != f.shape:
            raise ValueError(f"Y must have the shape of f {f.shape}; got {y.shape}")
        if not np.all(np.isfinite(y)):
            raise ValueError(f"Y must be finite (S); got {y[~np.isfinite(y)][0]!r} at f = {f[~np.isfinite(y)][0]!r} Hz")
        sigma = None
        if self.sigma is not None:
            sigma = np.asarray(self.sigma, dtype=float)
            if sigma.shape != f.shape:
                raise ValueError(f"sigma must have the shape of f {f.shape}; got {sigma.shape}")
            if not np.all(np.isfinite(sigma) & (sigma >= 0)):
                raise ValueError(f"sigma must be finite and >= 0 (S); got minimum {np.nanmin(sigma)!r}")
            sigma = v.readonly(sigma)
        temperature = None
        if self.temperature is not None:
            temperature = v.finite("temperature", self.temperature, "degC")
            if not temperature > -273.15:
                raise ValueError(f"temperature must be > -273.15 degC; got {temperature!r}")
        if not isinstance(self.source, str):
            raise TypeError(f"source must be a str; got {self.source!r}")
        if not isinstance(self.metadata, Mapping):
            raise TypeError(f"metadata must be a mapping; got {self.metadata!r}")
        dropped = v.integer_at_least("dropped", self.dropped, 0)
        object.__setattr__(self, "f", v.readonly(f))
        object.__setattr__(self, "Y", v.readonly(y))
        object.__setattr__(self, "sigma", sigma)
        object.__setattr__(self, "temperature", temperature)
        object.__setattr__(self, "metadata", types.MappingProxyType(dict(self.metadata)))
        object.__setattr__(self, "dropped", dropped)

    @property
    def Z(self) -> np.ndarray:
        """Impedance ``1 / Y`` at each frequency, ohm (infinite where ``Y`` is zero)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return 1.0 / self.Y

    @property
    def magnitude(self) -> np.ndarray:
        """``abs(Y)`` at each frequency, S."""
        return np.abs(self.Y)

    @property
    def phase_deg(self) -> np.ndarray:
        """Phase of ``Y`` at each frequency, degrees in (-180, 180] (+90 for a capacitor)."""
        return np.degrees(np.angle(self.Y))

    def band(self, f_lo: float, f_hi: float) -> MeasuredAdmittance:
        """The points with ``f_lo <= f <= f_hi`` (Hz), as a new :class:`MeasuredAdmittance`.

        Parameters
        ----------
        f_lo, f_hi : float
            Band edges, Hz (``0 <= f_lo < f_hi``).

        Returns
        -------
        MeasuredAdmittance
            The subset; ``temperature``, ``source``, ``metadata`` and ``dropped`` are kept.
        """
        lo = v.nonnegative("f_lo", f_lo, "Hz")
        hi = v.positive("f_hi", f_hi, "Hz")
        if not lo < hi:
            raise ValueError(f"need f_lo < f_hi (Hz); got f_lo {lo!r}, f_hi {hi!r}")
        keep = (self.f >= lo) & (self.f <= hi)
        if not np.any(keep):
            raise ValueError(
                f"no measured point in [{lo!r}, {hi!r}] Hz (the data span {self.f[0]!r} to {self.f[-1]!r} Hz)"
            )
        return MeasuredAdmittance(
            f=self.f[keep],
            Y=self.Y[keep],
            sigma=None if self.sigma is None else self.sigma[keep],
            temperature=self.temperature,
            source=self.source,
            metadata=dict(self.metadata),
            dropped=self.dropped,
        )


# --- Touchstone ------------------------------------------------------------------------------------------
_UNITS = {"hz": 1.0, "khz": 1e3, "mhz": 1e6, "ghz": 1e9}
_PARAMS = ("s", "y", "z", "g", "h")
_TS_FORMATS = ("ri", "ma", "db")
_UNIT_NAMES = {"hz": "Hz", "khz": "kHz", "mhz": "MHz", "ghz": "GHz"}
_TS_VALUE_NAMES = {"ri": "real, imaginary", "ma": "magnitude, angle deg", "db": "dB magnitude, angle deg"}


@dataclass
class _TouchstoneScan:
    """What the line-by-line check of a Touchstone file found (nothing converted yet)."""

    unit: str = "ghz"
    parameter: str = "s"
    data_format: str = "ma"
    resistance: float = 50.0
    version: str = "1.0"
    kept: list = field(default_factory=list)  # (line number, text) of the data lines kept
    frequencies: list = field(default_factory=list)  # their frequencies in the file's unit
    dropped: int = 0
    text: str = ""


def _scan_touchstone(name: str, text: str) -> _TouchstoneScan:
    scan = _TouchstoneScan()
    out: list[str] = []
    option_seen = False
    in_data = True  # a version 1 file has no [Network Data] keyword
    nfreq_line = None
    for lineno, raw in enumerate(text.splitlines(), start=1):
        body = raw.split("!", 1)[0].strip()
        if not body:
            out.append(raw)
            continue
        low = body.lower()
        if low.startswith("["):
            key = low.split("]", 1)[0] + "]"
            rest = low.split("]", 1)[1].strip() if "]" in low else ""
            if key == "[version]":
                scan.version = rest
                in_data = False
            elif key == "[number of ports]" and rest != "1":
                raise ValueError(f"{name}, line {lineno}: expected a one-port file ([Number of Ports] 1); got {rest!r}")
            elif key == "[number of frequencies]":
                nfreq_line = len(out)
            elif key == "[network data]":
                in_data = True
            elif key in ("[end]", "[noise data]"):
                in_data = False
            out.append(raw)
            continue
        if low.startswith("#"):
            if option_seen:
                out.append(raw)  # Touchstone ignores every option line after the first
                continue
            option_seen = True
            toks = low[1:].split()
            i = 0
            while i < len(toks):
                t = toks[i]
                if t in _UNITS:
                    scan.unit = t
                elif t in _PARAMS:
                    scan.parameter = t
                elif t in _TS_FORMATS:
                    scan.data_format = t
                elif t == "r" and i + 1 < len(toks):
                    i += 1
                    try:
                        scan.resistance = float(toks[i])
                    except ValueError:
                        raise ValueError(
                            f"{name}, line {lineno}: expected a reference resistance in ohm after R; got {toks[i]!r}"
                        ) from None
                    if not (math.isfinite(scan.resistance) and scan.resistance > 0):
                        raise ValueError(
                            f"{name}, line {lineno}: expected a reference resistance > 0 ohm after R; "
                            f"got {scan.resistance!r}"
                        )
                else:
                    raise ValueError(
                        f"{name}, line {lineno}: expected an option line '# <Hz|kHz|MHz|GHz> <S|Y|Z> <RI|MA|DB> "
                        f"R <ohm>'; got {t!r} in {body!r}"
                    )
                i += 1
            out.append(raw)
            continue
        if not in_data:
            out.append(raw)
            continue
        what = f"3 numbers (frequency in {_UNIT_NAMES[scan.unit]}, {_TS_VALUE_NAMES[scan.data_format]}) for a one-port"
        toks = body.split()
        if len(toks) != 3:
            raise ValueError(f"{name}, line {lineno}: expected {what}; got {len(toks)} fields in {body!r}")
        try:
            nums = [float(t) for t in toks]
        except ValueError:
            bad = next(t for t in toks if not _is_float(t))
            raise ValueError(f"{name}, line {lineno}: expected {what}; got {bad!r}") from None
        if not all(math.isfinite(x) for x in nums) or nums[0] == 0:
            scan.dropped += 1
            continue
        if nums[0] < 0:
            raise ValueError(f"{name}, line {lineno}: expected a frequency > 0; got {toks[0]!r}")
        if scan.frequencies and not nums[0] > scan.frequencies[-1]:
            prev = scan.kept[-1][0]
            raise ValueError(
                f"{name}, line {lineno}: expected frequencies strictly increasing; got {toks[0]} after "
                f"{scan.frequencies[-1]!r} on line {prev}"
            )
        scan.frequencies.append(nums[0])
        scan.kept.append((lineno, body))
        out.append(raw)
    if not scan.kept:
        raise ValueError(f"{name}: expected at least one valid data line; found none ({scan.dropped} invalid dropped)")
    if scan.parameter not in ("s", "y", "z"):
        raise ValueError(f"{name}: expected S, Y or Z parameters of a one-port; got {scan.parameter.upper()}")
    if nfreq_line is not None and scan.dropped:
        out[nfreq_line] = f"[Number of Frequencies] {len(scan.kept)}"
    scan.text = "\n".join(out) + "\n"
    return scan


def _is_float(t: str) -> bool:
    try:
        float(t)
    except ValueError:
        return False
    return True


@functools.cache
def _skrf_v1_y_factor() -> float:
    """How scikit-rf reads the normalised Y of a version 1 file, found once by reading a known one.

    Touchstone 1.x stores Y normalised, ``y = Y R``; scikit-rf 2.3 multiplies it by R instead of dividing (its
    Y is then ``R^2`` times too large). Returns the exponent ``k`` such that the true ``Y = Y_skrf / R^k``: 2 for
    that behaviour, 0 if scikit-rf reads the file as the standard says.
    """
    import skrf

    probe = io.StringIO("# Hz Y RI R 50\n1 1 0\n")
    probe.name = "probe.y1p"
    y = complex(skrf.Network(probe).y[0, 0, 0])
    if math.isclose(y.real, 1 / 50, rel_tol=1e-12):
        return 0.0
    if math.isclose(y.real, 50.0, rel_tol=1e-12):
        return 2.0
    raise RuntimeError(f"scikit-rf read the normalised Y = 1 with R = 50 ohm as {y!r} S; expected 0.02 or 50")


def read_touchstone(path, *, temperature: float | None = None) -> MeasuredAdmittance:
    """Read a one-port Touchstone file (``.s1p``, ``.z1p``, ``.y1p``; version 1 or 2) as an admittance.

    Parameters
    ----------
    path : str or path-like
        The file. S, Y or Z parameters; RI, MA or DB; any frequency unit; any reference resistance R, ohm.
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S at the file's frequencies in Hz; ``metadata`` holds the parameter, data format, reference
        resistance (ohm), version and the file's frequency unit.

    Raises
    ------
    ValueError
        The file is not a one-port Touchstone file, or a line is malformed (the message names the file and line).

    Notes
    -----
    The file is checked line by line here, then parsed by scikit-rf (imported here, lazily). For S with
    reference ``z0``: ``Y = (1 - S) / (z0 (1 + S))``; Y and Z of a version 1 file are normalised to R.
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    m = re.fullmatch(r"\.[sSyYzZgGhH](\d+)[pP]", p.suffix)
    if m and int(m.group(1)) != 1:
        raise ValueError(f"{name}: expected a one-port Touchstone file (.s1p, .z1p, .y1p); got {m.group(1)} ports")
    text = p.read_text(encoding="utf-8-sig", errors="replace")
    scan = _scan_touchstone(name, text)

    import skrf

    buf = io.StringIO(scan.text)
    # scikit-rf takes the port count of a version 1 file from the extension: the check above found one port
    buf.name = str(p.with_suffix(".s1p")) if scan.version.startswith("1") else str(p.with_suffix(".ts"))
    try:
        network = skrf.Network(buf)
    except Exception as exc:  # scikit-rf's own message, with the file named
        raise ValueError(f"{name}: scikit-rf could not read it as a one-port Touchstone file: {exc}") from exc
    if network.nports != 1:
        raise ValueError(f"{name}: expected a one-port Touchstone file; scikit-rf found {network.nports} ports")
    f = np.asarray(network.f, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        y = np.asarray(network.y[:, 0, 0], dtype=complex)
    if scan.parameter == "y" and scan.version.startswith("1"):
        y = y / scan.resistance ** _skrf_v1_y_factor()
    good = np.isfinite(y)
    meta = {
        "reader": "touchstone",
        "parameter": scan.parameter.upper(),
        "data_format": scan.data_format.upper(),
        "reference_ohm": scan.resistance,
        "version": scan.version,
        "frequency_unit": _UNIT_NAMES[scan.unit],
    }
    return _result(name, f[good], y[good], None, temperature, meta, scan.dropped + int(np.sum(~good)))


def _result(name, f, y, sigma, temperature, meta, dropped) -> MeasuredAdmittance:
    if f.size == 0:
        raise ValueError(f"{name}: no valid data point ({dropped} invalid dropped)")
    return MeasuredAdmittance(
        f=f, Y=y, sigma=sigma, temperature=temperature, source=name, metadata=meta, dropped=dropped
    )


# --- CSV / TSV -------------------------------------------------------------------------------------------
#: layout name -> the two value roles it needs (besides the frequency ``f``, Hz)
CSV_LAYOUTS = {
    "re_im": ("re_z", "im_z"),  # Re Z, Im Z, ohm
    "mag_phase": ("mag_z", "phase_deg"),  # abs(Z), ohm; phase of Z, degrees
    "g_b": ("g", "b"),  # conductance G, susceptance B, S: Y = G + jB
    "cs_d": ("cs", "d"),  # series capacitance Cs, F; dissipation factor D: Z = (D - j) / (w Cs)
    "cp_d": ("cp", "d"),  # parallel capacitance Cp, F; dissipation factor D: Y = w Cp (D + j)
    "mag_y_phase": ("mag_y", "phase_y_deg"),  # abs(Y), S; phase of Y, degrees
}

# header names recognised for each role, compared lower-cased with spaces collapsed and [] read as ()
_ALIASES = {
    "f": ("f", "freq", "frequency"),  # and with a unit: _F_UNIT
    "re_z": ("re_ohm", "re_z", "re(z)", "re z", "real(z)", "z_re", "r", "r_ohm", "r (ohm)", "rs", "resistance"),
    "im_z": ("im_ohm", "im_z", "im(z)", "im z", "imag(z)", "z_im", "x", "x_ohm", "x (ohm)", "xs", "reactance"),
    "mag_z": ("mag_ohm", "mag_z", "|z|", "|z| (ohm)", "abs(z)", "abs_z", "z_ohm", "z (ohm)", "impedance"),
    "phase_deg": ("phase_deg", "phase", "phase (deg)", "theta", "theta_deg", "theta (deg)", "phase(z)"),
    "g": ("g", "g_s", "g (s)", "re(y)", "re_y", "conductance"),
    "b": ("b", "b_s", "b (s)", "im(y)", "im_y", "susceptance"),
    "cs": ("cs", "cs_f", "cs (f)", "c_s"),
    "cp": ("cp", "cp_f", "cp (f)", "c_p"),
    "d": ("d", "df", "d (1)", "dissipation"),
    "mag_y": ("mag_y", "|y|", "|y| (s)", "abs(y)", "abs_y", "admittance"),
    "phase_y_deg": ("phase_y_deg", "phase(y)", "theta_y", "theta-y (deg)"),
    "sigma": ("sigma", "sigma_s", "sigma (s)", "std_abs_y", "u_abs_y"),
}
_COMMENT = ("#", "!", "%", "//")
# a frequency header with its unit: "f_Hz", "Frequency (kHz)", "freq/MHz", "f [GHz]" (after _norm: [] -> ())
_F_UNIT = re.compile(r"(f|freq|frequency)\s*(?:_|/|\(|)\s*(hz|khz|mhz|ghz)\)?")


def _f_unit(h: str) -> str | None:
    """The frequency unit (lower case) a normalised header name states, "hz" for a bare name, or None."""
    if h in _ALIASES["f"]:
        return "hz"
    m = _F_UNIT.fullmatch(h)
    return m.group(2) if m else None


def _norm(h: str) -> str:
    h = h.strip().strip("'\"").strip().lower().replace("[", "(").replace("]", ")")
    return re.sub(r"\s+", " ", h)


def _sniff_delimiter(line: str) -> str | None:
    for d in ("\t", ";", ","):
        if d in line:
            return d
    return None  # runs of whitespace


def _split(line: str, delim: str | None) -> list[str]:
    toks = line.split(delim) if delim else line.split()
    return [t.strip().strip('"').strip() for t in toks]


def read_csv(
    path, columns: Mapping | None = None, *, delimiter: str | None = None, temperature: float | None = None
) -> MeasuredAdmittance:
    """Read a CSV/TSV export of a patch's impedance or admittance.

    Parameters
    ----------
    path : str or path-like
        The file: optional comment lines (starting with ``#``, ``!``, ``%`` or ``//``), a header line, then one
        row per frequency. The frequency is in Hz unless its header names kHz, MHz or GHz (``f_kHz``,
        ``Frequency (MHz)``, ``freq/GHz``).
    columns : mapping or None
        Role -> column, a header name (matched case-insensitively) or a 0-based index: ``"f"`` (Hz) and one
        layout of :data:`CSV_LAYOUTS`: ``"re_z"``, ``"im_z"`` (ohm); ``"mag_z"`` (ohm), ``"phase_deg"`` (deg);
        ``"g"``, ``"b"`` (S); or ``"cs"`` (F), ``"d"`` (1); optionally ``"sigma"``, the standard deviation of
        abs(Y) (S). None: found from the header's names (``f_Hz, re_ohm, im_ohm`` of ``shuntcircuit ac``,
        ``Frequency (Hz), |Z| (ohm), Phase (deg)``, ``f, G, B``, ``f, Cs, D``, ...).
    delimiter : str or None
        Field separator; None sniffs it from the header (tab, ``;``, ``,``, else runs of whitespace).
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S; ``metadata`` holds the layout and the columns used.

    Raises
    ------
    ValueError
        A missing column, or a row that is not the numbers expected (the message names the file and line).
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    lines = p.read_text(encoding="utf-8-sig", errors="replace").splitlines()
    first = next(
        (i for i, ln in enumerate(lines) if ln.strip() and not ln.strip().startswith(_COMMENT)),
        None,
    )
    if first is None:
        raise ValueError(f"{name}: expected a header line and data rows; found no data")
    delim = delimiter if delimiter is not None else _sniff_delimiter(lines[first])
    head = _split(lines[first], delim)
    has_header = not all(_is_float(t) for t in head if t)
    if has_header and delim is None:
        # whitespace-separated: a header name may hold single spaces ("Frequency (Hz)") if the columns are
        # separated by two or more; take that split when it matches the first data row's field count
        data = next((ln for ln in lines[first + 1 :] if ln.strip() and not ln.strip().startswith(_COMMENT)), "")
        wide = [t.strip('"') for t in re.split(r"\s{2,}|\t", lines[first].strip())]
        if len(head) != len(data.split()) and len(wide) == len(data.split()):
            head = wide
    header = [_norm(h) for h in head] if has_header else []
    idx, layout = _resolve_columns(name, first + 1, header, len(head), columns)
    roles = ["f", *CSV_LAYOUTS[layout]] + (["sigma"] if "sigma" in idx else [])
    labels = [head[idx[r]] if has_header else f"column {idx[r]}" for r in roles]
    unit = (_f_unit(header[idx["f"]]) or "hz") if has_header else "hz"
    start = first + (2 if has_header else 1)
    return _read_table(name, lines, start, len(lines), delim, idx, layout, labels, unit, temperature, {"reader": "csv"})


def _read_table(name, lines, start, stop, delim, idx, layout, labels, unit, temperature, meta) -> MeasuredAdmittance:
    """The rows on lines ``start`` to ``stop`` (1-based, inclusive) of ``lines``, checked and converted to Y.

    ``idx`` maps each role to its column, ``labels`` names the columns of ``f``, the layout's two roles and
    ``sigma`` (if given) in that order; the frequency is in ``unit`` (a key of ``_UNITS``).
    """
    roles = ["f", *CSV_LAYOUTS[layout]] + (["sigma"] if "sigma" in idx else [])
    what = f"{len(roles)} numbers ({', '.join(labels)})"
    need = max(idx.values()) + 1
    rows: list[list[float]] = []
    wheres: list[str] = []
    for lineno in range(start, stop + 1):
        s = lines[lineno - 1].strip()
        if not s or s.startswith(_COMMENT):
            continue
        toks = _split(s, delim)
        if len(toks) < need:
            raise ValueError(f"{name}, line {lineno}: expected {what}; got {len(toks)} fields in {s!r}")
        vals = []
        for r, lab in zip(roles, labels, strict=True):
            t = toks[idx[r]]
            try:
                vals.append(float(t))
            except ValueError:
                raise ValueError(f"{name}, line {lineno}: expected {what}; got {t!r} for {lab}") from None
        rows.append(vals)
        wheres.append(f"line {lineno}")
    meta = {**meta, "columns": dict(zip(roles, labels, strict=True)), "frequency_unit": _UNIT_NAMES[unit]}
    return _rows_result(name, rows, wheres, layout, labels, _UNITS[unit], "sigma" in idx, temperature, meta)


def _rows_result(name, rows, wheres, layout, labels, f_scale, has_sigma, temperature, meta) -> MeasuredAdmittance:
    """Rows ``[f, p1, p2(, sigma)]`` of ``layout`` (found at ``wheres``, e.g. "line 7"), checked and converted.

    Rows with a NaN or infinite value or a zero frequency are dropped and counted; a negative frequency,
    frequencies not strictly increasing, a negative abs(Z) or sigma are errors naming the place and column.
    """
    kept: list[list[float]] = []
    kept_at: list[str] = []
    dropped = 0
    for vals, where in zip(rows, wheres, strict=True):
        if not all(math.isfinite(x) for x in vals) or vals[0] == 0:
            dropped += 1
            continue
        if vals[0] < 0:
            raise ValueError(f"{name}, {where}: expected a frequency > 0 Hz ({labels[0]}); got {vals[0]!r}")
        if kept and not vals[0] > kept[-1][0]:
            raise ValueError(
                f"{name}, {where}: expected frequencies strictly increasing ({labels[0]}); got {vals[0]!r} "
                f"after {kept[-1][0]!r} on {kept_at[-1]}"
            )
        if layout in ("mag_phase", "mag_y_phase") and vals[1] < 0:
            what = "abs(Z) >= 0 ohm" if layout == "mag_phase" else "abs(Y) >= 0 S"
            raise ValueError(f"{name}, {where}: expected {what} ({labels[1]}); got {vals[1]!r}")
        if has_sigma and vals[3] < 0:
            raise ValueError(f"{name}, {where}: expected sigma >= 0 S ({labels[3]}); got {vals[3]!r}")
        kept.append(vals)
        kept_at.append(where)
    if not kept:
        raise ValueError(f"{name}: expected at least one valid data row; found none ({dropped} invalid dropped)")
    a = np.array(kept, dtype=float)
    f = a[:, 0] * f_scale
    y = _admittance(layout, f, a[:, 1], a[:, 2])
    good = np.isfinite(y)
    sigma = a[good, 3] if has_sigma else None
    meta = {**meta, "layout": layout}
    return _result(name, f[good], y[good], sigma, temperature, meta, dropped + int(np.sum(~good)))


def _admittance(layout, f, p1, p2) -> np.ndarray:
    """Y (S) from the two values of ``layout`` (a key of :data:`CSV_LAYOUTS`) at frequencies ``f`` (Hz)."""
    w = 2 * np.pi * f
    with np.errstate(divide="ignore", invalid="ignore"):
        if layout == "re_im":
            return 1.0 / (p1 + 1j * p2)
        if layout == "mag_phase":
            return 1.0 / (p1 * np.exp(1j * np.radians(p2)))
        if layout == "mag_y_phase":
            return p1 * np.exp(1j * np.radians(p2))
        if layout == "g_b":
            return p1 + 1j * p2
        if layout == "cp_d":  # parallel model Y = Gp + j w Cp, D = Gp / (w Cp)  =>  Y = w Cp (D + j)
            return w * p1 * (p2 + 1j)
        # cs_d: Z = Rs + 1/(j w Cs), D = w Cs Rs  =>  Y = w Cs (D + j) / (1 + D^2)
        return w * p1 * (p2 + 1j) / (1.0 + p2 * p2)


def _resolve_columns(name, lineno, header, nfields, columns) -> tuple[dict[str, int], str]:
    """Role -> column index, and the layout, from ``columns`` or the header's names."""
    where = f"{name}, line {lineno}"
    if columns is None:
        if not header:
            raise ValueError(f"{where}: expected a header line naming the columns; got numbers (pass columns=)")
        found = {}
        for role, names in _ALIASES.items():
            hits = [i for i, h in enumerate(header) if (_f_unit(h) is not None if role == "f" else h in names)]
            if hits:
                found[role] = hits[0]
        layout = next((lay for lay, rs in CSV_LAYOUTS.items() if all(r in found for r in rs)), None)
        if "f" not in found or layout is None:
            known = "; ".join(f"f with {' and '.join(rs)}" for rs in CSV_LAYOUTS.values())
            raise ValueError(
                f"{where}: expected a header with a frequency column and one of ({known}); got {header!r} "
                "(name the columns with columns=)"
            )
        idx = {"f": found["f"], **{r: found[r] for r in CSV_LAYOUTS[layout]}}
        if "sigma" in found:
            idx["sigma"] = found["sigma"]
        return idx, layout
    if not isinstance(columns, Mapping):
        raise TypeError(f"columns must be a mapping of role -> column name or index; got {columns!r}")
    unknown = sorted(set(columns) - set(_ALIASES))
    if unknown:
        raise ValueError(f"columns: unknown role(s) {unknown}; expected 'f', 'sigma' and one of {CSV_LAYOUTS}")
    layouts = [lay for lay, rs in CSV_LAYOUTS.items() if any(r in columns for r in rs)]
    if "f" not in columns or len(layouts) != 1 or not all(r in columns for r in CSV_LAYOUTS[layouts[0]]):
        raise ValueError(
            f"columns must give 'f' and the two roles of exactly one layout of {CSV_LAYOUTS}; got {dict(columns)!r}"
        )
    idx = {}
    for role, col in columns.items():
        if isinstance(col, bool) or not isinstance(col, str | int):
            raise TypeError(f"columns[{role!r}] must be a header name or a 0-based index; got {col!r}")
        if isinstance(col, int):
            if not 0 <= col < nfields:
                raise ValueError(f"{where}: columns[{role!r}] = {col} is not a column (the file has {nfields})")
            idx[role] = col
        else:
            if not header:
                raise ValueError(f"{where}: expected a header line for columns[{role!r}] = {col!r}; got numbers")
            if _norm(col) not in header:
                raise ValueError(f"{where}: expected a column named {col!r} for {role!r}; the header has {header!r}")
            idx[role] = header.index(_norm(col))
    return idx, layouts[0]


# --- Keysight E4990A trace data ----------------------------------------------------------------------------
# The E4990A's "Save Trace Data" CSV (Keysight's E4990A help, "Saving Trace Data to a File"): '!' lines (maker,
# model, serial number, firmware; the date), then one block per channel, "BEGIN CH<n>_DATA" ... "END", holding
# an optional "Title label, ..." line, an optional "DCV(V), v, DCI(A), i" line, the header
# "Frequency(Hz), <parameter>(<unit>)-data, ..., <parameter>(<unit>)-mem" and one row per frequency.
#: E4990A column name (lower case, without the -data/-mem suffix) -> role of :data:`CSV_LAYOUTS`
E4990A_COLUMNS = {
    "|z|(ohm)": "mag_z",
    "theta-z(deg)": "phase_deg",
    "z-real(ohm)": "re_z",
    "z-imag(ohm)": "im_z",
    "y-real(s)": "g",
    "y-imag(s)": "b",
}
_BEGIN = re.compile(r"begin\s+ch(\d+)_data", re.IGNORECASE)


def read_e4990a(path, *, channel: int = 1, trace: str = "data", temperature: float | None = None) -> MeasuredAdmittance:
    """Read one channel of a Keysight E4990A trace-data CSV (Save/Recall > Save Trace Data).

    Parameters
    ----------
    path : str or path-like
        The file, as the analyser writes it: ``!`` lines, then ``BEGIN CH<n>_DATA`` ... ``END`` blocks.
    channel : int
        The channel ``n`` of the block to read (default 1).
    trace : {"data", "mem"}
        The data trace or the memory trace (the columns ending ``-data`` or ``-mem``).
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S from the block's first pair of (``|Z|(Ohm)``, ``theta-z(deg)``), (``Z-Real(Ohm)``,
        ``Z-Imag(Ohm)``) or (``Y-Real(S)``, ``Y-Imag(S)``) columns of that trace; ``metadata`` holds the
        instrument line, the date, the channel, the trace, the title label and the DC bias monitors (V, A).

    Raises
    ------
    ValueError
        No such channel, no usable column pair, or a malformed row (the message names the file and line).
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    if trace not in ("data", "mem"):
        raise ValueError(f"trace must be 'data' or 'mem'; got {trace!r}")
    ch = v.integer_at_least("channel", channel, 1)
    lines = p.read_text(encoding="utf-8-sig", errors="replace").splitlines()
    meta: dict = {"reader": "e4990a", "channel": ch, "trace": trace}
    blocks: dict[int, list[int]] = {}
    current = None
    for lineno, raw in enumerate(lines, start=1):
        s = raw.strip()
        if s.startswith("!"):
            body = s[1:].strip()
            if body.lower().startswith("date:"):
                meta["date"] = body[5:].strip()
            elif "instrument" not in meta and body:
                meta["instrument"] = body
            continue
        m = _BEGIN.fullmatch(s)
        if m:
            current = int(m.group(1))
            blocks[current] = [lineno, 0]
        elif s.lower() == "end" and current is not None:
            blocks[current][1] = lineno
            current = None
    if not blocks:
        raise ValueError(f"{name}: expected an E4990A trace-data file (a 'BEGIN CH<n>_DATA' line); found none")
    if ch not in blocks:
        raise ValueError(f"{name}: expected a block 'BEGIN CH{ch}_DATA'; the file has channels {sorted(blocks)}")
    begin, end = blocks[ch]
    if not end:
        raise ValueError(f"{name}, line {begin}: expected 'END' after 'BEGIN CH{ch}_DATA'; the file ended first")
    header_line = None
    for lineno in range(begin + 1, end):
        toks = _split(lines[lineno - 1], ",")
        key = _norm(toks[0])
        if key.startswith("frequency("):
            header_line = lineno
            break
        if key == "title label":
            meta["title"] = ",".join(toks[1:]).strip()
        elif key == "dcv(v)" and len(toks) >= 4 and _is_float(toks[1]) and _is_float(toks[3]):
            meta["dc_bias_V"], meta["dc_bias_A"] = float(toks[1]), float(toks[3])
    if header_line is None:
        raise ValueError(f"{name}, lines {begin}-{end}: expected a header 'Frequency(Hz), ...' in CH{ch}_DATA")
    head = _split(lines[header_line - 1], ",")
    found: dict[str, int] = {}
    for i, h in enumerate(head[1:], start=1):
        col = _norm(h)
        if col.endswith(f"-{trace}") and E4990A_COLUMNS.get(col[: -len(trace) - 1]) not in (None, *found):
            found[E4990A_COLUMNS[col[: -len(trace) - 1]]] = i
    layout = next((lay for lay, rs in CSV_LAYOUTS.items() if all(r in found for r in rs)), None)
    unit = _f_unit(_norm(head[0]))
    if layout is None or unit is None:
        raise ValueError(
            f"{name}, line {header_line}: expected 'Frequency(Hz)' and a pair of {sorted(E4990A_COLUMNS)} columns "
            f"ending '-{trace}'; got {head!r}"
        )
    idx = {"f": 0, **{r: found[r] for r in CSV_LAYOUTS[layout]}}
    labels = [head[idx[r]] for r in ("f", *CSV_LAYOUTS[layout])]
    return _read_table(name, lines, header_line + 1, end - 1, ",", idx, layout, labels, unit, temperature, meta)


# --- HP/Agilent 4294A ASCII data file ----------------------------------------------------------------------
# The 4294A's "save data" in ASCII (SAVDASC; a .TXT file), in the layout of the 4294A Operation Manual, chapter
# "Analysis and Processing of Result", "Save and Recall the Agilent 4294A Internal Data" (the example table of an
# ASCII data file): a first line "4294A REV<n>", quoted "KEY: value" lines (DATE, MEASURE PARAMETER, ADAPTER,
# SWEEP TYPE, NUMBER of POINTS, OSC LEVEL, DC BIAS, BW, Cal Point, ...), optionally a compensation block, then
# for each trace a quoted "TRACE: A" / "TRACE: B" line, a quoted "FORMAT: ..." line, the quoted column names
# "Frequency" "Data Real" "Data Imag" "Data Trace Real" "Data Trace Imag" (and "Memory ..." columns when saved)
# and one tab-separated row per frequency. "Data Real/Imag" always hold R and X (the impedance before the
# parameter conversion); "Data Trace Real" holds the displayed parameter (trace A the first of the pair, trace B
# the second; "Data Trace Imag" is 0 for a scalar parameter).
#: 4294A parameter pair (lower case) -> layout of :data:`CSV_LAYOUTS` for the displayed traces A and B
A4294_PARAMETERS = {
    "|z|-theta": "mag_phase",
    "r-x": "re_im",
    "|y|-theta": "mag_y_phase",
    "g-b": "g_b",
    "cs-d": "cs_d",
    "cp-d": "cp_d",
}
# the file's MEASURE PARAMETER text (lower case) -> parameter pair, where the manual shows it
_A4294_MEASURE = {"impedance mag phase (deg)": "|z|-theta"}
_QUOTED = re.compile(r'"([^"]*)"')


def read_4294a(
    path, *, parameter: str | None = None, use: str = "data", temperature: float | None = None
) -> MeasuredAdmittance:
    """Read an HP/Agilent 4294A ASCII data file (Save Data, ASCII format; a ``.TXT`` file).

    Parameters
    ----------
    path : str or path-like
        The file, as the analyser writes it: ``4294A REV...``, quoted ``"KEY: value"`` lines, then per trace
        ``"TRACE: A"``, ``"FORMAT: ..."``, the quoted column names and tab-separated rows.
    parameter : str or None
        The measurement parameter pair of traces A and B, one of :data:`A4294_PARAMETERS` (``"|Z|-theta"``,
        ``"R-X"``, ``"|Y|-theta"``, ``"G-B"``, ``"Cs-D"``, ``"Cp-D"``; phase in degrees). Needed only with
        ``use="trace"`` when the file's ``MEASURE PARAMETER`` line is not one the reader knows.
    use : {"data", "trace"}
        ``"data"``: the data array of trace A (``Data Real``, ``Data Imag``: R and X, ohm), whatever the
        parameter displayed; ``"trace"``: the displayed parameter pair, ``Data Trace Real`` of traces A and B.
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S; ``metadata`` holds the instrument line, the file's ``KEY: value`` lines (lower-case keys),
        the traces' formats, what was used and the layout.

    Raises
    ------
    ValueError
        No ``"TRACE: A"`` block, a missing column, an unknown parameter, traces A and B on different
        frequencies, or a malformed row (the message names the file and line).
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    if use not in ("data", "trace"):
        raise ValueError(f"use must be 'data' or 'trace'; got {use!r}")
    lines = p.read_text(encoding="utf-8-sig", errors="replace").splitlines()
    meta: dict = {"reader": "4294a", "use": use}
    header: dict[str, str] = {}
    # trace name -> {"columns": [...], "header_line": n, "rows": [(lineno, tokens)], "format": str}
    traces: dict[str, dict] = {}
    current: dict | None = None
    for lineno, raw in enumerate(lines, start=1):
        s = raw.strip()
        if not s:
            continue
        if lineno == 1 and not s.startswith('"'):
            meta["instrument"] = s
            continue
        if s.startswith('"'):
            quoted = _QUOTED.findall(s)
            if len(quoted) == 1 and ":" in quoted[0]:
                key, _, val = quoted[0].partition(":")
                key, val = key.strip().lower(), val.strip()
                if key == "trace":
                    current = {"columns": [], "header_line": 0, "rows": [], "format": "", "line": lineno}
                    traces[val.upper()] = current
                elif key == "format" and current is not None:
                    current["format"] = val
                elif current is None:
                    header[key] = val
                continue
            if current is None:  # a compensation block's column names: its rows are not the measurement
                current = {"columns": [], "header_line": 0, "rows": [], "format": "", "line": lineno}
                traces.setdefault("_compensation", current)
            current["columns"] = [_norm(q) for q in quoted]
            current["header_line"] = lineno
            continue
        if current is None or not current["columns"]:
            raise ValueError(f'{name}, line {lineno}: expected a quoted "KEY: value" line or column names; got {s!r}')
        current["rows"].append((lineno, s.split()))
    meta.update({f"header_{k}": v for k, v in header.items()})
    if "A" not in traces:
        raise ValueError(f"{name}: expected a 4294A ASCII data file (a '\"TRACE: A\"' line); found none")

    def column(tr: str, col: str) -> int:
        t = traces[tr]
        if col not in t["columns"]:
            where = f"line {t['header_line']}" if t["header_line"] else f"line {t['line']}"
            raise ValueError(
                f'{name}, {where}: expected a column "{col.title()}" in TRACE {tr}; the column names are '
                f"{t['columns']!r}"
            )
        return t["columns"].index(col)

    def values(tr: str, cols: list[int], labels: list[str]) -> tuple[list[list[float]], list[str]]:
        t = traces[tr]
        what = f"{len(t['columns'])} numbers ({', '.join(t['columns'])}) in TRACE {tr}"
        out, wheres = [], []
        for lineno, toks in t["rows"]:
            if len(toks) != len(t["columns"]):
                raise ValueError(f"{name}, line {lineno}: expected {what}; got {len(toks)} fields")
            row = []
            for c, lab in zip(cols, labels, strict=True):
                try:
                    row.append(float(toks[c]))
                except ValueError:
                    raise ValueError(f"{name}, line {lineno}: expected {what}; got {toks[c]!r} for {lab}") from None
            out.append(row)
            wheres.append(f"line {lineno}")
        return out, wheres

    meta["format_A"] = traces["A"]["format"]
    if use == "data":
        labels = ["Frequency", "Data Real", "Data Imag"]
        cols = [column("A", c.lower()) for c in labels]
        rows, wheres = values("A", cols, labels)
        meta["columns"] = {"f": "Frequency", "re_z": "TRACE A Data Real", "im_z": "TRACE A Data Imag"}
        return _rows_result(name, rows, wheres, "re_im", labels, 1.0, False, temperature, meta)
    measure = header.get("measure parameter", "")
    pair = parameter.lower() if isinstance(parameter, str) else _A4294_MEASURE.get(measure.lower())
    if pair not in A4294_PARAMETERS:
        got = f"parameter={parameter!r}" if parameter is not None else f"MEASURE PARAMETER {measure!r}"
        raise ValueError(
            f"{name}: expected the parameter pair of traces A and B, one of {sorted(A4294_PARAMETERS)}; got {got} "
            "(pass parameter=, or use='data')"
        )
    if "B" not in traces:
        raise ValueError(f"{name}: expected a '\"TRACE: B\"' block for the second parameter of {pair!r}")
    meta["format_B"] = traces["B"]["format"]
    rows_a, wheres = values("A", [column("A", "frequency"), column("A", "data trace real")], ["Frequency", "A"])
    rows_b, wheres_b = values("B", [column("B", "frequency"), column("B", "data trace real")], ["Frequency", "B"])
    if len(rows_a) != len(rows_b):
        raise ValueError(f"{name}: expected as many rows in TRACE B as in TRACE A ({len(rows_a)}); got {len(rows_b)}")
    for ra, rb, wb in zip(rows_a, rows_b, wheres_b, strict=True):
        if not (ra[0] == rb[0] or (math.isnan(ra[0]) and math.isnan(rb[0]))):
            raise ValueError(f"{name}, {wb}: expected the frequency of TRACE A, {ra[0]!r}; got {rb[0]!r}")
    layout = A4294_PARAMETERS[pair]
    rows = [[ra[0], ra[1], rb[1]] for ra, rb in zip(rows_a, rows_b, strict=True)]
    labels = [
        "Frequency",
        f"TRACE A Data Trace Real ({pair.split('-')[0]})",
        f"TRACE B Data Trace Real ({pair.split('-')[1]})",
    ]
    meta["parameter"] = pair
    meta["columns"] = dict(zip(["f", *CSV_LAYOUTS[layout]], labels, strict=True))
    return _rows_result(name, rows, wheres, layout, labels, 1.0, False, temperature, meta)


# --- Zurich Instruments MFIA (LabOne) CSV ------------------------------------------------------------------
# The LabOne user interface's CSV export of the impedance sweeper (``dev<n>_imps_<k>_sample_<m>.csv``): fields
# separated by ';' (',' accepted), the field names in the first line and one row per sweep point (Zurich
# Instruments' zhinst-utils, ``load_labone_csv``), with a ``chunk`` column numbering the sweeps; or the older
# layout with one line per field and sweep, ``chunk;timestamp;size;fieldname;v1;v2;...``. The impedance fields
# are ``frequency`` (Hz; ``grid`` when the frequency is not saved), ``realz``, ``imagz`` (ohm) or ``absz`` (ohm),
# ``phasez`` (rad), and where the sweeper averaged, their standard deviations ``realzstddev``, ``imagzstddev``,
# ``abszstddev``.
_MFIA_PAIRS = (("realz", "imagz", "re_im"), ("absz", "phasez", "mag_phase"))


def read_mfia(path, *, chunk: int | None = None, temperature: float | None = None) -> MeasuredAdmittance:
    """Read a Zurich Instruments MFIA impedance sweep saved by LabOne as CSV.

    Parameters
    ----------
    path : str or path-like
        The file: ``;``-separated, the field names in the first line and one row per point (the LabOne CSV), or
        one line per field, ``chunk;timestamp;size;fieldname;values...`` (the older layout).
    chunk : int or None
        The sweep (``chunk`` number) to read; None: the last one in the file (a file with one sweep: that one).
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S from ``realz``, ``imagz`` (or ``absz``, ``phasez`` in rad) at ``frequency`` (Hz); ``sigma``,
        the standard deviation of abs(Y), from ``abszstddev`` (or ``realzstddev`` and ``imagzstddev``) to first
        order, ``sigma = sigma_absZ / abs(Z)^2`` with ``sigma_absZ = sqrt((R sigma_R)^2 + (X sigma_X)^2) / abs(Z)``;
        ``metadata`` holds the chunk, the chunks in the file and the fields used.

    Raises
    ------
    ValueError
        No frequency or impedance field, no such chunk, or a value that is not a number (the message names the
        file, the line and the field).
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    lines = p.read_text(encoding="utf-8-sig", errors="replace").splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise ValueError(f"{name}: expected a LabOne CSV header line (field names separated by ';'); found no data")
    delim = ";" if ";" in lines[first] else ","
    head = [_norm(t) for t in _split(lines[first], delim)]
    # chunk -> field -> [(where, text)]
    chunks: dict[int, dict[str, list[tuple[str, str]]]] = {}

    def chunk_of(tok: str, lineno: int) -> int:
        try:
            return int(float(tok))
        except ValueError:
            raise ValueError(f"{name}, line {lineno}: expected a chunk number in field 'chunk'; got {tok!r}") from None

    if "fieldname" in head:  # one line per field and chunk
        if "chunk" not in head:
            raise ValueError(f"{name}, line {first + 1}: expected a field 'chunk' before 'fieldname'; got {head!r}")
        ci, fi = head.index("chunk"), head.index("fieldname")
        for lineno in range(first + 2, len(lines) + 1):
            toks = _split(lines[lineno - 1], delim)
            if not any(toks):
                continue
            if len(toks) <= fi:
                raise ValueError(f"{name}, line {lineno}: expected chunk;timestamp;size;fieldname;values; got {toks!r}")
            fields = chunks.setdefault(chunk_of(toks[ci], lineno), {})
            fields[_norm(toks[fi])] = [(f"line {lineno}, point {k + 1}", t) for k, t in enumerate(toks[fi + 1 :])]
    else:  # one row per point
        ci = head.index("chunk") if "chunk" in head else None
        for lineno in range(first + 2, len(lines) + 1):
            toks = _split(lines[lineno - 1], delim)
            if not any(toks):
                continue
            if len(toks) != len(head):
                raise ValueError(
                    f"{name}, line {lineno}: expected {len(head)} fields ({delim.join(head)}); got {len(toks)}"
                )
            fields = chunks.setdefault(0 if ci is None else chunk_of(toks[ci], lineno), {})
            for h, t in zip(head, toks, strict=True):
                fields.setdefault(h, []).append((f"line {lineno}", t))
    if not chunks:
        raise ValueError(f"{name}: expected at least one sweep point after the header; found none")
    return _mfia_result(name, chunks, chunk, temperature, {"reader": "mfia"})


def _mfia_result(name, chunks, chunk, temperature, meta) -> MeasuredAdmittance:
    """The admittance of one sweep of ``chunks`` (chunk -> field -> [(where, value)]), as :func:`read_mfia` says."""
    ch = max(chunks) if chunk is None else v.integer_at_least("chunk", chunk, 0)
    if ch not in chunks:
        raise ValueError(f"{name}: expected a sweep with chunk {ch}; the file has chunks {sorted(chunks)}")
    fields = chunks[ch]
    fname = "frequency" if "frequency" in fields else "grid" if "grid" in fields else None
    pair = next((pr for pr in _MFIA_PAIRS if pr[0] in fields and pr[1] in fields), None)
    if fname is None or pair is None:
        raise ValueError(
            f"{name}: expected the fields 'frequency' (or 'grid') and 'realz', 'imagz' (or 'absz', 'phasez') in "
            f"chunk {ch}; got {sorted(fields)!r}"
        )
    a, b, layout = pair
    sig = ["abszstddev"] if "abszstddev" in fields else [a + "stddev", b + "stddev"] if layout == "re_im" else []
    sig = [s for s in sig if s in fields]
    if len(sig) == 2 or (sig and sig[0] == "abszstddev"):
        use = [fname, a, b, *sig]
    else:
        sig, use = [], [fname, a, b]
    n = len(fields[fname])
    for fld in use:
        if len(fields[fld]) != n:
            raise ValueError(
                f"{name}: expected {n} values of '{fld}' in chunk {ch} (as of '{fname}'); got {len(fields[fld])}"
            )
    cols = []
    for fld in use:
        col = []
        for where, t in fields[fld]:
            try:
                col.append(float(t))
            except (TypeError, ValueError):
                raise ValueError(f"{name}, {where}: expected a number in field '{fld}'; got {t!r}") from None
        cols.append(np.array(col))
    f, p1, p2 = cols[0], cols[1], cols[2]
    meta = {**meta, "chunk": ch, "chunks": sorted(chunks), "fields": use}
    sigma = None
    if sig:
        r, x = (p1, p2) if layout == "re_im" else (p1 * np.cos(p2), p1 * np.sin(p2))
        mag = np.hypot(r, x)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_abs = cols[3] if sig[0] == "abszstddev" else np.hypot(r * cols[3], x * cols[4]) / mag
            sigma = s_abs / mag**2
        usable = np.isfinite(f) & np.isfinite(p1) & np.isfinite(p2) & (f != 0)
        if not np.all(np.isfinite(sigma[usable]) & (sigma[usable] >= 0)):
            meta["sigma_note"] = f"standard deviations {sig} not used: not finite and >= 0 at every point"
            sigma = None
    if layout == "mag_phase":
        p2 = np.degrees(p2)  # LabOne's phase is in rad
    rows = np.column_stack([f, p1, p2] + ([] if sigma is None else [sigma])).tolist()
    wheres = [w for w, _ in fields[fname]]
    labels = [fname, a, b] + ([] if sigma is None else ["sigma from " + ", ".join(sig)])
    meta["columns"] = dict(
        zip(["f", *CSV_LAYOUTS[layout]] + (["sigma"] if sigma is not None else []), labels, strict=True)
    )
    return _rows_result(name, rows, wheres, layout, labels, 1.0, sigma is not None, temperature, meta)


def read_mfia_mat(path, *, chunk: int | None = None, temperature: float | None = None) -> MeasuredAdmittance:
    """Read a Zurich Instruments MFIA impedance sweep saved by LabOne as a MATLAB ``.mat`` file.

    Parameters
    ----------
    path : str or path-like
        The file: MATLAB structs nested as the instrument's node tree (``dev<n>.imps.sample``, Zurich
        Instruments' zhinst-utils ``load_labone_mat``), read with ``scipy.io.loadmat`` (imported here).
    chunk : int or None
        Which sweep, counted from 0 in the order the file holds them (a struct with the impedance fields is one
        sweep); None: the last.
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        As :func:`read_mfia`; ``metadata["paths"]`` gives where in the file each sweep was found.
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    import scipy.io

    try:
        data = scipy.io.loadmat(str(p))
    except Exception as exc:  # scipy's own message, with the file named
        raise ValueError(f"{name}: expected a MATLAB .mat file; scipy.io.loadmat could not read it: {exc}") from exc
    sweeps: list[tuple[str, dict]] = []

    def walk(obj, where: str) -> None:
        if isinstance(obj, np.ndarray) and obj.dtype.names:
            names = {n.lower(): n for n in obj.dtype.names}
            if ("frequency" in names or "grid" in names) and any(a in names and b in names for a, b, _ in _MFIA_PAIRS):
                for k, item in enumerate(obj.flat):
                    sweeps.append(
                        (
                            f"{where}[{k}]",
                            {low: np.ravel(item[n]).tolist() for low, n in names.items() if _numeric(item[n])},
                        )
                    )
                return
            for k, item in enumerate(obj.flat):
                for n in obj.dtype.names:
                    walk(item[n], f"{where}[{k}].{n}" if obj.size > 1 else f"{where}.{n}")
        elif isinstance(obj, np.ndarray) and obj.dtype == object:
            for k, item in enumerate(obj.flat):
                walk(item, f"{where}{{{k}}}")

    for key, val in data.items():
        if not key.startswith("__"):
            walk(val, key)
    if not sweeps:
        raise ValueError(
            f"{name}: expected a struct with the fields 'frequency' (or 'grid') and 'realz', 'imagz' (or 'absz', "
            "'phasez'), as LabOne saves the impedance sweeper; found none"
        )
    chunks = {
        k: {fld: [(f"{where}.{fld}[{i}]", x) for i, x in enumerate(vals)] for fld, vals in fields.items()}
        for k, (where, fields) in enumerate(sweeps)
    }
    meta = {"reader": "mfia_mat", "paths": [w for w, _ in sweeps]}
    return _mfia_result(name, chunks, chunk, temperature, meta)


def _numeric(a) -> bool:
    return isinstance(a, np.ndarray) and a.dtype.kind in "fiu"


# --- OMICRON Lab Bode 100 (Bode Analyzer Suite) CSV ---------------------------------------------------------
# The Bode Analyzer Suite's CSV export of a sweep. OMICRON Lab publishes no file-format specification that we
# could find; this is the layout of the exports that public code reads and writes (a measured gain/phase export
# kept as a test fixture in a public repository, and readers of impedance exports; docs/measurement.md names
# them): one header line, "Frequency (Hz)" and then per trace the columns the trace exports,
# "Trace <n>: <Measurement>: <Format> (<unit>)", the names sometimes quoted and with trailing blanks, the unit
# left out for a dimensionless format ("Trace 1: Gain: Real "); then one row per frequency. Each trace writes
# its Real and Imaginary parts and the format it displays ("Trace 1: Impedance: Magnitude (Ω)", "Trace 2:
# Impedance: Phase (°)"). Fields are separated by ';' (by ',' or a tab where the export was set so); the
# decimal separator is '.' or, in a locale that uses it, ',' (then the fields are not separated by ',').
_BODE_COLUMN = re.compile(r"trace\s*(\d+)\s*:\s*([^:]+?)\s*:\s*([^:(]+?)\s*(?:\((.*)\))?\s*", re.IGNORECASE)
#: Bode 100 measurement name (lower case) -> "z" or "y"
BODE100_MEASUREMENTS = {"impedance": "z", "admittance": "y"}
_BODE_UNITS = {
    "z": {"": 1.0, "Ω": 1.0, "ohm": 1.0, "Ohm": 1.0, "mΩ": 1e-3, "mOhm": 1e-3, "kΩ": 1e3, "kOhm": 1e3,
          "MΩ": 1e6, "MOhm": 1e6},
    "y": {"": 1.0, "S": 1.0, "mS": 1e-3, "µS": 1e-6, "μS": 1e-6, "uS": 1e-6, "nS": 1e-9, "kS": 1e3},
    "phase": {"°": 1.0, "deg": 1.0, "Deg": 1.0, "rad": 180.0 / math.pi},
}  # fmt: skip
_BODE_FORMATS = {"real": "re", "imaginary": "im", "imag": "im", "magnitude": "mag", "phase": "phase"}


def read_bode100(
    path, *, trace: int | None = None, decimal: str | None = None, temperature: float | None = None
) -> MeasuredAdmittance:
    """Read an OMICRON Lab Bode 100 impedance or admittance sweep exported by the Bode Analyzer Suite as CSV.

    Parameters
    ----------
    path : str or path-like
        The file: a header ``Frequency (Hz);Trace 1: Impedance: Real (Ω);Trace 1: Impedance: Imaginary (Ω);
        ...`` (columns ``Trace <n>: <Measurement>: <Format> (<unit>)``, Measurement ``Impedance`` or
        ``Admittance``, Format ``Real``, ``Imaginary``, ``Magnitude`` or ``Phase``), then one row per
        frequency; fields separated by ``;`` (or ``,`` or a tab).
    trace : int or None
        The trace ``n`` to read; None: the first trace with Real and Imaginary columns of an impedance or
        admittance, else a Magnitude and a Phase column of the same measurement (from one trace or two).
    decimal : {".", ","} or None
        Decimal separator; None: ``,`` if the fields are not separated by ``,`` and a value holds one, else ``.``.
    temperature : float or None
        Temperature of the patch during the measurement, degC, if known.

    Returns
    -------
    MeasuredAdmittance
        ``Y`` in S; ``metadata`` holds the columns used, the trace(s), the separators and the layout. Units:
        Ω (or mΩ, kΩ, MΩ; Ohm), S (mS, µS, nS), phase in ° (deg) or rad; a Real or Imaginary column without a
        unit is read in Ω or S.

    Raises
    ------
    ValueError
        No ``Frequency (Hz)`` column, no impedance or admittance columns (a gain export), a magnitude in dB,
        an unknown unit, or a row that is not the numbers expected (the message names the file, the line and
        the column).
    """
    name = str(path)
    p = Path(path)
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    if decimal not in (None, ".", ","):
        raise ValueError(f"decimal must be '.', ',' or None; got {decimal!r}")
    if trace is not None:
        trace = v.integer_at_least("trace", trace, 1)
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        text = raw.decode("cp1252", errors="replace")  # an export saved in the Windows code page
    lines = text.splitlines()
    first = next((i for i, ln in enumerate(lines) if ln.strip()), None)
    if first is None:
        raise ValueError(f"{name}: expected a Bode Analyzer Suite header 'Frequency (Hz);Trace 1: ...'; found no data")
    header = lines[first]
    delim = ";" if ";" in header else "\t" if "\t" in header else ","
    head = _split(header, delim)
    where_h = f"{name}, line {first + 1}"
    unit = _f_unit(_norm(head[0])) if head else None
    if unit is None:
        raise ValueError(f"{where_h}: expected the first column 'Frequency (Hz)'; got {head[0] if head else ''!r}")
    cols: list[tuple[int, int, str, str, str]] = []  # (index, trace, measurement, format, unit)
    others = []
    for i, h in enumerate(head[1:], start=1):
        m = _BODE_COLUMN.fullmatch(h.strip())
        if not m:
            raise ValueError(f"{where_h}: expected a column 'Trace <n>: <Measurement>: <Format> (<unit>)'; got {h!r}")
        tr, meas, fmt, u = int(m.group(1)), m.group(2).strip().lower(), m.group(3).strip().lower(), m.group(4)
        if meas not in BODE100_MEASUREMENTS or fmt not in _BODE_FORMATS:
            others.append(h.strip())
            continue
        cols.append((i, tr, BODE100_MEASUREMENTS[meas], _BODE_FORMATS[fmt], (u or "").strip()))
    if trace is not None:
        cols = [c for c in cols if c[1] == trace]
    pair = _bode_pair(cols)
    if pair is None:
        what = f"trace {trace}" if trace is not None else "the file"
        raise ValueError(
            f"{where_h}: expected in {what} the Real and Imaginary (or a Magnitude and a Phase) columns of an "
            f"Impedance or Admittance measurement; got {[h.strip() for h in head[1:]]!r}"
            + (" (a gain or other measurement is not an admittance)" if others and not cols else "")
        )
    (i1, t1, q, f1, u1), (i2, t2, _, f2, u2) = pair
    scales = []
    for _, _, qq, fmt, u in pair:
        table = _BODE_UNITS["phase" if fmt == "phase" else qq]
        if fmt == "mag" and u.lower() == "db":
            raise ValueError(
                f"{where_h}: column {head[i1]!r} holds a magnitude in dB; export the impedance's magnitude in Ω "
                "(or its Real and Imaginary parts)"
            )
        if u not in table:
            col = head[i1] if fmt == f1 else head[i2]
            raise ValueError(f"{where_h}: expected a unit of {sorted(table)} in column {col!r}; got {u!r}")
        scales.append(table[u])
    layout = {("z", "re"): "re_im", ("z", "mag"): "mag_phase", ("y", "re"): "g_b", ("y", "mag"): "mag_y_phase"}[(q, f1)]
    labels = [head[0].strip(), head[i1].strip(), head[i2].strip()]
    data = [(n, ln) for n, ln in enumerate(lines[first + 1 :], start=first + 2) if ln.strip()]
    if decimal is None:
        decimal = "," if delim != "," and any("," in ln for _, ln in data) else "."
    rows, wheres = [], []
    for lineno, ln in data:
        toks = _split(ln, delim)
        while len(toks) > len(head) and not toks[-1]:
            toks.pop()  # a trailing separator
        if len(toks) != len(head):
            raise ValueError(
                f"{name}, line {lineno}: expected {len(head)} fields ({delim.join(head)}); got {len(toks)}"
            )
        vals = []
        for idx, lab, sc in zip((0, i1, i2), labels, (1.0, *scales), strict=True):
            t = toks[idx].replace(",", ".") if decimal == "," else toks[idx]
            try:
                vals.append(float(t) * sc)
            except ValueError:
                sep = f"decimal separator {decimal!r}"
                raise ValueError(
                    f"{name}, line {lineno}: expected a number ({sep}) for {lab}; got {toks[idx]!r}"
                ) from None
        rows.append(vals)
        wheres.append(f"line {lineno}")
    meta = {
        "reader": "bode100",
        "traces": sorted({t1, t2}),
        "measurement": "impedance" if q == "z" else "admittance",
        "delimiter": delim,
        "decimal": decimal,
        "columns": dict(zip(["f", *CSV_LAYOUTS[layout]], labels, strict=True)),
        "frequency_unit": _UNIT_NAMES[unit],
    }
    return _rows_result(name, rows, wheres, layout, labels, _UNITS[unit], False, temperature, meta)


def _bode_pair(cols):
    """The two columns to read from ``cols`` [(index, trace, "z"/"y", format, unit)]: a trace's Real and
    Imaginary parts (the first such trace), else the first Magnitude with the first Phase of the same
    measurement; None if neither."""
    for c in cols:
        if c[3] == "re":
            im = next((d for d in cols if d[1] == c[1] and d[2] == c[2] and d[3] == "im"), None)
            if im is not None:
                return c, im
    for c in cols:
        if c[3] == "mag":
            ph = next((d for d in cols if d[2] == c[2] and d[3] == "phase"), None)
            if ph is not None:
                return c, ph
    return None


# --- dispatch --------------------------------------------------------------------------------------------
#: format name -> reader
FORMATS = {
    "touchstone": read_touchstone,
    "csv": read_csv,
    "e4990a": read_e4990a,
    "4294a": read_4294a,
    "mfia": read_mfia,
    "mfia_mat": read_mfia_mat,
    "bode100": read_bode100,
}
_TOUCHSTONE_OPTION = re.compile(r"^#\s*(hz|khz|mhz|ghz|s|y|z|ri|ma|db|r)\b", re.IGNORECASE)


def read_measurement(path, format: str | None = None, **kwargs) -> MeasuredAdmittance:
    """Read a measured admittance, the format found from the extension and the header or given by name.

    Parameters
    ----------
    path : str or path-like
        The file.
    format : str or None
        A key of :data:`FORMATS` (``"touchstone"``, ``"csv"``, ``"e4990a"``, ``"4294a"``, ``"mfia"``,
        ``"mfia_mat"``, ``"bode100"``); None: ``.sNp``/``.zNp``/``.yNp``/``.ts`` are Touchstone, ``.mat`` the
        MFIA's LabOne ``.mat``; any other file is read by its first line that is not
        a ``!`` comment: Touchstone for an option line (``# Hz S RI R 50``) or ``[Version]``, the E4990A for
        ``BEGIN CH<n>_DATA``, the 4294A for ``4294A REV...``, the MFIA for a LabOne header naming ``chunk`` and
        ``fieldname``, ``realz`` or ``absz``, the Bode 100 for ``Frequency (Hz)`` followed by ``Trace <n>:``
        columns; else CSV.
    **kwargs
        Passed to the reader (``temperature``; ``columns``, ``delimiter`` for CSV; ``channel``, ``trace`` for the
        E4990A; ``parameter``, ``use`` for the 4294A; ``chunk`` for the MFIA, CSV or ``.mat``; ``trace``,
        ``decimal`` for the Bode 100).

    Returns
    -------
    MeasuredAdmittance
    """
    name = str(path)
    if format is None:
        format = _detect(name, Path(path))
    if format not in FORMATS:
        raise ValueError(f"{name}: unknown format {format!r}; expected one of {sorted(FORMATS)}")
    return FORMATS[format](path, **kwargs)


def _detect(name: str, p: Path) -> str:
    if re.fullmatch(r"\.([syzgh]\d+p|ts)", p.suffix.lower()):
        return "touchstone"
    if p.suffix.lower() == ".mat":
        return "mfia_mat"
    if not p.is_file():
        raise FileNotFoundError(f"{name}: no such file")
    with p.open(encoding="utf-8-sig", errors="replace") as fh:
        for raw in fh:
            s = raw.strip()
            if not s or s.startswith("!"):
                continue
            if _TOUCHSTONE_OPTION.match(s) or s.lower().startswith("[version]"):
                return "touchstone"
            if _BEGIN.fullmatch(s):
                return "e4990a"
            if re.match(r"4294a\b", s, re.IGNORECASE):
                return "4294a"
            if s.startswith(_COMMENT):
                continue
            if re.match(r'"?\s*frequency\s*\(', s, re.IGNORECASE) and re.search(r"trace\s*\d+\s*:", s, re.IGNORECASE):
                return "bode100"
            names = {_norm(t) for t in _split(s, ";" if ";" in s else ",")}
            if "chunk" in names and names & {"fieldname", "realz", "absz"}:
                return "mfia"
            return "csv"
    return "csv"
