"""The measurement readers against a closed-form admittance written by the tests in every accepted format.

The patch: a lossy capacitor plus one resonance,
``Y = j w C (1 - j tan_d) + j w C k2 w0^2 / (w0^2 - w^2 + 2 j zeta w0 w)``. Each file is written here from that
expression (S, normalised Y and Z, Cs-D, ... derived independently below) with 17 significant digits (the E4990A
file with the analyser's 12); each read back must equal it to 1e-9 relative.
"""

import math
import time

import numpy as np
import pytest

from shuntcircuit.measurement.readers import (
    A4294_PARAMETERS,
    CSV_LAYOUTS,
    MeasuredAdmittance,
    read_4294a,
    read_bode100,
    read_csv,
    read_e4990a,
    read_measurement,
    read_mfia,
    read_mfia_mat,
    read_touchstone,
)

C, TAN_D, K2, F0, ZETA = 20e-9, 0.02, 0.05, 2.0e3, 0.01
# a log grid, dense across the resonance (where the patch turns inductive: Im Y < 0)
F = np.unique(np.concatenate([np.geomspace(100.0, 2.0e4, 41), np.linspace(1.9e3, 2.2e3, 31)]))
RTOL = 1e-9


def y_closed(f):
    w, w0 = 2 * np.pi * np.asarray(f), 2 * np.pi * F0
    return 1j * w * C * (1 - 1j * TAN_D) + 1j * w * C * K2 * w0**2 / (w0**2 - w**2 + 2j * ZETA * w0 * w)


def g(x):
    return f"{float(x):.17g}"


def assert_closed(m, f=F):
    assert isinstance(m, MeasuredAdmittance)
    np.testing.assert_allclose(m.f, f, rtol=1e-14)
    np.testing.assert_allclose(m.Y, y_closed(f), rtol=RTOL, atol=0)


# --- Touchstone ------------------------------------------------------------------------------------------
UNITS = {"Hz": 1.0, "kHz": 1e3, "MHz": 1e6}


def pair(x, fmt):
    if fmt == "RI":
        return g(x.real), g(x.imag)
    if fmt == "MA":
        return g(abs(x)), g(math.degrees(np.angle(x)))
    return g(20 * math.log10(abs(x))), g(math.degrees(np.angle(x)))  # DB


def write_touchstone(path, param="S", fmt="RI", unit="Hz", r=50.0, version=1, f=F, y=None):
    y = y_closed(f) if y is None else y
    if param == "S":
        vals = (1 - r * y) / (1 + r * y)  # from Y = (1 - S) / (r (1 + S)), solved for S
    elif param == "Z":
        vals = 1 / y / (r if version == 1 else 1.0)  # version 1 stores Z / R
    else:
        vals = y * (r if version == 1 else 1.0)  # version 1 stores Y R
    lines = ["! written by the test: lossy capacitor plus one resonance"]
    if version == 2:
        lines += ["[Version] 2.0"]
    lines += [f"# {unit} {param} {fmt} R {g(r)}"]
    if version == 2:
        lines += ["[Number of Ports] 1", f"[Number of Frequencies] {len(f)}", f"[Reference] {g(r)}", "[Network Data]"]
    lines += [f"{g(fi / UNITS[unit])} {' '.join(pair(v, fmt))}" for fi, v in zip(f, vals, strict=True)]
    if version == 2:
        lines += ["[End]"]
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("fmt", ["RI", "MA", "DB"])
@pytest.mark.parametrize("r", [50.0, 75.0, 1.0e3])
def test_s1p_every_format_and_reference(tmp_path, fmt, r):
    m = read_touchstone(write_touchstone(tmp_path / "P1.s1p", "S", fmt, "Hz", r))
    assert_closed(m)
    assert m.metadata["parameter"] == "S" and m.metadata["data_format"] == fmt
    assert m.metadata["reference_ohm"] == r and m.dropped == 0 and m.source.endswith("P1.s1p")


@pytest.mark.parametrize("unit", ["Hz", "kHz", "MHz"])
def test_s1p_frequency_units(tmp_path, unit):
    m = read_touchstone(write_touchstone(tmp_path / "P1.s1p", "S", "MA", unit, 50.0))
    assert_closed(m)
    assert m.metadata["frequency_unit"] == unit


@pytest.mark.parametrize("param,ext", [("Z", "z1p"), ("Y", "y1p")])
@pytest.mark.parametrize("r", [1.0, 50.0, 600.0])
@pytest.mark.parametrize("fmt", ["RI", "MA"])
def test_z1p_y1p_version_1_normalised_to_r(tmp_path, param, ext, r, fmt):
    # version 1 files store Z / R and Y R (the Touchstone specification); scikit-rf 2.3 reads Y R wrongly
    # (multiplies by R): the reader corrects that, and the read-back is the closed form whatever R is
    m = read_touchstone(write_touchstone(tmp_path / f"P1.{ext}", param, fmt, "kHz", r))
    assert_closed(m)
    assert m.metadata["parameter"] == param and m.metadata["version"] == "1.0"


@pytest.mark.parametrize("param", ["S", "Z", "Y"])
def test_version_2_files(tmp_path, param):
    m = read_touchstone(write_touchstone(tmp_path / "P1.ts", param, "RI", "Hz", 75.0, version=2))
    assert_closed(m)
    assert m.metadata["version"] == "2.0"


def test_invalid_points_dropped_and_counted_touchstone(tmp_path):
    p = write_touchstone(tmp_path / "P1.s1p", "S", "RI", "Hz", 50.0)
    lines = p.read_text().splitlines()
    k = 2  # first data line
    lines.insert(k, "0 0.99 0.0")  # a DC point
    lines[k + 5] = lines[k + 5].split()[0] + " nan 0.1"
    lines[k + 9] = lines[k + 9].split()[0] + " 0.2 inf"
    p.write_text("\n".join(lines) + "\n")
    m = read_touchstone(p)
    keep = np.ones(F.size, bool)
    keep[[4, 8]] = False  # the replaced lines, one after the inserted DC line
    assert m.dropped == 3
    assert_closed(m, F[keep])


