"""The numbers that README.md and docs/results.md quote from `make demo`, checked against the job's summary.

One table, :data:`NUMBERS`: each row is ``(doc, text, path, rule)`` (the rows under ``SCHED``, the drift
compensation, against the summary of ``shuntcircuit compensate``, the demo's job with its compensation):

* ``doc``: the document, relative to the repository root;
* ``text``: the text exactly as it appears in the document (runs of whitespace, line breaks included, count as
  one space, so re-wrapping a paragraph does not break a row);
* ``path``: where the number lives in ``summary.json`` (``shuntcircuit.design.report.summary_dict``): a tuple
  of keys and list indices; a step taken into a string is a regular expression whose group 1 is the number;
* ``rule``: how the JSON value is written in the text: ``"[scale*]spec"``, the value times ``scale`` formatted
  by the Python format spec, e.g. ``"100*.1f"`` (a fraction as percent, one decimal), ``"1e9*.1f"`` (F as nF),
  ``"100*+.2f"`` (a drift as a signed percentage), ``".1e"`` (``1.8e+04``).

The number must appear in ``text`` as a whole number (not inside a longer one, and with its sign when it has
one). When the summary's structure changes, only the paths in the table need updating. Numbers from other
runs than `make demo` are not in the table: the documents give the command that produced each.
"""

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = "README.md"
RESULTS = "docs/results.md"

P1 = ("patches", 0)  # the six benchmark patches are identical; the docs quote patch P1
REC = (*P1, "recommended")
FIT = (*P1, "fitted")
VALUES = (*REC, "values")
BUILT = (*P1, "as_built")
HEADROOM = (*BUILT, "headroom")
U2 = (*HEADROOM, "opamps", 1)
U1 = (*HEADROOM, "opamps", 0)
COMP = ("compensation", "P1")
SCHED = (*COMP, "compensated")
FIXED = (*COMP, "fixed")
BANDS = ("band_averages", "P1")
MV = "model_variants"
DEFAULT = "mid-plane arm, membrane (default)"
SURFACE = "surface arm, membrane"
MID_NO = "mid-plane arm, no membrane"
SURFACE_NO = "surface arm, no membrane"

#: the default row of docs/results.md section 2a
NOW = (
    "**Eq. (38) robust, Rn -3.33 Mohm** | **59 %** | **56.5 %** (at +5 %) | -9.22 % .. +5.41 % (both); "
    "+/-5.2 % whole patch stable |"
)
NOW_ROW = "| **both, floor 0.005, leak from 10 Mohm (the default now)** |"
#: the README's recommended-shunt row
REC_ROW = "| Cn -112.3 nF, Rn -3.33 Mohm, Ro 5.74 kohm, Co -53.5 nF, Lo1 2.32 H, Lo2 48.5 mH |"

