"""The files of the design job: the netlists per patch (fit, recommended, as built), the bill of materials,
and their ngspice AC check against the symbolic model. SI units throughout.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from shuntcircuit.config import DesignConfig
from shuntcircuit.design.hardware import failsafe_for, opamp_swing_of
from shuntcircuit.design.results import ShuntChoice, Targets, _quiet


def _cp_origin(config: DesignConfig, name: str) -> str:
    """``"measured"`` when the config gives the patch's blocked capacitance, ``"identified"`` when it names the
    patch's measured admittance, else ``"model"``."""
    spec = next((p for p in config.patches if p.name == name), None)
    if spec is not None and spec.admittance is not None:
        return "identified"
    return "measured" if spec is not None and spec.C_blocked is not None else "model"


def _write_build_files(
    out_dir: Path, b, config: DesignConfig, Cp: float, modal, schedule=(), stem=None, valid: bool = True
) -> dict:
    """The netlist for building (``<stem>_build.cir``, ``stem`` default the patch name) and the bill of materials
    (``<stem>_bom.csv``); with a scheduled compensation (``schedule``: its code table) the code table
    (``<patch>_schedule.csv``) and its parts in the bill of materials. Keys: ``build``, ``bom``, ``schedule``,
    prefixed ``scheduled_`` for the scheduled design's (``stem`` given); ``valid`` False marks the netlist DO NOT
    BUILD whatever its own checks say (e.g. a schedule that is not safe)."""
    stem = b.name if stem is None else stem
    from shuntcircuit.design.bom import write_bom_csv
    from shuntcircuit.spice.writer import format_value, write_netlist

    # a vendor model's line follows the note: keep it within the writer's 400 characters
    note = _build_note(b, config, modal, stem, bool(schedule), valid, room=290 if config.opamp.model_file else 390)
    sub = f"{stem}_build"
    files = {}
    model = {"opamp": "catalogue", "part": b.part}
    check = (
        f"shuntcircuit stability {sub}.cir --cp {format_value(Cp)} (Cp = {format_value(Cp)}F, the patch's "
        f"blocked capacitance on the plate, {_cp_origin(config, b.name)})"
    )
    if config.opamp.model_file is not None:
        from shuntcircuit._io import write_text_atomic
        from shuntcircuit.spice.reader import read_opamp_library

        lib = read_opamp_library(config.opamp.model_file, config.opamp.subckt)
        libname = f"opamp_{lib.subckt}.lib"
        files["opamp_library"] = Path(write_text_atomic(out_dir / libname, lib.text))
        model = {"opamp": "vendor", "part": lib}
        note += (
            f"; op-amps: the vendor model {lib.subckt} ({libname}, .include it first; checked with {b.part} figures)"
        )
        check = f"ngspice with {libname} included (the stability CLI reads the catalogue macro-model only)"
    from shuntcircuit.circuits.nic import NIC
    from shuntcircuit.spice.writer import InputClamp, Supervisor

    # a circuit with NICs gets the latch supervisor, detecting 1 V inside the catalogue part's swing
    # (docs/hardware.md, the latched state), and the op-amp input clamps (a charged patch above the supply);
    # a scheduled one also the fail-safe (a state off: growth); a passive one has nothing to latch
    nics = any(isinstance(x, NIC) for x in b.built.actives())
    swing = opamp_swing_of(b)
    sup = Supervisor(v_detect=swing - 1.0) if nics else None
    clamp = InputClamp(b.supply) if nics else None
    fs = failsafe_for(b) if nics and schedule else None
    path = write_netlist(
        b.built,
        out_dir / f"{sub}.cir",
        sub,
        form="tree",
        supply=b.supply,
        supervisor=sup,
        failsafe=fs,
        input_clamp=clamp,
        generator=netlist_generator(config),
        note=note,
        check=check,
        **model,
    )
    lines = tuple(b.bom)
    if sup is not None:
        import re

        from shuntcircuit.design.bom import clamp_bom_lines, failsafe_bom_lines, supervisor_bom_lines

        orients = [(x.name, getattr(x, "orientation", "scs")) for x in b.built.actives() if isinstance(x, NIC)]
        lines += supervisor_bom_lines(sup, sub, orients)
        pins = re.findall(r"^RIN_(\w+) (\S+) (\S+) ", Path(path).read_text(encoding="ascii"), re.M)
        lines += clamp_bom_lines(clamp, sub, pins)
        if fs is not None:
            lines += failsafe_bom_lines(fs, sub, orients)
    if schedule:
        from shuntcircuit._io import write_text_atomic
        from shuntcircuit.design.schedule import schedule_bom_lines, schedule_csv_text

        comp = config.compensation
        lines += schedule_bom_lines(
            schedule,
            sub,
            comp.sensor_error,
            comp.steps,
            table_file=f"{b.name}_schedule.csv",
            sensor=comp.sensor,
        )
        files["schedule"] = Path(
            write_text_atomic(out_dir / f"{b.name}_schedule.csv", schedule_csv_text(schedule, sub))
        )
    bom = write_bom_csv(lines, out_dir / f"{stem}_bom.csv")
    files = {"build": Path(path), "bom": Path(bom), **files}
    return files if stem == b.name else {("scheduled_" + k if k != "schedule" else k): p for k, p in files.items()}