def test_invalid_points_dropped_in_version_2_count_rewritten(tmp_path):
    p = write_touchstone(tmp_path / "P1.ts", "Z", "RI", "Hz", 50.0, version=2)
    text = p.read_text().replace(f"{g(F[3])} ", "nan ", 1)
    p.write_text(text)
    m = read_touchstone(p)
    assert m.dropped == 1
    assert_closed(m, np.delete(F, 3))


def test_touchstone_errors_name_file_and_line(tmp_path):
    p = write_touchstone(tmp_path / "P1.s1p", "S", "RI", "Hz", 50.0)
    lines = p.read_text().splitlines()
    lines[5] = lines[5].split()[0] + " 0.5 abc"  # file line 6
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(
        ValueError, match=r"P1\.s1p, line 6: expected 3 numbers \(frequency in Hz, real, imaginary\).*'abc'"
    ):
        read_touchstone(p)
    lines[5] = lines[5].split()[0] + " 0.5"
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"P1\.s1p, line 6: expected 3 numbers.*got 2 fields"):
        read_touchstone(p)
    lines[5] = lines[4]  # a repeated frequency
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"P1\.s1p, line 6: expected frequencies strictly increasing.*on line 5"):
        read_touchstone(p)
    q = tmp_path / "P2.s1p"
    q.write_text("# Hz S XX R 50\n1 0.5 0.1\n")
    with pytest.raises(ValueError, match=r"P2\.s1p, line 1: expected an option line.*'xx'"):
        read_touchstone(q)
    q.write_text("# Hz S RI R -5\n1 0.5 0.1\n")
    with pytest.raises(ValueError, match=r"P2\.s1p, line 1: expected a reference resistance > 0 ohm"):
        read_touchstone(q)
    q.write_text("# Hz S RI R 50\n! nothing\n")
    with pytest.raises(ValueError, match=r"P2\.s1p: expected at least one valid data line"):
        read_touchstone(q)
    two = tmp_path / "P3.s2p"
    two.write_text("# Hz S RI R 50\n1 0.5 0.1 0 0 0 0 0.5 0.1\n")
    with pytest.raises(ValueError, match=r"P3\.s2p: expected a one-port Touchstone file.*got 2 ports"):
        read_touchstone(two)
    with pytest.raises(FileNotFoundError, match="missing.s1p"):
        read_touchstone(tmp_path / "missing.s1p")


# --- CSV -------------------------------------------------------------------------------------------------
def csv_columns(layout, f=F):
    """The two value columns of ``layout`` from the closed form, derived here independently of the reader."""
    y = y_closed(f)
    z = 1 / y
    w = 2 * np.pi * f
    if layout == "re_im":
        return z.real, z.imag
    if layout == "mag_phase":
        return np.abs(z), np.degrees(np.angle(z))
    if layout == "g_b":
        return y.real, y.imag
    if layout == "mag_y_phase":
        return np.abs(y), np.degrees(np.angle(y))
    if layout == "cp_d":  # parallel model Y = Gp + j w Cp, D = Gp / (w Cp): Cp = Im Y / w, D = Re Y / Im Y
        return y.imag / w, y.real / y.imag
    # series model Z = Rs - j / (w Cs), D = w Cs Rs: Cs = -1 / (w Im Z), D = -Re Z / Im Z
    return -1 / (w * z.imag), -z.real / z.imag


HEADERS = {
    "re_im": ("Frequency (Hz)", "R (Ohm)", "X (Ohm)"),
    "mag_phase": ("Frequency [Hz]", "|Z| (ohm)", "Phase (deg)"),
    "g_b": ("freq", "G", "B"),
    "cs_d": ("f", "Cs", "D"),
    "cp_d": ("f", "Cp (F)", "D"),
    "mag_y_phase": ("f_Hz", "|Y| (S)", "phase(Y)"),
}


def write_csv(path, header, cols, delim=",", comments=()):
    rows = [delim.join(g(x) for x in row) for row in zip(*cols, strict=True)]
    path.write_text("\n".join([*comments, delim.join(header), *rows]) + "\n")
    return path


@pytest.mark.parametrize("layout", list(CSV_LAYOUTS))
@pytest.mark.parametrize("delim", [",", ";", "\t", "   "])
def test_csv_every_layout_and_delimiter(tmp_path, layout, delim):
    p = write_csv(tmp_path / "P1.csv", HEADERS[layout], (F, *csv_columns(layout)), delim, ["# bench export"])
    m = read_csv(p)
    assert_closed(m)
    assert m.metadata["layout"] == layout and m.sigma is None and m.dropped == 0


@pytest.mark.parametrize(
    "fname,scale", [("f_Hz", 1.0), ("Frequency (kHz)", 1e3), ("f_MHz", 1e6), ("freq/GHz", 1e9), ("f [kHz]", 1e3)]
)
def test_csv_frequency_unit_from_the_header(tmp_path, fname, scale):
    p = write_csv(tmp_path / "P1.csv", (fname, "G", "B"), (F / scale, *csv_columns("g_b")))
    m = read_csv(p)
    assert_closed(m)
    assert m.metadata["frequency_unit"] == {1.0: "Hz", 1e3: "kHz", 1e6: "MHz", 1e9: "GHz"}[scale]


def test_cs_d_covers_the_inductive_band():
    cs, _ = csv_columns("cs_d")
    assert np.any(cs < 0) and np.any(cs > 0)  # above the resonance the patch is inductive: Cs < 0


