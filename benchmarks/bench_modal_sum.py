"""The modal sum of the plate source matrix: the library's (term by term near resonance, convergent series far
from it, real arithmetic) against the plain complex sum over every mode, side by side in one run.

On the benchmark's six patches with modes to 100 kHz (the design job's modal plate), for three grids: the log
grid a Nyquist check starts from (4000 points, 1 Hz .. 1 MHz), a linear grid across the plate's resonances (2000
points, 100 Hz .. 100 kHz), and a shifted axis (``s = -sigma + j omega``, as the decay-rate margin uses). Prints
the time per frequency of each, their ratio, and the largest relative difference per frequency (the library's
error bound is 1.4e-12 of the part summed by series; the reference itself carries about 1e-14 of rounding).
Run with one BLAS thread::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_modal_sum.py
"""

from __future__ import annotations

import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")


def main() -> None:
    import numpy as np

    from shuntcircuit.config import benchmark_config
    from shuntcircuit.design.targets import compute_targets
    from shuntcircuit.stability.nyquist_matrix import plate_source_matrix

    cfg = benchmark_config()
    tg = compute_targets(cfg)
    src = plate_source_matrix(cfg.plate, list(tg.patches), f_cut=1e5, **tg.patch_values())
    b, z = src.basis, src.zeta
    psi = b.psi
    O = (psi[:, :, None] * psi[:, None, :]).reshape(psi.shape[0], -1) / b.mass

    def reference(s, chunk=256):
        out = []
        for i in range(0, s.size, chunk):
            ss = s[i : i + chunk]
            a = 1.0 / (ss[:, None] ** 2 + 2.0 * z * b.omega[None, :] * ss[:, None] + b.omega[None, :] ** 2)
            out.append((a @ O).reshape(-1, b.n_patches, b.n_patches))
        return np.concatenate(out)

    grids = {
        "log 1 Hz..1 MHz, 4000": 2j * np.pi * np.geomspace(1.0, 1e6, 4000),
        "linear 100 Hz..100 kHz, 2000": 2j * np.pi * np.linspace(100.0, 1e5, 2000),
        "shifted axis (sigma 0.1 1/s), log, 2000": -0.1 + 2j * np.pi * np.geomspace(1.0, 1e6, 2000),
    }
    src._compliance(np.array([2j * np.pi * 7.77]))  # the block sums, once per basis
    print(f"{b.n_plate} + {b.n_residual} modes, {b.n_patches} patches")
    print(f"{'grid':42s} {'library (ms/f)':>15s} {'reference (ms/f)':>17s} {'ratio':>7s} {'max rel. diff':>14s}")
    for name, s in grids.items():
        t = time.perf_counter()
        S = src._compliance(s)
        t_lib = time.perf_counter() - t
        t = time.perf_counter()
        ref = reference(s)
        t_ref = time.perf_counter() - t
        rel = float(np.max(np.abs(S - ref).max(axis=(1, 2)) / np.abs(ref).max(axis=(1, 2))))
        print(f"{name:42s} {1e3 * t_lib / s.size:15.4f} {1e3 * t_ref / s.size:17.4f} {t_ref / t_lib:7.2f} {rel:14.2e}")


if __name__ == "__main__":
    main()