def _build_note(b, config: DesignConfig, modal, stem: str, scheduled: bool, valid: bool, room: int = 390) -> str:
    """The header note of the netlist for building: the verdict, part, series, leak, drift ranges, fraction and
    headroom (shortened to stay within the writer's line limit), where a schedule's gains are, and the smallest
    leak the circuit holds where the note stays within ``room`` characters."""
    ok = valid and b.stable and (modal is None or modal.stable) and not b.clips
    rng = "none" if b.check.drift_range is None else "({:+.2%}, {:+.2%})".format(*b.check.drift_range)
    mrng = "none" if modal is None or modal.drift_range is None else "({:+.2%}, {:+.2%})".format(*modal.drift_range)
    lo, hi = min(config.hardware.leak_values), max(config.hardware.leak_values)
    verdict = "STABLE AS BUILT" if ok else "NOT STABLE AS BUILT OR CLIPS - DO NOT BUILD"
    part = f"{b.part} +/-{b.supply:g} V" if b.built.actives() else "no op-amp"
    trimmed = ", R2 trimmed" if b.trims else ""
    note = (
        f"For building: {verdict}. {part}, {config.hardware.resistor_series}/"
        f"{config.hardware.capacitor_series} values{trimmed} ({stem}_bom.csv); leak {lo:.3g}..{hi:.3g} ohm; "
        f"stable for Cp drift {rng} (one patch) and {mrng} (all patches, modal plate); {b.fraction:.0%} of Eq. (6)"
        + ("" if not scheduled else " at unit gain")
        + (
            ""
            if b.headroom is None or not b.built.actives()
            else f"; headroom {b.headroom.headroom:.2f} at {b.headroom.excitation.describe()}"
        )
    )
    if len(note) > 300:  # the long form of the level: keep the header line within the writer's limit
        note = note.split("; headroom")[0] + (
            "" if b.headroom is None else f"; headroom {b.headroom.headroom:.2f} at the stated level"
        )
    if scheduled:
        add = f"; scheduled compensation: NIC R2 per temperature state in {b.name}_schedule.csv (these are gain 1)"
        note += add if len(note) + len(add) <= room else f"; R2 per state: {b.name}_schedule.csv"
    if b.leak_limit is not None and math.isfinite(b.leak_limit.bench_minimum) and b.leak_limit.bench_minimum > 0:
        # last and only where it fits: the header keeps room for a vendor model's line, and the BOM's
        # Rleak_min line always has it with the advice
        add = f"; leak >= {b.leak_limit.bench_minimum:.3g} ohm"
        note += add if len(note) + len(add) <= room else ""
    return note


#: the stated knock on the plate: a half-sine force pulse of this impulse (N s; a fingertip tap, 10 g at 1 m/s) ...
IMPACT_IMPULSE = 0.01
#: ... and duration (s) ...
IMPACT_DURATION = 1e-3
#: ... at this point, as fractions of the plate's sides (off every symmetry line: it drives every mode)
IMPACT_POINT = (0.3, 0.37)
#: plate modes kept in the open-circuit run up to this frequency (Hz; the rest lumped into residual modes: the
#: patches' open-circuit voltages within about 8 % of the 3 kHz basis's on the benchmark, docs/hardware.md)
IMPACT_F_OPEN = 1000.0
#: ... and in the runs with the netlists for building (the recovery is the low modes': 94 ms on the rails at
#: 100 Hz and at 500 Hz on the benchmark)
IMPACT_F_BUILT = 100.0
#: bracket of the largest recovered impulse, in units of IMPACT_IMPULSE, and its final ratio (each run 1-10 s of
#: ngspice with six macro-model shunts: two runs when the upper end recovers; a wider bracket bisects further)
IMPACT_BRACKET = (1.0, 2.0)
#: simulated time of each run, s (judged on its last quarter: a 0.02 N s knock on the benchmark is off the rails
#: after 0.25 s, one latch reset on the way)
IMPACT_T_STOP = 0.4
IMPACT_RATIO = 2.0