def test_shuntcircuit_ac_header(tmp_path):
    # the exact header that `shuntcircuit ac` writes (shuntcircuit/cli/ac.py)
    re_, im = csv_columns("re_im")
    p = write_csv(tmp_path / "P1.csv", ("f_Hz", "re_ohm", "im_ohm"), (F, re_, im))
    m = read_measurement(p)
    assert_closed(m)
    assert m.metadata["columns"] == {"f": "f_Hz", "re_z": "re_ohm", "im_z": "im_ohm"}


@pytest.mark.ngspice
def test_shuntcircuit_ac_output_read_back(tmp_path):
    """`shuntcircuit ac` on an R | C netlist, read back: Y = 1/R + j w C."""
    from shuntcircuit.circuits.oneport import C as Cap
    from shuntcircuit.circuits.oneport import R as Res
    from shuntcircuit.cli import main
    from shuntcircuit.spice.writer import write_netlist

    net = write_netlist(Res(1e3, "Ra") | Cap(1e-6, "Ca"), tmp_path / "rc.cir", "RC", form="passive")
    out = tmp_path / "rc.csv"
    args = ["ac", str(net), "--fmin", "10", "--fmax", "10k", "--points", "7", "--runner", "batch", "--csv", str(out)]
    assert main(args) == 0
    m = read_measurement(out)
    f = np.geomspace(10, 1e4, 7)
    np.testing.assert_allclose(m.f, f, rtol=1e-15)
    np.testing.assert_allclose(m.Y, 1e-3 + 2j * np.pi * f * 1e-6, rtol=1e-9)


def test_csv_columns_by_name_and_by_index_and_sigma(tmp_path):
    re_, im = csv_columns("re_im")
    sigma = 0.01 * np.abs(y_closed(F))
    p = write_csv(tmp_path / "P1.tsv", ("Temp", "Freq/Hz", "Zr", "Zi", "u"), (0 * F + 25, F, re_, im, sigma), "\t")
    m = read_csv(p, columns={"f": "FREQ/HZ", "re_z": "zr", "im_z": "Zi", "sigma": "u"}, temperature=25.0)
    assert_closed(m)
    np.testing.assert_allclose(m.sigma, sigma, rtol=1e-15)
    assert m.temperature == 25.0
    q = tmp_path / "P2.txt"
    q.write_text("\n".join(f"{g(a)} {g(b)} {g(c)}" for a, b, c in zip(F, *csv_columns("g_b"), strict=True)) + "\n")
    assert_closed(read_csv(q, columns={"f": 0, "g": 1, "b": 2}))
    with pytest.raises(ValueError, match=r"P2\.txt, line 1: expected a header line naming the columns"):
        read_csv(q)


def test_csv_invalid_points_dropped_and_counted(tmp_path):
    re_, im = csv_columns("re_im")
    rows = [f"{g(a)},{g(b)},{g(c)}" for a, b, c in zip(F, re_, im, strict=True)]
    rows[3] = f"{g(F[3])},nan,{g(im[3])}"
    rows[10] = f"{g(F[10])},{g(re_[10])},-inf"
    rows[20] = f"{g(F[20])},0,0"  # Z = 0: Y infinite
    p = tmp_path / "P1.csv"
    p.write_text("\n".join(["f_Hz,re_ohm,im_ohm", "0,1,1", *rows]) + "\n")
    m = read_csv(p)
    assert m.dropped == 4
    assert_closed(m, np.delete(F, [3, 10, 20]))


def test_csv_errors_name_file_line_and_field(tmp_path):
    re_, im = csv_columns("re_im")
    rows = [f"{g(a)},{g(b)},{g(c)}" for a, b, c in zip(F, re_, im, strict=True)]
    rows[5] = f"{g(F[5])},{g(re_[5])},abc"  # file line 7
    p = tmp_path / "P1.csv"
    p.write_text("\n".join(["f_Hz,re_ohm,im_ohm", *rows]) + "\n")
    msg = r"P1\.csv, line 7: expected 3 numbers \(f_Hz, re_ohm, im_ohm\); got 'abc' for im_ohm"
    with pytest.raises(ValueError, match=msg):
        read_csv(p)
    rows[5] = f"{g(F[5])},{g(re_[5])}"
    p.write_text("\n".join(["f_Hz,re_ohm,im_ohm", *rows]) + "\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 7: expected 3 numbers.*got 2 fields"):
        read_csv(p)
    rows[5] = f"{g(F[3])},{g(re_[5])},{g(im[5])}"
    p.write_text("\n".join(["f_Hz,re_ohm,im_ohm", *rows]) + "\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 7: expected frequencies strictly increasing.*on line 6"):
        read_csv(p)
    rows[5] = f"-{g(F[5])},{g(re_[5])},{g(im[5])}"
    p.write_text("\n".join(["f_Hz,re_ohm,im_ohm", *rows]) + "\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 7: expected a frequency > 0 Hz \(f_Hz\)"):
        read_csv(p)
    p.write_text("f_Hz,Volts,Amps\n1,2,3\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 1: expected a header with a frequency column"):
        read_csv(p)
    with pytest.raises(ValueError, match=r"P1\.csv, line 1: expected a column named 'Ohms' for 're_z'"):
        read_csv(p, columns={"f": "f_Hz", "re_z": "Ohms", "im_z": "Amps"})
    with pytest.raises(ValueError, match="exactly one layout"):
        read_csv(p, columns={"f": "f_Hz", "re_z": "Volts"})
    with pytest.raises(ValueError, match="unknown role"):
        read_csv(p, columns={"f": "f_Hz", "voltage": "Volts"})
    p.write_text("# only a comment\n")
    with pytest.raises(ValueError, match=r"P1\.csv: expected a header line and data rows"):
        read_csv(p)
    p.write_text("f,|Z|,phase\n1,-3,10\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 2: expected abs\(Z\) >= 0 ohm \(\|Z\|\)"):
        read_csv(p)


