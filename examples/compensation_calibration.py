"""A study: can an in-situ calibration of the trim schedule against the shunted patch's own oscillation onset
remove the electromechanical model's spread, so that a schedule designed for the default model holds (and keeps
its performance) whichever model variant the real patch follows?

Procedure modelled: at the calibration temperature (drift 0) the controller selects its state; the technician
raises that state's NIC gain (the potentiometer) until the shunted patch oscillates, code ``g_on``. The model
predicts the onset ``g_on,model`` (the gain at which the state's lower stable drift edge reaches 0, nominal op-amp,
no leak); every gain of the table is then multiplied by ``r = g_on / g_on,model``. The real patch is played by each
model variant in turn (its own electromechanics, drifting through the same temperature model).

For each variant: the measured ratio ``r``, every state's exact stable interval on the variant (every op-amp model
and leak of the job; the schedule judged with the sensor step plus margin), and the worst and nominal fraction of
the Eq. (6) reduction under the variant (its own Eq. 6) over +/-drift, for the default-model design (calibrated and
not) and for the variant-aware design the job makes. One patch on the infinite plate (the job's own state check);
the onset is read to the potentiometer's resolution plus the sensor error, and the schedule is checked at both
ends of that reading error.

``--identified``: instead, the best the schedule can do if the patch's model is known: for each variant, the
scheduled design made for that variant alone (its electromechanics, all six patches on the modal plate with its
values in the search and in every state's check), its worst and nominal fraction of that variant's Eq. (6).

Usage::

    python examples/compensation_calibration.py [--states K] [--identified]

Takes about five minutes on two cores (two designs, then four variants x a few dozen exact checks).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

from shuntcircuit.config import benchmark_config
from shuntcircuit.design import compensation as cm
from shuntcircuit.design import drift_host as dhost
from shuntcircuit.design import schedule as sch
from shuntcircuit.design.targets import compute_targets
from shuntcircuit.stability.as_built import modal_as_built_check, modal_cutoff
from shuntcircuit.stability.nyquist_matrix import plate_source_matrix


def _values(vals: dict, g: float) -> dict:
    """Patch values of a whole patch drifted to ``g = 1 + delta`` (``C_b``, ``gamma^2`` by ``g``)."""
    return {
        "Cp": [x * g for x in vals["Cp"]],
        "gamma": [x * math.sqrt(g) for x in vals["gamma"]],
        "stiffness": list(vals["stiffness"]),
    }


def modal_check(cfg, st, src0, patches, vals, shunt, need, nominal_only=False):
    """All patches with ``shunt`` on the modal plate at the patch values ``vals``: the job's exact check."""
    src = plate_source_matrix(cfg.plate, list(patches), f_cut=None, basis=src0.basis, **vals)
    return modal_as_built_check(
        cfg.plate,
        None,
        shunt,
        drift=need,
        margin=0.0 if nominal_only else st.margin,
        A0=st.A0,
        GBW=st.GBW,
        spread=1.0 if nominal_only else st.spread,
        source=src,
        leak=(math.inf,) if nominal_only else st.leak,
    )


def onsets(cfg, st, src0, patches, vals, base, g0, tol=2e-5) -> tuple[float, float]:
    """The NIC gains between which the six shunted patches at drift 0 (values ``vals``) are stable, nominal op-amp,
    no leak: a potentiometer stepped down and up from ``g0`` at drift 0 until the plate oscillates (too little
    negative capacitance at one end, too much at the other)."""

    def stable(g):
        chk = modal_check(cfg, st, src0, patches, vals, sch.ideal_state(base, g), 0.0, nominal_only=True)
        return chk.stable and chk.drift_range is not None and chk.drift_range[0] < 0 < chk.drift_range[1]

    if not stable(g0):  # the real patch's window lies elsewhere: find a stable gain first (a coarse scan)
        scan = [g0 * (1 + 0.0025 * j * sgn) for j in range(1, 41) for sgn in (-1, 1)]
        g0 = next((g for g in scan if stable(g)), None)
        if g0 is None:
            raise RuntimeError("no stable gain within +/-10 % of the state's at drift 0 on these patch values")
    out = []
    for far in (g0 * 0.9, g0 * 1.1):
        a, b = g0, far  # a stable, b not
        if stable(b):
            raise RuntimeError(f"no onset between gains {g0:.4f} and {far:.4f}")
        while abs(b - a) > tol:
            m = 0.5 * (a + b)
            if stable(m):
                a = m
            else:
                b = m
        out.append(0.5 * (a + b))
    return out[0], out[1]