def _impact_check(targets: Targets, built, files, config: DesignConfig, say) -> list:
    """The stated knock on the plate (:data:`IMPACT_IMPULSE` ...): each patch's open-circuit voltage (all ports
    open), the netlists for building on all patches under it, and the largest impulse they recover from (a
    bisection to a factor :data:`IMPACT_RATIO`): per patch an :class:`~shuntcircuit.design.results.ImpactCheck`
    (None each when some patch has no netlist for building or a vendor model)."""
    from shuntcircuit.design.results import ImpactCheck
    from shuntcircuit.spice import system as S
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    n = len(built)
    plate = config.plate
    pt = (IMPACT_POINT[0] * plate.Lx, IMPACT_POINT[1] * plate.Ly)
    vals = targets.patch_values()
    src = plate_source_matrix(plate, list(targets.patches), f_cut=config.band.f_max, **vals)
    kw = {"Cp": vals["Cp"], "gamma": vals["gamma"], "stiffness": vals["stiffness"]}
    voc = S.open_circuit_voltages(
        plate,
        list(targets.patches),
        IMPACT_IMPULSE,
        IMPACT_DURATION,
        pt,
        0.1,
        basis=S.reduce_basis(src.basis, f_lo=0.0, f_hi=IMPACT_F_OPEN),
        **kw,
    )
    say(
        f"  ngspice impact {IMPACT_IMPULSE:g} N s over {1e3 * IMPACT_DURATION:g} ms at ({pt[0]:.3g}, {pt[1]:.3g}) m, "
        "open circuit: " + ", ".join(f"{nm} {x:.2f} V" for nm, x in zip(targets.names, voc, strict=True))
    )
    if any(b is None or "build" not in fl or "opamp_library" in fl for b, fl in zip(built, files, strict=True)):
        return [ImpactCheck(IMPACT_IMPULSE, IMPACT_DURATION, pt, float(x)) for x in voc]
    shunts = [str(fl["build"]) for fl in files]
    basis = S.reduce_basis(src.basis, f_lo=0.0, f_hi=IMPACT_F_BUILT)
    opts = {"basis": basis, "max_step": 5e-4, **kw}
    res = S.impact_threshold(
        plate,
        list(targets.patches),
        shunts,
        IMPACT_DURATION,
        pt,
        IMPACT_T_STOP,
        j_lo=IMPACT_BRACKET[0] * IMPACT_IMPULSE,
        j_hi=IMPACT_BRACKET[1] * IMPACT_IMPULSE,
        rel_tol=IMPACT_RATIO - 1.0,
        **opts,
    )
    runs = {r.impulse: r for r in res["runs"]}
    stated = runs.get(IMPACT_IMPULSE)
    best = runs.get(res["largest"])
    say(
        f"  ngspice impact with the netlists for building: the stated {IMPACT_IMPULSE:g} N s "
        + ("(not run)" if stated is None else stated.state)
        + f"; largest recovered {res['largest']:.3g} N s"
        + (
            ""
            if res["undecided"] is None
            else f" ({res['undecided']:.3g} N s undecided: not finished or still switching)"
        )
        + ("" if best is None else f", back to normal after {1e3 * best.recovery_time:.0f} ms")
    )
    return [
        ImpactCheck(
            IMPACT_IMPULSE,
            IMPACT_DURATION,
            pt,
            float(voc[i]),
            stated=stated,
            largest=float(res["largest"]),
            bracket=tuple(res["bracket"]),
            undecided=res["undecided"],
            recovery_time=math.nan if best is None else float(best.recovery_time),
            f_modes=IMPACT_F_BUILT,
        )
        for i in range(n)
    ]


def _bench_transients(targets: Targets, built, files, config: DesignConfig, say=None) -> list:
    """Per patch ``(hot plugs, impact)``: the stated knock (:func:`_impact_check`) and the hot plugs of
    :func:`_hot_plugs` at each patch's open-circuit voltage under it (at the supply voltage, the impact None,
    when the knock cannot be simulated: the reason is said)."""
    say = say or _quiet
    if not any(b is not None and b.built.nics() for b in built):
        return [(None, None)] * len(built)
    from shuntcircuit.spice.runner import SpiceError

    try:
        impacts = _impact_check(targets, built, files, config, say)
    except (SpiceError, ValueError, RuntimeError) as exc:  # a check that cannot run must not end the job
        say(f"  ngspice impact not run: {exc}")
        impacts = [None] * len(built)
    voltages = None if impacts[0] is None else [c.open_circuit_voltage for c in impacts]
    plugs = _hot_plugs(targets, built, files, config, say, voltages)
    return list(zip(plugs, impacts, strict=True))