# --- Keysight E4990A trace data -------------------------------------------------------------------------
def e(x):
    """A number as the E4990A prints it: sign, 12 significant digits, a three-digit exponent (+1.0e+006)."""
    m, ex = f"{float(x):+.11e}".split("e")
    return f"{m}e{int(ex):+04d}"


# the frequencies as the E4990A prints them (12 digits): the closed form is evaluated at these
F12 = np.array([float(f"{x:.11e}") for x in F])


def write_e4990a(path, f=F12):
    """Two channels in the layout of Keysight's E4990A help ("Saving Trace Data to a File"): channel 1 |Z| and
    theta-z (data) with a theta-z memory trace, channel 2 Z-Real and Z-Imag (data) with Y-Real, Y-Imag (memory);
    the memory traces hold the closed form of a patch twice as large."""
    z, z2 = 1 / y_closed(f), 1 / (2 * y_closed(f))
    lines = ["!Agilent Technologies,E4990A,MY521012345,A.02.10", "!Date: Fri Apr 03 13:41:16 2015"]
    lines += ["BEGIN CH1_DATA", "Title label, PATCH P1", "DCV(V), +5.230e-005, DCI(A), +2.335e-005"]
    lines += ["Frequency(Hz), |Z|(Ohm)-data, theta-z(deg)-data, theta-z(deg)-mem"]
    lines += [
        ", ".join(e(x) for x in row)
        for row in zip(f, abs(z), np.degrees(np.angle(z)), np.degrees(np.angle(z2)), strict=True)
    ]
    lines += ["END", "BEGIN CH2_DATA"]
    lines += ["Frequency(Hz), Z-Real(Ohm)-data, Z-Imag(Ohm)-data, Y-Real(S)-mem, Y-Imag(S)-mem"]
    y2 = 1 / z2
    lines += [", ".join(e(x) for x in row) for row in zip(f, z.real, z.imag, y2.real, y2.imag, strict=True)]
    lines += ["END"]
    path.write_text("\r\n".join(lines) + "\r\n")
    return path


def test_e4990a_channels_and_traces(tmp_path):
    p = write_e4990a(tmp_path / "P1.csv")
    m = read_e4990a(p)
    assert_closed(m, F12)
    assert m.metadata["layout"] == "mag_phase" and m.metadata["title"] == "PATCH P1"
    assert m.metadata["instrument"] == "Agilent Technologies,E4990A,MY521012345,A.02.10"
    assert m.metadata["date"] == "Fri Apr 03 13:41:16 2015"
    assert (m.metadata["dc_bias_V"], m.metadata["dc_bias_A"]) == (5.23e-5, 2.335e-5)
    m2 = read_e4990a(p, channel=2)
    assert_closed(m2, F12)
    assert m2.metadata["layout"] == "re_im"
    mem = read_e4990a(p, channel=2, trace="mem")
    np.testing.assert_allclose(mem.Y, 2 * y_closed(F12), rtol=RTOL, atol=0)
    assert mem.metadata["layout"] == "g_b"
    auto = read_measurement(p)  # found from the BEGIN line, whatever the extension
    assert auto.metadata["reader"] == "e4990a"
    assert_closed(auto, F12)


def test_e4990a_errors(tmp_path):
    p = write_e4990a(tmp_path / "P1.csv")
    with pytest.raises(ValueError, match=r"P1\.csv: expected a block 'BEGIN CH3_DATA'; the file has channels \[1, 2\]"):
        read_e4990a(p, channel=3)
    with pytest.raises(ValueError, match=r"P1\.csv, line 6: expected 'Frequency\(Hz\)' and a pair.*ending '-mem'"):
        read_e4990a(p, trace="mem")  # channel 1 has only a theta-z memory trace
    lines = p.read_text().splitlines()
    lines[8] = lines[8].replace(lines[8].split(", ")[2], "abc")  # file line 9
    p.write_text("\n".join(lines) + "\n")
    msg = r"P1\.csv, line 9: expected 3 numbers \(Frequency\(Hz\), \|Z\|\(Ohm\)-data, theta-z\(deg\)-data\); got 'abc'"
    with pytest.raises(ValueError, match=msg):
        read_e4990a(p)
    q = tmp_path / "P2.csv"
    q.write_text("!x\nBEGIN CH1_DATA\nFrequency(Hz), |Z|(Ohm)-data, theta-z(deg)-data\n1, 2, 3\n")
    with pytest.raises(ValueError, match=r"P2\.csv, line 2: expected 'END' after 'BEGIN CH1_DATA'"):
        read_e4990a(q)
    q.write_text("f,G,B\n1,2,3\n")
    with pytest.raises(ValueError, match=r"P2\.csv: expected an E4990A trace-data file"):
        read_e4990a(q)


# --- HP/Agilent 4294A -------------------------------------------------------------------------------------
def write_4294a(path, parameter="|Z|-theta", measure="IMPEDANCE MAG PHASE (DEG)", f=F):
    """An ASCII data file in the layout of the 4294A Operation Manual's example (Save and Recall the Agilent 4294A
    Internal Data): revision line, quoted KEY: value lines, a compensation block, then TRACE A and TRACE B with the
    five columns, tab-separated. Trace A/B "Data Trace Real" hold the two values of ``parameter`` (derived by
    :func:`csv_columns`), "Data Real/Imag" R and X; numbers with 17 digits (the analyser prints 7) so the read-back
    can be checked to 1e-9."""
    z = 1 / y_closed(f)
    a, b = csv_columns(A4294_PARAMETERS[parameter.lower()], f)
    lines = ["4294A REV1.01", '"DATE: Nov 1 1999"', f'"MEASURE PARAMETER: {measure}"', '"ADAPTER: NONE"']
    lines += ['"SWEEP TYPE: LOG FREQ"', f'"NUMBER of POINTS: {len(f)}"', '"OSC LEVEL: 500 mVolt"', '"DC BIAS: OFF"']
    lines += ['"BW: 1"', '"Cal Point: FIXED"', '"Frequency"\t"Comp[open] Real"\t"Comp[open] Imag"']
    lines += ["4.00000000000e+01\t2.947073e-09\t-1.565653e-09"]  # the compensation block is not the measurement
    cols = '"Frequency"\t"Data Real"\t"Data Imag"\t"Data Trace Real"\t"Data Trace Imag"'
    for tr, vals, fmt in (("A", a, "LOG"), ("B", b, "LINEAR")):
        lines += [f'"TRACE: {tr}"', f'"FORMAT: {fmt}"', cols]
        lines += [
            "\t".join(f"{x:.16e}" for x in (fi, zi.real, zi.imag, v, 0.0)) for fi, zi, v in zip(f, z, vals, strict=True)
        ]
    path.write_text("\r\n".join(lines) + "\r\n")
    return path