def evaluate(cfg, st, src0, patches, vals, dh_true, res, plan, ratio, opts) -> dict:
    """The schedule of ``res`` with its gains times ``ratio`` on the real patches ``vals`` (drifting with
    ``dh_true``): every state on the modal plate over its cell widened by the sensor step (every op-amp model and
    leak), and the fraction of Eq. (6) of one patch (``dh_true``) over each cell."""
    D = opts.drift
    fr, bad, room = [], [], math.inf
    for k, ((a, b), g) in enumerate(zip(plan.selections, res.gains, strict=True)):
        lo, hi = max(-D, a - plan.step), min(D, b + plan.step)
        need = max((1 + hi) / g - 1, 1 - (1 + lo) / g)  # about the drift g - 1 the state was designed for
        chk = modal_check(cfg, st, src0, patches, _values(vals, g), sch.ideal_state(res.nominal_shunt, g * ratio), need)
        if not chk.stable:
            bad.append(k)
        else:
            room = min(room, -chk.drift_range[0] - need, chk.drift_range[1] - need)
        tree = dhost.realised_state(res.nominal_shunt, st.nominal, g * ratio, R1=st.R1, R2=st.R2)
        for d in dhost.drift_grid(lo, hi, opts.n_eval):
            fr.append((float(d), dhost.fraction_of_eq6(dh_true.host(float(d)), tree)))
    worst = min(fr, key=lambda x: x[1])
    return {"bad": bad, "room": room, "worst": worst[1], "at": worst[0]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--states", type=int, default=None, help="trim states (default: the config's)")
    ap.add_argument("--identified", action="store_true", help="design for each variant as if it were known")
    args = ap.parse_args(argv)
    cfg = benchmark_config()
    if args.states is not None:
        cfg = dataclasses.replace(cfg, compensation=dataclasses.replace(cfg.compensation, states=args.states))
    opts = cfg.compensation
    t0 = time.perf_counter()
    tg = compute_targets(cfg)
    dh = dhost.DriftingHost.from_targets(cfg, tg, 0)
    f_cut = modal_cutoff(cfg.opamp.GBW * cfg.stability.gbw_spread)
    src0 = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=f_cut, **tg.patch_values())
    truth = [("default", dh, tg.patch_values())]
    for (name, ems), (_, vals) in zip(tg.variants, tg.variant_values(), strict=True):
        truth.append((name, dataclasses.replace(dh, electromechanics=ems[0]), vals))
    st0 = dhost.AsBuiltSettings.from_config(cfg, modal_source=src0)
    if args.identified:
        for name, dh_true, vals in truth:
            src = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=None, basis=src0.basis, **vals)
            r = cm.compensate(dh_true, opts, dhost.AsBuiltSettings.from_config(cfg, modal_source=src))
            chk = sch.modal_state_checks(r, dh_true, opts, st0, src, tg.patches, values=vals)
            bad = [k for k, _, c in chk if not c.stable]
            print(
                f"{name} known: {r.name}, worst {r.worst:.2%} (at {r.worst_drift:+.2%}), nominal {r.nominal:.2%}; "
                f"schedule {'safe' if r.stable else 'NOT safe'}; every state on the modal plate: "
                + ("stable" if not bad else f"NOT stable {bad}")
                + f" ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
        return 0
    vsrc = {n: plate_source_matrix(cfg.plate, list(tg.patches), f_cut=None, basis=src0.basis, **v) for n, _, v in truth}
    st_var = dataclasses.replace(st0, variants=tuple((n, d.host(0.0), vsrc[n]) for n, d, _ in truth[1:]))
    designs = {}
    for label, st in (("default-model design", st0), ("variant-aware design", st_var)):
        r = cm.compensate(dh, opts, st)
        designs[label] = r
        print(
            f"{label}: {r.name}, worst {r.worst:.2%} (at {r.worst_drift:+.2%}), nominal {r.nominal:.2%}, "
            f"stable {r.stable} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    res0, resv = designs["default-model design"], designs["variant-aware design"]
    plan = sch.schedule_plan(len(res0.gains), opts.drift, sch.schedule_step(dh, opts), opts.steps)
    k0 = next(i for i, (a, b) in enumerate(plan.selections) if a - 1e-12 <= 0.0 <= b + 1e-12)
    lo_m, hi_m = onsets(cfg, st0, src0, tg.patches, tg.patch_values(), res0.nominal_shunt, res0.gains[k0])
    # reading error of the onsets: one potentiometer code plus the drift of the sensor error at calibration
    read = plan.resolution + plan.step
    print(
        f"state {k0} (gain {res0.gains[k0]:.5f}) is stable at drift 0 for gains {lo_m:.5f} .. {hi_m:.5f} on the "
        f"default model; reading error +/-{read:.3%} ({time.perf_counter() - t0:.0f} s)",
        flush=True,
    )
    for name, dh_true, vals in truth:
        lo_t, hi_t = onsets(cfg, st0, src0, tg.patches, vals, res0.nominal_shunt, res0.gains[k0])
        r = (lo_t + hi_t) / (lo_m + hi_m)  # the measured window's centre against the model's
        print(f"{name}: stable for gains {lo_t:.5f} .. {hi_t:.5f}; ratio of the centres {r:.5f}", flush=True)
        cases = [("as designed", res0, plan, 1.0), ("calibrated", res0, plan, r)]
        cases += [
            ("calibrated, read low", res0, plan, r * (1 - read)),
            ("calibrated, read high", res0, plan, r * (1 + read)),
        ]
        cases.append(("variant-aware design", resv, plan, 1.0))
        for label, res, pl, ratio in cases:
            e = evaluate(cfg, st0, src0, tg.patches, vals, dh_true, res, pl, ratio, opts)
            verdict = "all states stable" if not e["bad"] else f"UNSTABLE states {e['bad']}"
            room = "" if e["bad"] else f", least room {e['room']:+.2%}"
            print(
                f"{name}: {label}: {verdict}{room} | worst {e['worst']:.2%} (at "
                f"{e['at']:+.2%}) ({time.perf_counter() - t0:.0f} s)",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