# fmt: off
NUMBERS = [
    # ---- README.md: the results table ----------------------------------------------------------------------
    (README, "| f(MOF = 2), bottom of the band | 194.6 Hz |", ("f_mof2_hz",), ".1f"),
    (README, "0.29 % RMS relative error", (*FIT, "rms_relative_error"), "100*.2f"),
    (README, "99.8 % of the ideal absorbed power", (*FIT, "efficiency"), "100*.1f"),
    (README, "grows at 1.8e+04 1/s near 6.2 kHz", (*FIT, "verdict_blocked_loop", "unstable", 0, "growth_rate"), ".1e"),
    (README, "grows at 1.8e+04 1/s near 6.2 kHz", (*FIT, "verdict_blocked_loop", "unstable", 0, "frequency_hz"),
     "1e-3*.1f"),
    (README, REC_ROW, (*VALUES, "Cn"), "1e9*.1f"),
    (README, REC_ROW, (*VALUES, "Rn"), "1e-6*.2f"),
    (README, REC_ROW, (*VALUES, "Ro"), "1e-3*.2f"),
    (README, REC_ROW, (*VALUES, "Co"), "1e9*.1f"),
    (README, REC_ROW, (*VALUES, "Lo1"), ".2f"),
    (README, REC_ROW, (*VALUES, "Lo2"), "1e3*.1f"),
    (README, "| 59 % (56.5 % at the worst drift within +/-5 %) |", (*REC, "fraction_of_eq6_db"), "100*.0f"),
    (README, "| 59 % (56.5 % at the worst drift within +/-5 %) |", (*FIXED, "worst"), "100*.1f"),
    (README, "| 59 % (56.5 % at the worst drift within +/-5 %) |", ("inputs", "stability", "drift"), "100*.0f"),
    (README, "averaged over a linear frequency grid from 194.6 Hz to 3 kHz", ("fit_band_hz", 0), ".1f"),
    (README, "averaged over a linear frequency grid from 194.6 Hz to 3 kHz", ("fit_band_hz", 1), "1e-3*.0f"),
    (README, "(the log-frequency mean gives 44.9 %)", (*BANDS, "means", "log", "asymptotic", "fraction"), "100*.1f"),
    (README, "| -9.22 % .. +5.41 % |", ("modal_built", "drift_range", 0), "100*+.2f"),
    (README, "| -9.22 % .. +5.41 % |", ("modal_built", "drift_range", 1), "100*+.2f"),
    (README, "loss factor 0.005 below 50 Hz", ("inputs", "stability", "plate_loss_floor"), ".3f"),
    (README, "loss factor 0.005 below 50 Hz", ("inputs", "band", "f_min"), ".0f"),
    (README, "TL072 at +/-15 V", (*BUILT, "opamp", "supply_V"), ".0f"),
    (README, "GBW x/ 2; leak 10 Mohm .. open |", ("inputs", "stability", "gbw_spread"), ".0f"),
    (README, "GBW x/ 2; leak 10 Mohm .. open |", ("modal_built", "models", 1, "leak_ohm"), "1e-6*.0f"),
    (README, "| x5.06: 2.67 V peak against a 13.5 V swing |", (*HEADROOM, "headroom"), ".2f"),
    (README, "| x5.06: 2.67 V peak against a 13.5 V swing |", (*U2, "v_peak_V"), ".2f"),
    (README, "| x5.06: 2.67 V peak against a 13.5 V swing |", (*U2, "swing_V"), ".1f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 5.06 mm/s |",
     (*HEADROOM, "excitation", "velocity_rms_m_s"), "1e3*.0f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 5.06 mm/s |",
     (*HEADROOM, "excitation", "band_hz", 0), ".1f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 5.06 mm/s |",
     (*HEADROOM, "excitation", "crest_factor"), ".0f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 5.06 mm/s |",
     (*HEADROOM, "clipping_level", "velocity_rms_m_s"), "1e3*.2f"),
    (README, "six trim states, 67.0 % at the worst drift", (*SCHED, "worst"), "100*.1f"),
    # ---- docs/results.md -------------------------------------------------------------------------------------
    (RESULTS, NOW, (*VALUES, "Rn"), "1e-6*.2f"),
    (RESULTS, NOW, (*REC, "fraction_of_eq6_db"), "100*.0f"),
    (RESULTS, NOW, (*FIXED, "worst"), "100*.1f"),
    (RESULTS, NOW, (*FIXED, "worst_drift"), "100*+.0f"),
    (RESULTS, NOW, ("modal_built", "drift_range", 0), "100*+.2f"),
    (RESULTS, NOW, ("modal_built", "drift_range", 1), "100*+.2f"),
    (RESULTS, NOW_ROW, ("inputs", "stability", "plate_loss_floor"),
     ".3f"),
    (RESULTS, NOW_ROW, ("modal_built", "models", 1, "leak_ohm"),
     "1e-6*.0f"),
    (RESULTS, "six trim states: **67.0 % at the worst point of +/-5 % drift** (nominal 67.3 %; 61.0 % if the patch",
     (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "six trim states: **67.0 % at the worst point of +/-5 % drift** (nominal 67.3 %; 61.0 % if the patch",
     (*SCHED, "nominal"), "100*.1f"),
    (RESULTS, "the six-state schedule 67.0 % at the worst drift", (*SCHED, "worst"), "100*.1f"),
    # 1. the benchmark
    (RESULTS, "eta 0.04 (MOF = 2 at 194.6 Hz)", ("f_mof2_hz",), ".1f"),
    (RESULTS, "covers +/-5 % plus a 0.2 % margin", ("inputs", "stability", "drift"), "100*.0f"),
    (RESULTS, "covers +/-5 % plus a 0.2 % margin", ("inputs", "stability", "drift_margin"), "100*.1f"),
    (RESULTS, "planar-clamped patch value (119.6 nF on the benchmark)", (MV, MID_NO, "values", "Cp"), "1e9*.1f"),
    (RESULTS, "membrane compliance (124.6 nF, used for the target and the fits)", (*P1, "Cp"), "1e9*.1f"),
    # 2. the paper's method, and its instability
    (RESULTS, "reaches 0.29 % RMS relative error", (*P1, "fit", "rms_relative_error"), "100*.2f"),
    (RESULTS, "with 99.8 % of the ideal absorbed power", (*FIT, "efficiency"), "100*.1f"),
    (RESULTS, "Ro 9.632 kohm, Lo1 84.3 H", (*P1, "fit", "values", "Ro"), "1e-3*.3f"),
    (RESULTS, "Ro 9.632 kohm, Lo1 84.3 H", (*P1, "fit", "values", "Lo1"), ".1f"),
    (RESULTS, "Co -11.52 nF, Lo2 -0.2626 H, Cn -127.1 nF.", (*P1, "fit", "values", "Co"), "1e9*.2f"),
    (RESULTS, "Co -11.52 nF, Lo2 -0.2626 H, Cn -127.1 nF.", (*P1, "fit", "values", "Lo2"), ".4f"),
    (RESULTS, "Co -11.52 nF, Lo2 -0.2626 H, Cn -127.1 nF.", (*P1, "fit", "values", "Cn"), "1e9*.1f"),
    (RESULTS, "in the blocked loop it grows at 1.8e+04 1/s near 6.2 kHz",
     (*FIT, "verdict_blocked_loop", "unstable", 0, "growth_rate"), ".1e"),
    (RESULTS, "in the blocked loop it grows at 1.8e+04 1/s near 6.2 kHz",
     (*FIT, "verdict_blocked_loop", "unstable", 0, "frequency_hz"), "1e-3*.1f"),
    (RESULTS, "with all six patches at 2.8e+04 1/s near 5.5 kHz", ("coupled_fitted", "unstable", 0, "growth_rate"),
     ".1e"),
    (RESULTS, "with all six patches at 2.8e+04 1/s near 5.5 kHz", ("coupled_fitted", "unstable", 0, "frequency_hz"),
     "1e-3*.1f"),
    (RESULTS, "(99.6 % of the Eq. (6) reduction) holds only if it were stable", (*FIT, "fraction_of_eq6_db"),
     "100*.1f"),
    # 3. the recommended fixed shunt
    (RESULTS, "the modal plate (modes to 100 kHz,", ("modal_recommended", "host", r"modes to (\d+) Hz"), "1e-3*.0f"),
    (RESULTS, "f(MOF = 2) = 194.6 Hz to 3 kHz, with all six patches so shunted (N = 6 in Eq. 6)", ("fit_band_hz", 0),
     ".1f"),
    (RESULTS, "f(MOF = 2) = 194.6 Hz to 3 kHz, with all six patches so shunted (N = 6 in Eq. 6)", (*BANDS, "n_patches"),
     ".0f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "bands", "nominal_hz", 0),
     ".0f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "bands", "nominal_hz", 8),
     ".0f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", 0, 0),
     "100*+.0f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", -1, 0),
     "100*+.0f"),
    (RESULTS, "the parallel NC + R 35 %", (*P1, "candidates", "candidates", 0, "fraction_of_eq6"), "100*.0f"),
    (RESULTS, "the series NC + R (61 %)", (*P1, "candidates", "candidates", 1, "fraction_of_eq6"), "100*.0f"),
    (RESULTS, "the pole-constrained Eq. (38) (84 %)", (*P1, "candidates", "candidates", 2, "fraction_of_eq6"),
     "100*.0f"),
    # 3. model spread table
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     (MV, DEFAULT, "values", "Cp"), "1e9*.1f"),
    # 4. as built
    (RESULTS, "GBW 2.6-10.5 MHz, both leak ends", ("modal_built", "models", 0, "opamp", "GBW_Hz"), "1e-6*.1f"),
    (RESULTS, "GBW 2.6-10.5 MHz, both leak ends", ("modal_built", "models", -1, "opamp", "GBW_Hz"), "1e-6*.1f"),
    (RESULTS, "yield 100 % of 40 draws", (*BUILT, "monte_carlo", "yield_fraction"), "100*.0f"),
    (RESULTS, "yield 100 % of 40 draws", (*BUILT, "monte_carlo", "n"), ".0f"),
    (RESULTS, "at 1 mm/s band-rms plate velocity (194.6 Hz .. 3 kHz, crest factor 4)",
     (*HEADROOM, "excitation", "velocity_rms_m_s"), "1e3*.0f"),
    (RESULTS, "at 1 mm/s band-rms plate velocity (194.6 Hz .. 3 kHz, crest factor 4)",
     (*HEADROOM, "excitation", "crest_factor"), ".0f"),
    (RESULTS, "on all four netlists of each patch to 4.0e-09", (*P1, "ngspice_vs_model_max_rel_error", "fit_nic"),
     ".1e"),
    # 5. drift compensation
    # 7. status
    (RESULTS, "`mechanics/plate.py`; f(MOF = 2) = 194.6 Hz by hand", ("f_mof2_hz",), ".1f"),
    (RESULTS, "benchmark fit 0.29 % RMS (section 2)", (*P1, "fit", "rms_relative_error"), "100*.2f"),
    # 9. limits
    (RESULTS, "with modes to GBW_max/20, 100 kHz on the benchmark", ("modal_recommended", "host", r"modes to (\d+) Hz"),
     "1e-3*.0f"),
]
# fmt: on