def test_4294a_data_array_and_displayed_traces(tmp_path):
    p = write_4294a(tmp_path / "P1.TXT")
    m = read_4294a(p)
    assert_closed(m)
    assert m.metadata["layout"] == "re_im" and m.metadata["instrument"] == "4294A REV1.01"
    assert m.metadata["header_measure parameter"] == "IMPEDANCE MAG PHASE (DEG)" and m.metadata["format_A"] == "LOG"
    t = read_4294a(p, use="trace")  # |Z| from trace A, theta from trace B, the pair from MEASURE PARAMETER
    assert_closed(t)
    assert t.metadata["layout"] == "mag_phase" and t.metadata["parameter"] == "|z|-theta"
    auto = read_measurement(p)  # found from the first line, whatever the extension
    assert auto.metadata["reader"] == "4294a"
    assert_closed(auto)


@pytest.mark.parametrize("parameter", ["R-X", "|Y|-theta", "G-B", "Cs-D", "Cp-D"])
def test_4294a_every_parameter_pair(tmp_path, parameter):
    p = write_4294a(tmp_path / "P1.txt", parameter, measure="NOT A KNOWN NAME")
    t = read_4294a(p, use="trace", parameter=parameter)
    assert_closed(t)
    assert t.metadata["layout"] == A4294_PARAMETERS[parameter.lower()]


def test_4294a_errors(tmp_path):
    p = write_4294a(tmp_path / "P1.txt", "Cp-D", measure="CP D")
    with pytest.raises(ValueError, match=r"P1\.txt: expected the parameter pair.*got MEASURE PARAMETER 'CP D'"):
        read_4294a(p, use="trace")
    with pytest.raises(ValueError, match=r"use must be 'data' or 'trace'"):
        read_4294a(p, use="memory")
    lines = p.read_text().splitlines()
    lines[15] = lines[15].replace(lines[15].split("\t")[2], "abc")  # file line 16, TRACE A's first row
    p.write_text("\n".join(lines) + "\n")
    msg = r"P1\.txt, line 16: expected 5 numbers \(frequency, data real, .*\) in TRACE A; got 'abc' for Data Imag"
    with pytest.raises(ValueError, match=msg):
        read_4294a(p)
    q = write_4294a(tmp_path / "P2.txt")
    lines = q.read_text().splitlines()
    b_row = lines.index('"TRACE: B"') + 4  # 0-based index of TRACE B's second row
    lines[b_row] = "\t".join(["1.5e+02", *lines[b_row].split("\t")[1:]])
    q.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"P2\.txt, line {b_row + 1}: expected the frequency of TRACE A"):
        read_4294a(q, use="trace")
    q.write_text(q.read_text().replace('"Data Imag"', '"Data Img"'))
    with pytest.raises(ValueError, match=r"P2\.txt, line 15: expected a column \"Data Imag\" in TRACE A"):
        read_4294a(q)
    q.write_text('4294A REV1.01\n"DATE: Nov 1 1999"\n')
    with pytest.raises(ValueError, match=r"P2\.txt: expected a 4294A ASCII data file"):
        read_4294a(q)
    q.write_text("4294A REV1.01\n1 2 3\n")
    with pytest.raises(ValueError, match=r"P2\.txt, line 2: expected a quoted \"KEY: value\" line"):
        read_4294a(q)


# --- Zurich Instruments MFIA (LabOne) ----------------------------------------------------------------------
MFIA_FIELDS = (
    "chunk;timestamp;size;bandwidth;tc;settling;frequency;frequencystddev;realz;realzstddev;imagz;imagzstddev;"
    "absz;abszstddev;phasez;phasezstddev;param0;param1;count"
).split(";")


def mfia_points(y, f=F):
    """LabOne's impedance fields per point from the admittance ``y`` (phase in rad), with made-up standard deviations
    of 0.1 % of R and 0.2 % of X (abs(Z): 0.15 %)."""
    z = 1 / y
    return {
        "frequency": f,
        "frequencystddev": 0 * f,
        "realz": z.real,
        "realzstddev": 1e-3 * abs(z.real),
        "imagz": z.imag,
        "imagzstddev": 2e-3 * abs(z.imag),
        "absz": abs(z),
        "abszstddev": 1.5e-3 * abs(z),
        "phasez": np.angle(z),
        "phasezstddev": 0 * f,
        "param0": z.real,
        "param1": z.imag,
    }