def _hot_plugs(targets: Targets, built, files, config: DesignConfig, say=None, voltages=None) -> list:
    """Per patch: the netlist for building (with its latch supervisor) in an ngspice hot plug of the patch charged
    to ``voltages`` (per patch, V; default the op-amps' supply voltage, the largest an unprotected op-amp input is
    rated for), with no leak and with the smallest leak of the range: a tuple of
    :class:`~shuntcircuit.spice.checks.HotPlug` (None where nothing is built, the circuit has no op-amp (a passive
    shunt: nothing to latch) or the op-amp is a vendor model).
    Identical netlists are simulated once."""
    from shuntcircuit.spice.checks import hot_plug_transient

    say = say or _quiet
    out: list = []
    memo: dict = {}
    lo = min(config.hardware.leak_values)
    for i, (b, fl, Cp) in enumerate(zip(built, files, targets.Cp, strict=True)):
        if b is None or "build" not in fl or "opamp_library" in fl or not b.built.actives():
            out.append(None)
            continue
        v0 = float(b.supply) if voltages is None else float(voltages[i])
        text = Path(fl["build"]).read_text(encoding="ascii")
        body = text.split(f".subckt SHUNT_{b.name}_build", 1)[-1]
        key = (body, float(Cp), v0)
        if key not in memo:
            memo[key] = tuple(
                hot_plug_transient(text, f"SHUNT_{b.name}_build", float(Cp), v0, leak=r)
                for r in ((None,) if lo == math.inf else (None, lo))
            )
        out.append(memo[key])
        say(f"  ngspice {b.name}_build hot plug at {v0:.3g} V: " + ", ".join(h.state for h in memo[key]))
    return out


def _compare_build_netlists(targets: Targets, built, files, say=None) -> list:
    """ngspice AC of each netlist for building (macro-model) against its built tree (single-pole model)."""
    from shuntcircuit.spice.runner import ac_impedance

    say = say or _quiet
    out: list = []
    m = targets.mask
    for b, fl in zip(built, files, strict=True):
        if b is None or "build" not in fl or "opamp_library" in fl:  # a vendor model needs its library included
            out.append(None)
            continue
        Zs = ac_impedance(fl["build"], f"SHUNT_{b.name}_build", targets.f[m])
        Zm = b.built.impedance(targets.f[m])
        out.append(float(np.max(np.abs(Zs - Zm) / np.abs(Zm))))
        say(
            f"  ngspice {b.name}_build ({b.part} macro-model) vs the built tree, fit band: max rel. error {out[-1]:.1e}"
        )
    return out


def compare_with_ngspice(targets: Targets, netlists, say=None) -> tuple[list[dict], list[dict]]:
    """Stage 6: AC sweep of every written netlist in ngspice against its symbolic model and the target.

    Parameters
    ----------
    targets : Targets
        The grid ``f`` (Hz), the fit band and the targets (ohm).
    netlists : sequence of dict
        Per patch, netlist key -> ``(path, subckt name, OnePort)``.
    say : callable, optional
        Called with one progress line per step; None is silent.

    Returns
    -------
    agreement : list of dict
        Per patch, netlist key -> max ``|Z_spice - Z_model| / |Z_model|`` on ``targets.f``.
    vs_target : list of dict
        Per patch, netlist key -> RMS ``|Z_spice - Z_target| / |Z_target|`` over the fit band.
    """
    from shuntcircuit.spice.runner import ac_impedance

    say = say or _quiet
    m = targets.mask
    agreement: list[dict] = [{} for _ in netlists]
    vs_target: list[dict] = [{} for _ in netlists]
    for i, name in enumerate(targets.names):
        for key, (path, subckt, oneport) in netlists[i].items():
            Zs = ac_impedance(path, subckt, targets.f)
            Zm = oneport.impedance(targets.f)
            agreement[i][key] = float(np.max(np.abs(Zs - Zm) / np.abs(Zm)))
            Zt = targets.Z_target[i][m]
            vs_target[i][key] = float(np.sqrt(np.mean(np.abs(Zs[m] - Zt) ** 2 / np.abs(Zt) ** 2)))
        if agreement[i]:
            say(
                f"  ngspice {name}: {len(agreement[i])} netlists, max |Z_spice - Z_model| / |Z_model| = "
                f"{max(agreement[i].values()):.1e}; RMS |Z_spice - Z_target| / |Z_target| over the band: "
                + ", ".join(f"{k} {x:.1%}" for k, x in vs_target[i].items())
            )
    return agreement, vs_target