def normalised(text: str) -> str:
    """``text`` with every run of whitespace (line breaks included) as one space."""
    return " ".join(text.split())


def doc_text(doc: str) -> str:
    return normalised((ROOT / doc).read_text(encoding="utf-8"))


def lookup(summary, path):
    """The value at ``path`` in ``summary``; a step into a string is a regex whose group 1 is the number."""
    value = summary
    for step in path:
        if isinstance(value, str):
            m = re.search(step, value)
            assert m, f"{step!r} not found in {value!r}"
            value = float(m.group(1))
        else:
            value = value[step]
    return value


def render(value, rule: str) -> str:
    """``value`` written by ``rule`` (``"[scale*]spec"``)."""
    scale, _, spec = rule.rpartition("*")
    return format(float(value) * float(scale or 1), spec)


def has_number(text: str, number: str) -> bool:
    """Whether ``number`` appears in ``text`` as a whole number: not inside a longer one and, for an unsigned
    ``number``, not behind a sign (a hyphen between two numbers, as in ``76.2-76.4``, is a range, and ``+/-5``
    is the magnitude 5, not a sign)."""
    for m in re.finditer(r"(?<![\d.])" + re.escape(number) + r"(?!\.?\d)", text):
        i = m.start()
        signed = i > 0 and text[i - 1] in "+-" and not text[:i].endswith("+/-")
        if number[0] not in "+-" and signed and not (i > 1 and text[i - 2].isdigit()):
            continue
        if number[0] == "-" and text[:i].endswith("+/"):
            continue
        return True
    return False