def write_mfia(path, fields=MFIA_FIELDS, transposed=False):
    """Two sweeps (chunks 0 and 1) of the impedance sweeper as the LabOne UI saves them: ';'-separated, the field
    names in the first line, one row per point (or, ``transposed``, one line per field and chunk); chunk 0 is a
    patch twice as large, chunk 1 the closed form."""
    chunks = {0: mfia_points(2 * y_closed(F)), 1: mfia_points(y_closed(F))}
    const = {"timestamp": 123456789, "size": len(F), "bandwidth": 10.0, "tc": 0.01, "settling": 0.0, "count": 8}
    if transposed:
        lines = ["chunk;timestamp;size;fieldname;values"]
        for c, pts in chunks.items():
            lines += [f"{c};123456789;{len(F)};{k};" + ";".join(g(x) for x in vals) for k, vals in pts.items()]
    else:
        lines = [";".join(fields)]
        for c, pts in chunks.items():
            for i in range(len(F)):
                row = [str(c) if k == "chunk" else g(pts[k][i]) if k in pts else str(const[k]) for k in fields]
                lines.append(";".join(row))
    path.write_text("\n".join(lines) + "\n")
    return path


def sigma_abs_y(z, s_re, s_im):
    """First-order standard deviation of abs(Y) = 1 / abs(Z) from independent sigma(R), sigma(X), by central
    differences of abs(1 / Z) (not the reader's closed form)."""
    h_r, h_x = 1e-6 * abs(z), 1e-6 * abs(z)
    d_r = (abs(1 / (z + h_r)) - abs(1 / (z - h_r))) / (2 * h_r)
    d_x = (abs(1 / (z + 1j * h_x)) - abs(1 / (z - 1j * h_x))) / (2 * h_x)
    return np.hypot(d_r * s_re, d_x * s_im)


@pytest.mark.parametrize("transposed", [False, True])
def test_mfia_sweeps_and_standard_deviations(tmp_path, transposed):
    p = write_mfia(tmp_path / "dev4021_imps_0_sample_00000.csv", transposed=transposed)
    m = read_mfia(p)  # the last sweep
    assert_closed(m)
    assert m.metadata["chunk"] == 1 and m.metadata["chunks"] == [0, 1] and m.metadata["layout"] == "re_im"
    z = 1 / y_closed(F)
    # abszstddev is in the file: sigma = sigma_absZ / abs(Z)^2
    np.testing.assert_allclose(m.sigma, 1.5e-3 * abs(z) / abs(z) ** 2, rtol=1e-9)
    m0 = read_mfia(p, chunk=0)
    np.testing.assert_allclose(m0.Y, 2 * y_closed(F), rtol=RTOL, atol=0)
    auto = read_measurement(p)
    assert auto.metadata["reader"] == "mfia"
    assert_closed(auto)


def test_mfia_sigma_from_real_and_imaginary_and_polar_fields(tmp_path):
    no_abs_sd = [k for k in MFIA_FIELDS if k != "abszstddev"]
    m = read_mfia(write_mfia(tmp_path / "a.csv", no_abs_sd))
    z = 1 / y_closed(F)
    np.testing.assert_allclose(m.sigma, sigma_abs_y(z, 1e-3 * abs(z.real), 2e-3 * abs(z.imag)), rtol=1e-6)
    polar = [k for k in MFIA_FIELDS if not k.startswith(("realz", "imagz"))]
    mp = read_mfia(write_mfia(tmp_path / "b.csv", polar))  # absz and phasez (rad)
    assert_closed(mp)
    assert mp.metadata["layout"] == "mag_phase"
    np.testing.assert_allclose(mp.sigma, 1.5e-3 / abs(z), rtol=1e-9)
    bare = [k for k in MFIA_FIELDS if "stddev" not in k]
    assert read_mfia(write_mfia(tmp_path / "c.csv", bare)).sigma is None


def test_mfia_errors(tmp_path):
    p = write_mfia(tmp_path / "P1.csv")
    with pytest.raises(ValueError, match=r"P1\.csv: expected a sweep with chunk 5; the file has chunks \[0, 1\]"):
        read_mfia(p, chunk=5)
    lines = p.read_text().splitlines()
    toks = lines[3].split(";")
    toks[MFIA_FIELDS.index("imagz")] = "abc"
    lines[3] = ";".join(toks)  # file line 4
    p.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=r"P1\.csv, line 4: expected a number in field 'imagz'; got 'abc'"):
        read_mfia(p, chunk=0)
    q = write_mfia(tmp_path / "P2.csv", transposed=True)
    q.write_text(q.read_text().replace(";realz;", ";realz;xyz;", 1))  # chunk 0's realz line: one value too many
    with pytest.raises(ValueError, match=rf"P2\.csv: expected {len(F)} values of 'realz' in chunk 0"):
        read_mfia(q, chunk=0)
    q = write_mfia(tmp_path / "P2.csv", transposed=True)
    lines = q.read_text().splitlines()
    at = next(i for i, ln in enumerate(lines) if ln.startswith("1;") and ";imagz;" in ln)
    lines[at] = lines[at].replace(";imagz;", ";imagz;abc;").rsplit(";", 1)[0]  # point 1 unreadable, count kept
    q.write_text("\n".join(lines) + "\n")
    with pytest.raises(ValueError, match=rf"P2\.csv, line {at + 1}, point 1: expected a number in field 'imagz'"):
        read_mfia(q)
    q.write_text("chunk;timestamp;frequency;param0;param1\n0;1;100;1;2\n")
    with pytest.raises(ValueError, match=r"P2\.csv: expected the fields 'frequency' \(or 'grid'\) and 'realz'"):
        read_mfia(q)
    q.write_text("chunk;frequency;realz;imagz\n0;100;1\n")
    with pytest.raises(ValueError, match=r"P2\.csv, line 2: expected 4 fields \(chunk;frequency;realz;imagz\); got 3"):
        read_mfia(q)


