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

# fmt: off
NUMBERS = [
    # ---- README.md: the results table ----------------------------------------------------------------------
    (README, "| f(MOF = 2), bottom of the band | 194.6 Hz |", ("f_mof2_hz",), ".1f"),
    (README, "0.29 % RMS relative error", (*FIT, "rms_relative_error"), "100*.2f"),
    (README, "99.8 % of the ideal absorbed power", (*FIT, "efficiency"), "100*.1f"),
    (README, "grows at 1.9e+04 1/s near 6.2 kHz", (*FIT, "verdict_blocked_loop", "unstable", 0, "growth_rate"), ".1e"),
    (README, "grows at 1.9e+04 1/s near 6.2 kHz", (*FIT, "verdict_blocked_loop", "unstable", 0, "frequency_hz"),
     "1e-3*.1f"),
    (README, "| Cn -113.2 nF, R 6.83 kohm |", (*VALUES, "Cn"), "1e9*.1f"),
    (README, "| Cn -113.2 nF, R 6.83 kohm |", (*VALUES, "R"), "1e-3*.2f"),
    (README, "| 35 % (28.3 % at the worst drift within +/-5 %) |", (*REC, "fraction_of_eq6_db"), "100*.0f"),
    (README, "| 35 % (28.3 % at the worst drift within +/-5 %) |", (*FIXED, "worst"), "100*.1f"),
    (README, "| 35 % (28.3 % at the worst drift within +/-5 %) |", ("inputs", "stability", "drift"), "100*.0f"),
    (README, "averaged over a linear frequency grid from 194.6 Hz to 3 kHz", ("fit_band_hz", 0), ".1f"),
    (README, "averaged over a linear frequency grid from 194.6 Hz to 3 kHz", ("fit_band_hz", 1), "1e-3*.0f"),
    (README, "(the log-frequency mean gives 23.9 %)", (*BANDS, "means", "log", "asymptotic", "fraction"), "100*.1f"),
    (README, "| -8.99 % .. +inf |", ("modal_built", "drift_range", 0), "100*+.2f"),
    (README, "loss factor 0.005 below 50 Hz", ("inputs", "stability", "plate_loss_floor"), ".3f"),
    (README, "loss factor 0.005 below 50 Hz", ("inputs", "band", "f_min"), ".0f"),
    (README, "TL072 at +/-15 V", (*BUILT, "opamp", "supply_V"), ".0f"),
    (README, "GBW x/ 2; leak 1 Mohm .. open |", ("inputs", "stability", "gbw_spread"), ".0f"),
    (README, "GBW x/ 2; leak 1 Mohm .. open |", ("modal_built", "models", 1, "leak_ohm"), "1e-6*.0f"),
    (README, "| x10.90: 1.24 V peak against a 13.5 V swing |", (*HEADROOM, "headroom"), ".2f"),
    (README, "| x10.90: 1.24 V peak against a 13.5 V swing |", (*U1, "v_peak_V"), ".2f"),
    (README, "| x10.90: 1.24 V peak against a 13.5 V swing |", (*U1, "swing_V"), ".1f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 10.90 mm/s |",
     (*HEADROOM, "excitation", "velocity_rms_m_s"), "1e3*.0f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 10.90 mm/s |",
     (*HEADROOM, "excitation", "band_hz", 0), ".1f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 10.90 mm/s |",
     (*HEADROOM, "excitation", "crest_factor"), ".0f"),
    (README, "| 1 mm/s band-rms plate velocity over 194.6 Hz .. 3 kHz, crest factor 4; clipping from 10.90 mm/s |",
     (*HEADROOM, "clipping_level", "velocity_rms_m_s"), "1e3*.2f"),
    (README, "ten trim states reach 80.5 % at the worst drift, short of the 90 % goal", (*SCHED, "worst"), "100*.1f"),
    (README, "ten trim states reach 80.5 % at the worst drift, short of the 90 % goal", (*P1, "candidates", "goal"),
     "100*.0f"),
    # ---- docs/results.md -------------------------------------------------------------------------------------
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
    (RESULTS, "in the blocked loop it grows at 1.9e+04 1/s near 6.2 kHz",
     (*FIT, "verdict_blocked_loop", "unstable", 0, "growth_rate"), ".1e"),
    (RESULTS, "in the blocked loop it grows at 1.9e+04 1/s near 6.2 kHz",
     (*FIT, "verdict_blocked_loop", "unstable", 0, "frequency_hz"), "1e-3*.1f"),
    (RESULTS, "with all six patches at 2.8e+04 1/s near 5.5 kHz", ("coupled_fitted", "unstable", 0, "growth_rate"),
     ".1e"),
    (RESULTS, "with all six patches at 2.8e+04 1/s near 5.5 kHz", ("coupled_fitted", "unstable", 0, "frequency_hz"),
     "1e-3*.1f"),
    (RESULTS, "(99.6 % of the Eq. (6) reduction) holds only if it were stable", (*FIT, "fraction_of_eq6_db"),
     "100*.1f"),
    # 3. the recommended fixed shunt
    (RESULTS, "the modal plate (modes to 100 kHz,", ("modal_recommended", "host", r"modes to (\d+) Hz"), "1e-3*.0f"),
    (RESULTS, "a DC path: -333 kohm across its negative", (*VALUES, "Rn"), "1e-3*.0f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Cn"), "1e9*.1f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Rn"), "1e-3*.0f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Ro"), "1e-3*.2f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Lo1"), ".2f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Co"), "1e9*.1f"),
    (RESULTS, "Cn -108.8 nF, Rn -333 kohm, Ro 2.81 kohm, Lo1 2.88 H, Co -42.2 nF, Lo2 0.110 H. It gives",
     (*VALUES, "Lo2"), ".3f"),
    (RESULTS, "**71 % of the Eq. (6) reduction in dB** (mean absorbed-power efficiency 77.9 %; 5.9 % RMS",
     (*REC, "fraction_of_eq6_db"), "100*.0f"),
    (RESULTS, "**71 % of the Eq. (6) reduction in dB** (mean absorbed-power efficiency 77.9 %; 5.9 % RMS",
     (*REC, "efficiency"), "100*.1f"),
    (RESULTS, "**71 % of the Eq. (6) reduction in dB** (mean absorbed-power efficiency 77.9 %; 5.9 % RMS",
     (*REC, "rms_relative_error"), "100*.1f"),
    (RESULTS, "f(MOF = 2) = 194.6 Hz to 3 kHz, with all six patches so shunted (N = 6 in Eq. 6)", ("fit_band_hz", 0),
     ".1f"),
    (RESULTS, "f(MOF = 2) = 194.6 Hz to 3 kHz, with all six patches so shunted (N = 6 in Eq. 6)", (*BANDS, "n_patches"),
     ".0f"),
    (RESULTS, "mean of the same dB gives 56.5 %", (*BANDS, "means", "log", "asymptotic", "fraction"), "100*.1f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "ratio", "asymptotic", 0),
     "100*.1f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "bands", "nominal_hz", 0),
     ".0f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "ratio", "asymptotic", 8),
     "100*.1f"),
    (RESULTS, "from 13.6 % in the 200 Hz band to 86.8 % in the 1250 Hz band", (*BANDS, "bands", "nominal_hz", 8),
     ".0f"),
    (RESULTS, "linear-frequency mean of the same shunt is 71.1 %", (*BANDS, "headline", "fraction"), "100*.1f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", 0, 1), "100*.1f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", 0, 0),
     "100*+.0f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", -1, 1),
     "100*.1f"),
    (RESULTS, "the same shunt gives 62.5 % at -5 % drift and 75.9 % at +5 %", (*FIXED, "fractions", -1, 0),
     "100*+.0f"),
    (RESULTS, "(70.8 % on the compensation stage's grid), and over +/-5 % it falls to 63 %", (*FIXED, "nominal"),
     "100*.1f"),
    (RESULTS, "(70.8 % on the compensation stage's grid), and over +/-5 % it falls to 63 %", (*FIXED, "worst"),
     "100*.0f"),
    (RESULTS, "the parallel NC + R 35 %", (*P1, "candidates", "candidates", 0, "fraction_of_eq6"), "100*.0f"),
    (RESULTS, "the series NC + R (58 %)", (*P1, "candidates", "candidates", 1, "fraction_of_eq6"), "100*.0f"),
    (RESULTS, "the pole-constrained Eq. (38) (81 %)", (*P1, "candidates", "candidates", 2, "fraction_of_eq6"),
     "100*.0f"),
    # 3. model spread table
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     (MV, DEFAULT, "values", "Cp"), "1e9*.1f"),
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     ("modal_recommended", "drift_range", 0), "100*+.2f"),
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     ("modal_recommended", "drift_range", 1), "100*+.2f"),
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     (MV, DEFAULT, "check", "drift_range", 0), "100*+.2f"),
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     (MV, DEFAULT, "check", "drift_range", 1), "100*+.2f"),
    (RESULTS, "| mid-plane arm, membrane (default) | 124.6 nF | -9.39 % .. +5.36 % (-9.57 % .. +8.07 %) | 71 % |",
     (MV, DEFAULT, "check", "fraction_of_eq6"), "100*.0f"),
    *[
        (RESULTS, row, path, rule)
        for name, row in (
            (SURFACE, "| surface arm, membrane | 124.6 nF | -9.12 % .. +7.88 % (-9.25 % .. +10.05 %) | 63 % |"),
            (MID_NO, "| mid-plane arm, no membrane | 119.6 nF | -5.83 % .. +7.63 % (-6.00 % .. +10.99 %) | 72 % |"),
            (SURFACE_NO, "| surface arm, no membrane | 119.6 nF | -5.43 % .. +10.60 % (-5.61 % .. +13.33 %) | 64 % |"),
        )
        for path, rule in (
            ((MV, name, "values", "Cp"), "1e9*.1f"),
            ((MV, name, "modal_check", "drift_range", 0), "100*+.2f"),
            ((MV, name, "modal_check", "drift_range", 1), "100*+.2f"),
            ((MV, name, "check", "drift_range", 0), "100*+.2f"),
            ((MV, name, "check", "drift_range", 1), "100*+.2f"),
            ((MV, name, "check", "fraction_of_eq6"), "100*.0f"),
        )
    ],
    (RESULTS, "at the worst point, 62.5 % of the default model's Eq. (6) reduction, and 51.3-59.5 %", (*FIXED, "worst"),
     "100*.1f"),
    (RESULTS, "at the worst point, 62.5 % of the default model's Eq. (6) reduction, and 51.3-59.5 %",
     (*FIXED, "worst_if_the_patch_follows", SURFACE_NO, "worst"), "100*.1f"),
    (RESULTS, "at the worst point, 62.5 % of the default model's Eq. (6) reduction, and 51.3-59.5 %",
     (*FIXED, "worst_if_the_patch_follows", MID_NO, "worst"), "100*.1f"),
    (RESULTS, "(surface arm, membrane 55.0 %; mid-plane arm, no membrane 59.5 %; surface arm, no membrane 51.3 %;",
     (*FIXED, "worst_if_the_patch_follows", SURFACE, "worst"), "100*.1f"),
    (RESULTS, "(surface arm, membrane 55.0 %; mid-plane arm, no membrane 59.5 %; surface arm, no membrane 51.3 %;",
     (*FIXED, "worst_if_the_patch_follows", MID_NO, "worst"), "100*.1f"),
    (RESULTS, "(surface arm, membrane 55.0 %; mid-plane arm, no membrane 59.5 %; surface arm, no membrane 51.3 %;",
     (*FIXED, "worst_if_the_patch_follows", SURFACE_NO, "worst"), "100*.1f"),
    (RESULTS, "decays faster than 0.1 1/s under all four", ("decay_margin_recommended", "sigma_per_s"), ".1f"),
    # 4. as built
    (RESULTS, "for Cp drift -12.10 % .. +5.39 % with all six patches", ("modal_built", "drift_range", 0), "100*+.2f"),
    (RESULTS, "for Cp drift -12.10 % .. +5.39 % with all six patches", ("modal_built", "drift_range", 1), "100*+.2f"),
    (RESULTS, "GBW 2.6-10.5 MHz, both leak ends", ("modal_built", "models", 0, "opamp", "GBW_Hz"), "1e-6*.1f"),
    (RESULTS, "GBW 2.6-10.5 MHz, both leak ends", ("modal_built", "models", -1, "opamp", "GBW_Hz"), "1e-6*.1f"),
    (RESULTS, "and -12.39 % .. +8.07 % on one patch", (*BUILT, "as_built", "drift_range", 0), "100*+.2f"),
    (RESULTS, "and -12.39 % .. +8.07 % on one patch", (*BUILT, "as_built", "drift_range", 1), "100*+.2f"),
    (RESULTS, "surface arm -12.34 % .. +10.05 %", (*BUILT, "as_built_model_variants", SURFACE, "drift_range", 0),
     "100*+.2f"),
    (RESULTS, "surface arm -12.34 % .. +10.05 %", (*BUILT, "as_built_model_variants", SURFACE, "drift_range", 1),
     "100*+.2f"),
    (RESULTS, "without membrane -8.73 % .. +11.00 %", (*BUILT, "as_built_model_variants", MID_NO, "drift_range", 0),
     "100*+.2f"),
    (RESULTS, "without membrane -8.73 % .. +11.00 %", (*BUILT, "as_built_model_variants", MID_NO, "drift_range", 1),
     "100*+.2f"),
    (RESULTS, "without membrane -8.66 % .. +13.33 %", (*BUILT, "as_built_model_variants", SURFACE_NO, "drift_range", 0),
     "100*+.2f"),
    (RESULTS, "without membrane -8.66 % .. +13.33 %", (*BUILT, "as_built_model_variants", SURFACE_NO, "drift_range", 1),
     "100*+.2f"),
    (RESULTS, "**Performance**: 71 % of the Eq. (6) reduction as built", (*BUILT, "fraction_of_eq6"), "100*.0f"),
    (RESULTS, "yield 100 % of 40 draws", (*BUILT, "monte_carlo", "yield_fraction"), "100*.0f"),
    (RESULTS, "yield 100 % of 40 draws", (*BUILT, "monte_carlo", "n"), ".0f"),
    (RESULTS, "70.8-71.0 % of the Eq. (6) reduction (5-95 %)", (*BUILT, "monte_carlo", "score_p5"), "100*.1f"),
    (RESULTS, "70.8-71.0 % of the Eq. (6) reduction (5-95 %)", (*BUILT, "monte_carlo", "score_p95"), "100*.1f"),
    (RESULTS, "at 1 mm/s band-rms plate velocity (194.6 Hz .. 3 kHz, crest factor 4)",
     (*HEADROOM, "excitation", "velocity_rms_m_s"), "1e3*.0f"),
    (RESULTS, "at 1 mm/s band-rms plate velocity (194.6 Hz .. 3 kHz, crest factor 4)",
     (*HEADROOM, "excitation", "crest_factor"), ".0f"),
    (RESULTS, "3.69 V against a 13.5 V swing (U2, the Cn NIC), headroom 3.66: clipping from 3.66 mm/s",
     (*U2, "v_peak_V"), ".2f"),
    (RESULTS, "3.69 V against a 13.5 V swing (U2, the Cn NIC), headroom 3.66: clipping from 3.66 mm/s",
     (*U2, "swing_V"), ".1f"),
    (RESULTS, "3.69 V against a 13.5 V swing (U2, the Cn NIC), headroom 3.66: clipping from 3.66 mm/s",
     (*HEADROOM, "headroom"), ".2f"),
    (RESULTS, "3.69 V against a 13.5 V swing (U2, the Cn NIC), headroom 3.66: clipping from 3.66 mm/s",
     (*HEADROOM, "clipping_level", "velocity_rms_m_s"), "1e3*.2f"),
    (RESULTS, "1.36 mA peak (limit 26 mA)", (*U2, "i_peak_A"), "1e3*.2f"),
    (RESULTS, "1.36 mA peak (limit 26 mA)", (*U2, "i_limit_A"), "1e3*.0f"),
    (RESULTS, "Lo1 2.7 H may have up to 1208 ohm series resistance and a self-resonance down to 0.93 kHz",
     (*BUILT, "inductors", 0, "inductance"), ".1f"),
    (RESULTS, "Lo1 2.7 H may have up to 1208 ohm series resistance and a self-resonance down to 0.93 kHz",
     (*BUILT, "inductors", 0, "esr_max"), ".0f"),
    (RESULTS, "Lo1 2.7 H may have up to 1208 ohm series resistance and a self-resonance down to 0.93 kHz",
     (*BUILT, "inductors", 0, "srf_min"), "1e-3*.2f"),
    (RESULTS, "120 mH up to 496 ohm and down to 5.21 kHz", (*BUILT, "inductors", 1, "inductance"), "1e3*.0f"),
    (RESULTS, "120 mH up to 496 ohm and down to 5.21 kHz", (*BUILT, "inductors", 1, "esr_max"), ".0f"),
    (RESULTS, "120 mH up to 496 ohm and down to 5.21 kHz", (*BUILT, "inductors", 1, "srf_min"), "1e-3*.2f"),
    (RESULTS, "on all four netlists of each patch to 4.0e-09", (*P1, "ngspice_vs_model_max_rel_error", "fit_nic"),
     ".1e"),
    (RESULTS, "single-pole built tree to 4.1e-04 over the fit band", (*P1, "ngspice_build_vs_model_max_rel_error"),
     ".1e"),
    # 5. drift compensation
    (RESULTS, "reaches **80.5 % of the Eq. (6) reduction at the worst point", (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "drift** (at -4.14 %; nominal 82.1 %", (*SCHED, "worst_drift"), "100*+.2f"),
    (RESULTS, "drift** (at -4.14 %; nominal 82.1 %", (*SCHED, "nominal"), "100*.1f"),
    (RESULTS, "plate for -5.57 % .. +1.09 %; 82.0 % of the Eq. (6) reduction at unit gain.",
     (*SCHED, "as_built", "modal_check", "drift_range", 0), "100*+.2f"),
    (RESULTS, "plate for -5.57 % .. +1.09 %; 82.0 % of the Eq. (6) reduction at unit gain.",
     (*SCHED, "as_built", "modal_check", "drift_range", 1), "100*+.2f"),
    (RESULTS, "plate for -5.57 % .. +1.09 %; 82.0 % of the Eq. (6) reduction at unit gain.",
     (*SCHED, "as_built", "fraction_of_eq6"), "100*.1f"),
    (RESULTS, "(ten calibrated codes, gains 0.955-1.045)", (*SCHED, "gains", 0), ".3f"),
    (RESULTS, "(ten calibrated codes, gains 0.955-1.045)", (*SCHED, "gains", -1), ".3f"),
    (RESULTS, "schedule reaches 67.9-77.7 % of that variant's",
     (*SCHED, "worst_if_the_patch_follows", SURFACE_NO, "worst"), "100*.1f"),
    (RESULTS, "schedule reaches 67.9-77.7 % of that variant's", (*SCHED, "worst_if_the_patch_follows", MID_NO, "worst"),
     "100*.1f"),
    (RESULTS, "(surface arm, membrane 71.1 %; mid-plane arm, no membrane 77.7 %; surface arm, no membrane 67.9 %;",
     (*SCHED, "worst_if_the_patch_follows", SURFACE, "worst"), "100*.1f"),
    (RESULTS, "(surface arm, membrane 71.1 %; mid-plane arm, no membrane 77.7 %; surface arm, no membrane 67.9 %;",
     (*SCHED, "worst_if_the_patch_follows", MID_NO, "worst"), "100*.1f"),
    (RESULTS, "(surface arm, membrane 71.1 %; mid-plane arm, no membrane 77.7 %; surface arm, no membrane 67.9 %;",
     (*SCHED, "worst_if_the_patch_follows", SURFACE_NO, "worst"), "100*.1f"),
    (RESULTS, "| the job's recommended fixed shunt (`make demo`) | 62.5 % (at -5 %) | 70.8 % |", (*FIXED, "worst"),
     "100*.1f"),
    (RESULTS, "| the job's recommended fixed shunt (`make demo`) | 62.5 % (at -5 %) | 70.8 % |",
     (*FIXED, "worst_drift"), "100*+.0f"),
    (RESULTS, "| the job's recommended fixed shunt (`make demo`) | 62.5 % (at -5 %) | 70.8 % |", (*FIXED, "nominal"),
     "100*.1f"),
    (RESULTS, "(the job, `shuntcircuit compensate`)** | **80.5 %** (at -4.14 %) | 82.1 % |",
     (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "(the job, `shuntcircuit compensate`)** | **80.5 %** (at -4.14 %) | 82.1 % |",
     (*SCHED, "worst_drift"), "100*+.2f"),
    (RESULTS, "(the job, `shuntcircuit compensate`)** | **80.5 %** (at -4.14 %) | 82.1 % |",
     (*SCHED, "nominal"), "100*.1f"),
    (RESULTS, "(10 calibrated codes, gains 0.955-1.045) |", (*SCHED, "gains", 0), ".3f"),
    (RESULTS, "(10 calibrated codes, gains 0.955-1.045) |", (*SCHED, "gains", -1), ".3f"),
    (RESULTS, "tolerance Monte Carlo over states and models 40/40 |", (*SCHED, "built_monte_carlo", "n"), ".0f"),
    (RESULTS, "lifts the worst case from 62.5 % to 80.5 %.", (*FIXED, "worst"), "100*.1f"),
    (RESULTS, "lifts the worst case from 62.5 % to 80.5 %.", (*SCHED, "worst"), "100*.1f"),
    # 7. status
    (RESULTS, "`mechanics/plate.py`; f(MOF = 2) = 194.6 Hz by hand", ("f_mof2_hz",), ".1f"),
    (RESULTS, "benchmark fit 0.29 % RMS (section 2)", (*P1, "fit", "rms_relative_error"), "100*.2f"),
    (RESULTS, "| partly: 80.5 % at the worst drift under the default model, 67.9-77.7 % if the patch follows",
     (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "| partly: 80.5 % at the worst drift under the default model, 67.9-77.7 % if the patch follows",
     (*SCHED, "worst_if_the_patch_follows", SURFACE_NO, "worst"), "100*.1f"),
    (RESULTS, "| partly: 80.5 % at the worst drift under the default model, 67.9-77.7 % if the patch follows",
     (*SCHED, "worst_if_the_patch_follows", MID_NO, "worst"), "100*.1f"),
    (RESULTS, "the job's scheduled design: 80.5 % at the worst point", (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "the best fixed shunt 63 % at the worst drift (docs/stable_designs.md)", (*FIXED, "worst"), "100*.0f"),
    # 9. limits
    (RESULTS, "shunt (71 % nominal, 63 % at the worst drift)", (*REC, "fraction_of_eq6_db"), "100*.0f"),
    (RESULTS, "shunt (71 % nominal, 63 % at the worst drift)", (*FIXED, "worst"), "100*.0f"),
    (RESULTS, "(80.5 % at the worst drift with a 0.25 K sensor;", (*SCHED, "worst"), "100*.1f"),
    (RESULTS, "(80.5 % at the worst drift with a 0.25 K sensor;", (*SCHED, "needs", r"sensor \+/-(\S+) K"), ".2f"),
    (RESULTS, "(-9.44 % .. +7.29 % with the whole patch drifting", (*FIXED, "evidence", 0, r": (\S+) % \.\."),
     "+.2f"),
    (RESULTS, "(-9.44 % .. +7.29 % with the whole patch drifting", (*FIXED, "evidence", 0, r"\.\. (\S+) % \(needs"),
     "+.2f"),
    (RESULTS, "with modes to GBW_max/20, 100 kHz on the benchmark", ("modal_recommended", "host", r"modes to (\d+) Hz"),
     "1e-3*.0f"),
    (RESULTS, "modal plate each state holds +4.71 % below and +0.39 % above beyond its cell", (*SCHED, "budget",
     "room_below"), "100*+.2f"),
    (RESULTS, "modal plate each state holds +4.71 % below and +0.39 % above beyond its cell", (*SCHED, "budget",
     "room_above"), "100*+.2f"),
    (RESULTS, "take 0.119 % of drift over +/-12.5 K", (*SCHED, "budget", "used"), "100*.3f"),
    (RESULTS, "take 0.119 % of drift over +/-12.5 K", (*SCHED, "budget", "span_K"), ".1f"),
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