def test_number_table_is_well_formed():
    docs = {README, RESULTS}
    for doc, text, path, rule in NUMBERS:
        assert doc in docs and text and isinstance(path, tuple) and path, (doc, text, path)
        render(1.0, rule)  # a valid rule


@pytest.mark.parametrize("doc", [README, RESULTS])
def test_quoted_texts_appear_in_their_doc(doc):
    body = doc_text(doc)
    missing = [text for d, text, _, _ in NUMBERS if d == doc and normalised(text) not in body]
    assert not missing, f"{doc} no longer holds: {missing}"


def test_has_number():
    assert has_number("76 % (63.2 %", "76") and has_number("76 % (63.2 %", "63.2")
    assert not has_number("176 %", "76") and not has_number("76.4 %", "76") and not has_number("7.76 %", "76")
    assert has_number("-12.52 % .. +5.32 %", "+5.32") and not has_number("-12.52 %", "12.52")
    assert has_number("76.2-76.4 %", "76.4") and has_number("grows at 1.8e+04 1/s", "1.8e+04")
    assert has_number("within +/-5 %", "5") and not has_number("within +/-5 %", "-5")


def test_readme_stays_a_readme():
    assert (ROOT / README).stat().st_size <= 10_000  # findings and tables belong in docs/results.md


@pytest.mark.parametrize("doc", [README, RESULTS, "docs/paper_errata.md"])
def test_local_links_resolve(doc):
    path = ROOT / doc
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", path.read_text(encoding="utf-8"))
    missing = [t for t in targets if "://" not in t and not (path.parent / t).exists()]
    assert not missing, f"{doc} links to missing files: {missing}"


@pytest.mark.ngspice
@pytest.mark.slow
def test_doc_numbers_are_the_demo_summary(benchmark_design, benchmark_compensation):
    from shuntcircuit.design.report import summary_dict

    summary = summary_dict(benchmark_design)
    compensated = summary_dict(benchmark_compensation)  # `shuntcircuit compensate`: the numbers of SCHED
    wrong = []
    for doc, text, path, rule in NUMBERS:
        number = render(lookup(compensated if path[: len(SCHED)] == SCHED else summary, path), rule)
        if not has_number(normalised(text), number):
            wrong.append(f"{doc}: {text!r} should show {number} ({'/'.join(map(str, path))}, {rule})")
    assert not wrong, "\n".join(wrong)