def write_mfia_mat(path, fields=("frequency", "realz", "realzstddev", "imagz", "imagzstddev", "absz", "abszstddev")):
    """Two sweeps as the LabOne UI saves the impedance sweeper to .mat: structs nested as the node tree,
    ``dev4021.imps.sample``, here a cell of two sweeps (the first a patch twice as large)."""
    import scipy.io

    sweeps = [mfia_points(2 * y_closed(F)), mfia_points(y_closed(F))]
    cell = np.empty((1, 2), dtype=object)
    for k, pts in enumerate(sweeps):
        cell[0, k] = {**{fld: pts[fld] for fld in fields}, "timestamp": np.arange(len(F)) + 1000 * k}
    scipy.io.savemat(path, {"dev4021": {"imps": {"sample": cell}}, "header": "LabOne sweeper"})
    return path


def test_mfia_mat(tmp_path):
    p = write_mfia_mat(tmp_path / "sweep.mat")
    m = read_mfia_mat(p)
    assert_closed(m)
    z = 1 / y_closed(F)
    np.testing.assert_allclose(m.sigma, 1.5e-3 / abs(z), rtol=1e-9)
    assert m.metadata["chunks"] == [0, 1] and len(m.metadata["paths"]) == 2
    np.testing.assert_allclose(read_mfia_mat(p, chunk=0).Y, 2 * y_closed(F), rtol=RTOL, atol=0)
    auto = read_measurement(p)  # found from the extension
    assert auto.metadata["reader"] == "mfia_mat"
    assert_closed(auto)
    q = write_mfia_mat(tmp_path / "bad.mat", ("frequency", "param0", "param1"))
    with pytest.raises(ValueError, match=r"bad\.mat: expected a struct with the fields 'frequency'"):
        read_mfia_mat(q)
    r = tmp_path / "text.mat"
    r.write_text("not a mat file\n")
    with pytest.raises(ValueError, match=r"text\.mat: expected a MATLAB \.mat file"):
        read_mfia_mat(r)


# --- dispatch --------------------------------------------------------------------------------------------
# --- OMICRON Lab Bode 100 (Bode Analyzer Suite CSV) ------------------------------------------------------
# The layout of the suite's CSV export as public code reads it (no vendor specification found; see
# docs/measurement.md): "Frequency (Hz)", then per trace its Real and Imaginary parts and the format it displays,
# "Trace <n>: <Measurement>: <Format> (<unit>)", some names quoted with a trailing blank; ';' between fields.
BODE_Z_HEADER = [
    "Frequency (Hz)",
    '"Trace 1: Impedance: Real (Ω)"',
    '"Trace 1: Impedance: Imaginary (Ω)"',
    "Trace 1: Impedance: Magnitude (Ω)",
    '"Trace 2: Impedance: Real (Ω)"',
    '"Trace 2: Impedance: Imaginary (Ω)"',
    "Trace 2: Impedance: Phase (°)",
]
# the header of a real gain/phase export (a loop-gain sweep kept as a test fixture in a public repository)
BODE_GAIN_HEADER = (
    'Frequency (Hz);"Trace 1: Gain: Real ";"Trace 1: Gain: Imaginary ";Trace 1: Gain: Magnitude (dB);'
    '"Trace 2: Gain: Real ";"Trace 2: Gain: Imaginary ";Trace 2: Gain: Phase (°)'
)


def write_bode(path, header=BODE_Z_HEADER, cols=None, delim=";", decimal=".", encoding="utf-8"):
    if cols is None:
        z = 1 / y_closed(F)
        cols = (F, z.real, z.imag, np.abs(z), z.real, z.imag, np.degrees(np.angle(z)))
    rows = [delim.join(g(x).replace(".", decimal) for x in row) for row in zip(*cols, strict=True)]
    path.write_bytes(("\n".join([delim.join(header), *rows]) + "\n").encode(encoding))
    return path


@pytest.mark.parametrize(("delim", "decimal"), [(";", "."), (";", ","), ("\t", ","), (",", ".")])
def test_bode100_impedance_export(tmp_path, delim, decimal):
    p = write_bode(tmp_path / "P1.csv", delim=delim, decimal=decimal)
    m = read_bode100(p)
    assert_closed(m)
    assert m.metadata["reader"] == "bode100" and m.metadata["layout"] == "re_im"
    assert m.metadata["decimal"] == decimal and m.metadata["delimiter"] == delim and m.metadata["traces"] == [1]
    assert read_measurement(p).metadata["reader"] == "bode100"  # found from the header
    # trace 2 named: its own Real and Imaginary columns
    assert read_bode100(p, trace=2).metadata["traces"] == [2]


def test_bode100_magnitude_phase_and_admittance(tmp_path):
    z = 1 / y_closed(F)
    y = y_closed(F)
    # only the displayed formats: magnitude from trace 1, phase (in rad here) from trace 2; a cp1252 file
    head = ["Frequency (Hz)", "Trace 1: Impedance: Magnitude (kOhm)", "Trace 2: Impedance: Phase (rad)"]
    p = write_bode(tmp_path / "mp.csv", head, (F, np.abs(z) / 1e3, np.angle(z)), encoding="cp1252")
    m = read_bode100(p)
    assert_closed(m)
    assert m.metadata["layout"] == "mag_phase" and m.metadata["traces"] == [1, 2]
    head = ["Frequency (Hz)", "Trace 1: Admittance: Real (mS)", "Trace 1: Admittance: Imaginary (mS)"]
    m = read_bode100(write_bode(tmp_path / "y.csv", head, (F, 1e3 * y.real, 1e3 * y.imag)))
    assert_closed(m)
    assert m.metadata["measurement"] == "admittance" and m.metadata["layout"] == "g_b"