def _drift_text(choice) -> str:
    if choice.as_built is None:
        return "(not checked)"
    if choice.as_built.drift_range is None:
        return "(none: not stable)"
    lo, hi = choice.as_built.drift_range
    return f"({lo:+.2%}, {hi:+.2%})"


def netlist_generator(config: DesignConfig) -> str:
    """The generator line of the design's netlist headers, ``shuntcircuit design (<config source>)``.

    The source (a path may hold any character) is made one line of printable ASCII, as netlist comments must
    be: non-ASCII characters become ``\\xXX``/``\\uXXXX`` escapes, control characters ``?``, and a long
    path keeps its last 300 characters.

    Parameters
    ----------
    config : DesignConfig
        Its ``source`` is named.

    Returns
    -------
    str
    """
    src = str(config.source).encode("ascii", "backslashreplace").decode("ascii")
    src = "".join(ch if 32 <= ord(ch) < 127 else "?" for ch in src)
    if len(src) > 300:
        src = "..." + src[-297:]
    return f"shuntcircuit design ({src})"


def _write_patch_netlists(
    out_dir: Path,
    name: str,
    fitted: ShuntChoice,
    rec: ShuntChoice | None,
    coupled_fitted,
    config: DesignConfig,
    Cp: float,
    modal=None,
) -> dict:
    """Write the fitted design (labelled when unstable) and the recommended one; each note ends with the
    patch's blocked capacitance and the command that checks the file on it.

    Returns key -> (path, subckt name, one-port)."""
    from shuntcircuit.spice.writer import format_value, write_netlist

    out = {}
    opamp = config.opamp.model
    gen = netlist_generator(config)
    ok = fitted.stable and coupled_fitted.stable
    status = (
        "STABLE"
        if ok
        else f"NOT STABLE (blocked loop: {fitted.verdict.status}, coupled plate: "
        f"{coupled_fitted.status}) - FOR STUDY ONLY, DO NOT BUILD"
    )
    jobs = [("fit", fitted, f"{name}_fit", f"Eq. (38) least-squares fit (paper method). Stability: {status}")]
    d = 100 * config.stability.required_drift
    if rec is not None:
        jobs.append(
            (
                "recommended",
                rec,
                name,
                f"Recommended stable design: {rec.label}; ideal op-amps, all patches on the coupled plate: stable at "
                f"Cp -{d:g}/0/+{d:g} %, leak {min(config.hardware.leak_values):.3g} ohm..none; as built (NICs, ideal "
                f"and single-pole op-amps A0 {config.opamp.A0:g}, GBW {config.opamp.GBW:g} Hz x/ "
                f"{config.stability.gbw_spread:g}, same leaks): stable for Cp drift {_drift_text(rec)} (one patch)"
                + (
                    ""
                    if modal is None or modal.drift_range is None
                    else f" and {'({:+.2%}, {:+.2%})'.format(*modal.drift_range)} (all patches, modal plate)"
                )
                + f"; blocked-loop max Re(s) {rec.realised_verdict.max_real:.4g} 1/s",
            )
        )
    for key, choice, sub, note in jobs:
        if len(note) > 390:  # a header line holds at most 400 characters: drop the least needed clause
            note = note.rsplit("; blocked-loop", 1)[0]
        for form in ("nic", "passive"):
            suffix = "" if form == "nic" else "_passive"
            kw = {"A0": config.opamp.A0, "GBW": config.opamp.GBW} if (form == "nic" and opamp == "single-pole") else {}
            path = write_netlist(
                choice.oneport,
                out_dir / f"{sub}{suffix}.cir",
                sub,
                form=form,
                opamp=opamp if form == "nic" else "ideal",
                generator=gen,
                note=note,
                check=f"shuntcircuit stability {sub}{suffix}.cir --cp {format_value(Cp)} (Cp = {format_value(Cp)}F, "
                f"the patch's blocked capacitance on the plate, {_cp_origin(config, name)})",
                **kw,
            )
            out[f"{key}_{form}"] = (path, f"SHUNT_{sub}", choice.oneport)
    return out
