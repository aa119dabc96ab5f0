"""Time of one ~2000-point AC sweep of the Table 1 P1 shunt (nic form, ideal op-amps), measured side by side:

* ``ac_impedance(..., runner="pyspice")``: our API (netlist screening, testbench, sweep planning, leak removal);
* bare PySpice ``NgSpiceShared`` on the same testbench deck (load, ``ac``, read the vector, clean up);
* ``ac_impedance(..., runner="batch")``: ``ngspice -b`` with a binary rawfile (process start included);
* our API on ``np.geomspace(10, 1e4, 2000)`` (666.3 points per decade: three ``ac dec`` runs), and on 2000
  random frequencies (mostly two-point ``ac lin`` runs), for reference.

Goal: our API within 2x of bare PySpice.   Run: python benchmarks/bench_spice.py [--repeat N]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from shuntcircuit.circuits import eq38
from shuntcircuit.spice.runner import ac_impedance, log_grid, shared_ngspice, sweep_plan
from shuntcircuit.spice.writer import PAPER_TABLE1, ac_testbench, write_netlist


def bare_pyspice(ns, deck: str, command: str) -> np.ndarray:
    """What a user would write with PySpice's shared backend alone."""
    ns.load_circuit(deck)
    ns.exec_command(command)
    name = ns.last_plot
    out = np.array(ns.plot(None, name)["a"].to_waveform())  # PySpice's public vector API
    ns.exec_command(f"destroy {name}")
    ns.remove_circuit()
    return out


def timeit(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=60)
    args = ap.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        path = write_netlist(eq38(**PAPER_TABLE1["P1"]), Path(tmp) / "P1.cir", "P1", form="nic")
        f = log_grid(10.0, 10e3, 667)  # 2002 points, one 'ac dec 667 10 10000'
        ((command, _),) = sweep_plan(f)
        deck = ac_testbench(path, "SHUNT_P1")
        ns = shared_ngspice()  # start the library once, outside the timings (~20-35 ms)

        z_ours = ac_impedance(path, "SHUNT_P1", f)
        v_bare = bare_pyspice(ns, deck, command)
        z_bare = 1 / (1 / v_bare - 1e-12)
        agree = float(np.max(np.abs(z_ours / z_bare - 1)))

        # alternate the two call by call, so that load changes on a shared machine hit both alike
        tb, to = [], []
        for _ in range(args.repeat):
            tb.append(timeit(lambda: bare_pyspice(ns, deck, command), 1))
            to.append(timeit(lambda: ac_impedance(path, "SHUNT_P1", f), 1))
        t_bare, t_ours = statistics.median(tb), statistics.median(to)
        t_batch = timeit(lambda: ac_impedance(path, "SHUNT_P1", f, runner="batch"), max(3, args.repeat // 5))
        f_geo = np.geomspace(10.0, 10e3, 2000)  # 666.33 points per decade: no single ngspice sweep
        t_geo = timeit(lambda: ac_impedance(path, "SHUNT_P1", f_geo), args.repeat)
        f_rnd = np.random.default_rng(0).uniform(10.0, 10e3, 2000)
        t_rnd = timeit(lambda: ac_impedance(path, "SHUNT_P1", f_rnd), 3)

    print(f"AC sweep of Table 1 P1 (nic form), {f.size} points, '{command}', median of {args.repeat}:")
    print(f"  bare PySpice NgSpiceShared      {1e3 * t_bare:8.2f} ms")
    print(
        f"  ac_impedance(runner='pyspice')  {1e3 * t_ours:8.2f} ms   ratio to bare: {t_ours / t_bare:.2f}"
        f"  (goal <= 2)   max |Z_ours/Z_bare - 1| = {agree:.1e}"
    )
    print(f"  ac_impedance(runner='batch')    {1e3 * t_batch:8.2f} ms   ratio to bare: {t_batch / t_bare:.2f}")
    print(f"  ac_impedance, np.geomspace(10, 1e4, 2000) ({len(sweep_plan(f_geo))} sweeps)  {1e3 * t_geo:8.2f} ms")
    print(f"  ac_impedance, 2000 random frequencies ({len(sweep_plan(np.sort(f_rnd)))} sweeps)  {1e3 * t_rnd:8.2f} ms")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