def test_bode100_bad_files_are_named(tmp_path):
    p = write_bode(tmp_path / "P1.csv")
    lines = p.read_text(encoding="utf-8").splitlines()
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([*lines[:5], lines[5].replace(";", ";x", 1), *lines[6:]]) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"bad\.csv, line 6: expected a number .* for Trace 1: Impedance: Real"):
        read_bode100(bad)
    gain = tmp_path / "gain.csv"
    gain.write_text(BODE_GAIN_HEADER + "\n10;1;2;3;1;2;90\n", encoding="utf-8")
    # detected as a Bode 100 export, and refused with the reason
    with pytest.raises(ValueError, match=r"gain\.csv, line 1: .*Impedance or Admittance.*gain or other"):
        read_measurement(gain)
    cases = [
        (["Frequency (Hz)", "Trace 1: Impedance: Magnitude (dB)", "Trace 1: Impedance: Phase (°)"], "in dB"),
        (["Frequency (Hz)", "Trace 1: Impedance: Real (furlong)", "Trace 1: Impedance: Imaginary (Ω)"], "unit of"),
        (["Time (s)", "Trace 1: Impedance: Real (Ω)", "Trace 1: Impedance: Imaginary (Ω)"], "Frequency \\(Hz\\)"),
        (["Frequency (Hz)", "Impedance Real", "Impedance Imag"], "Trace <n>: <Measurement>"),
    ]
    for k, (head, match) in enumerate(cases):
        q = write_bode(tmp_path / f"c{k}.csv", head, (F, F, F))
        with pytest.raises(ValueError, match=rf"c{k}\.csv, line 1: .*{match}"):
            read_bode100(q)
    with pytest.raises(ValueError, match=r"in trace 3 the Real and Imaginary"):
        read_bode100(p, trace=3)
    short = tmp_path / "short.csv"
    short.write_text("\n".join([lines[0], "100;1;2"]) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"short\.csv, line 2: expected 7 fields"):
        read_bode100(short)
    with pytest.raises(ValueError, match="decimal must be"):
        read_bode100(p, decimal=";")


def test_read_measurement_detects_the_format(tmp_path):
    s1p = write_touchstone(tmp_path / "P1.s1p", "S", "DB", "MHz", 50.0)
    assert read_measurement(s1p).metadata["reader"] == "touchstone"
    txt = tmp_path / "P1_s.txt"  # Touchstone content under another extension: found from the option line
    txt.write_text(s1p.read_text())
    m = read_measurement(txt)
    assert m.metadata["reader"] == "touchstone"
    assert_closed(m)
    dat = write_csv(tmp_path / "P1.dat", HEADERS["cs_d"], (F, *csv_columns("cs_d")), " ", ["# Cs-D export"])
    assert read_measurement(dat).metadata["reader"] == "csv"
    assert_closed(read_measurement(dat, format="csv"))
    with pytest.raises(ValueError, match=r"P1\.dat: unknown format 'bode'"):
        read_measurement(dat, format="bode")
    with pytest.raises(FileNotFoundError, match="nope.csv"):
        read_measurement(tmp_path / "nope.csv")


def test_readers_are_fast(tmp_path):
    f = np.geomspace(10, 1e5, 5001)
    p = write_touchstone(tmp_path / "P1.s1p", "S", "RI", "Hz", 50.0, f=f)
    q = write_csv(tmp_path / "P1.csv", HEADERS["re_im"], (f, *csv_columns("re_im", f)))
    read_touchstone(p)  # the first call imports scikit-rf
    t = time.perf_counter()
    read_touchstone(p)
    read_csv(q)
    assert time.perf_counter() - t < 1.0


# --- MeasuredAdmittance ----------------------------------------------------------------------------------
def test_measured_admittance_properties_and_band():
    y = y_closed(F)
    m = MeasuredAdmittance(f=F, Y=y, sigma=0.01 * np.abs(y), temperature=21.5, source="bench", metadata={"a": 1})
    np.testing.assert_allclose(m.Z, 1 / y, rtol=1e-15)
    np.testing.assert_allclose(m.magnitude, np.abs(y), rtol=1e-15)
    assert m.phase_deg[0] == pytest.approx(90 - math.degrees(math.atan(TAN_D)), abs=0.1)  # capacitive at low f
    for a in (m.f, m.Y, m.sigma):
        assert not a.flags.writeable
    with pytest.raises(TypeError):
        m.metadata["b"] = 2
    b = m.band(1e3, 5e3)
    keep = (F >= 1e3) & (F <= 5e3)
    np.testing.assert_array_equal(b.f, F[keep])
    np.testing.assert_array_equal(b.Y, y[keep])
    np.testing.assert_array_equal(b.sigma, m.sigma[keep])
    assert b.temperature == 21.5 and b.source == "bench" and dict(b.metadata) == {"a": 1}
    with pytest.raises(ValueError, match="no measured point"):
        m.band(3e4, 4e4)
    with pytest.raises(ValueError, match="f_lo < f_hi"):
        m.band(5e3, 1e3)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"f": [1.0, 2.0, 2.0], "Y": [1j, 1j, 1j]}, "strictly increasing"),
        ({"f": [1.0, 0.0], "Y": [1j, 1j]}, "> 0 Hz"),
        ({"f": [1.0, 2.0], "Y": [1j]}, "shape of f"),
        ({"f": [1.0, 2.0], "Y": [1j, np.nan]}, "Y must be finite"),
        ({"f": [1.0, 2.0], "Y": [1j, 1j], "sigma": [0.1, -1.0]}, "sigma must be finite and >= 0"),
        ({"f": [1.0, 2.0], "Y": [1j, 1j], "sigma": [0.1]}, "sigma must have the shape"),
        ({"f": [1.0, 2.0], "Y": [1j, 1j], "temperature": -300.0}, "temperature must be > -273.15"),
        ({"f": [1.0, 2.0], "Y": [1j, 1j], "dropped": -1}, "dropped must be an integer >= 0"),
        ({"f": [[1.0, 2.0]], "Y": [[1j, 1j]]}, "one-dimensional"),
    ],
)
def test_measured_admittance_validates_itself(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MeasuredAdmittance(**kwargs)


def test_importing_the_readers_is_cheap():
    import subprocess
    import sys

    code = "import sys, shuntcircuit.measurement.readers; print('skrf' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
