"""Eq. (38) designed as built: a global search over the five values whose cost keeps a clearance from the
stability slab for every op-amp model, leak and electromechanical model variant (infinite plate and, given a
modal source, every eigenvalue branch of the modal plate), then the exact argument-principle verification of
the best feasible points. SI units. See ``docs/stable_designs.md``.
"""

from __future__ import annotations

import math

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.circuits.oneport import C, OnePort, R
from shuntcircuit.circuits.topologies import NO_LEAK, eq38, with_leak
from shuntcircuit.config import OpampOptions, StabilityOptions
from shuntcircuit.design.host import HostModel, _ratio_db, efficiency
from shuntcircuit.stability.as_built import _realised, modal_as_built_check, opamp_models
from shuntcircuit.stability.nyquist import check_drift_model

#: Eq. (38) search box of :func:`robust_design` (absolute values; signs Cn < 0, Co < 0, the rest > 0), in
#: units of the host: capacitances in Cp, Ro in 1 / (omega_lo Cp), inductances in 1 / (omega_lo^2 Cp)
EQ38_BOX = {"Cn": (0.80, 0.995), "Ro": (0.01, 10.0), "Lo1": (1e-3, 10.0), "Co": (0.008, 0.5), "Lo2": (1e-6, 1.0)}


EQ38_SIGNS = {"Cn": -1.0, "Ro": 1.0, "Lo1": 1.0, "Co": -1.0, "Lo2": 1.0}


#: grid (Hz) of the slab clearance inside the search (the verdict uses the adaptive Nyquist grid)
ROBUST_GRID = (1e-2, 1e9, 1500)


#: candidates of the search verified on the modal plate before giving up (each ~2 s with 12 000 modes)
MODAL_TRIES = 4


def _eq38_as_built(vals: dict, A0: float, GBW: float, R1: float = 10e3, R2: float = 10e3) -> OnePort:
    """Eq. (38) with ``Cn < 0``, ``Co < 0`` (and ``Rn < 0`` when in ``vals``) realised as
    :func:`shuntcircuit.circuits.realise` does it (Fig. 13: NIC U1 on ``|Co|`` last in the series branch,
    open-circuit stable; NIC U2 on ``|Cn|`` (``| |Rn|``), short-circuit stable), single-pole op-amps
    ``(A0, GBW)``, without realise's tree search (for inner loops)."""
    from shuntcircuit.circuits.nic import NIC
    from shuntcircuit.circuits.oneport import L

    branch = (
        (R(vals["Ro"], "Ro") | L(vals["Lo1"], "Lo1"))
        + L(vals["Lo2"], "Lo2")
        + NIC(C(-vals["Co"], "Co"), R1=R1, R2=R2, name="U1", A0=A0, GBW=GBW, orientation="ocs")
    )
    zn = C(-vals["Cn"], "Cn") if vals.get("Rn") is None else C(-vals["Cn"], "Cn") | R(-vals["Rn"], "Rn")
    return branch | NIC(zn, R1=R1, R2=R2, name="U2", A0=A0, GBW=GBW, orientation="scs")


def _slab_violation(Phi: np.ndarray, phi_0: complex, phi_inf: float, D: float, eps: float) -> float:
    """How far ``Phi = (Y_s + Y_sh) / (j omega Cp)`` comes into the forbidden set: the real segment
    ``[-D, D]`` widened by ``eps`` (a loop zero crosses the ``j omega`` axis at drift ``delta`` exactly where
    ``Phi = -delta``), plus the DC and high-frequency limits. Zero when the drift range covers
    ``[-D - eps, D + eps]`` on the grid; continuous in the shunt's values (a penalty for the search)."""
    d = np.abs(Phi - np.clip(Phi.real, -D, D))
    out = float(np.sum(np.maximum(eps - d, 0.0)))
    out += max(0.0, D + eps - phi_inf)
    if abs(phi_0.imag) < 1e-3:  # a real DC limit (charge-conserving shunt)
        out += max(0.0, D + eps - abs(phi_0.real))
    return out


def robust_design(
    host: HostModel,
    *,
    drift: float = StabilityOptions.drift,
    margin: float = StabilityOptions.drift_margin,
    clearance: float = 0.004,
    A0: float = OpampOptions.A0,
    GBW: float = OpampOptions.GBW,
    spread: float = StabilityOptions.gbw_spread,
    start: dict | None = None,
    seed=0,
    popsize: int = 8,
    maxiter: int = 40,
    polish_iter: int = 600,
    modal_source=None,
    dc_resistance: float | None = None,
    leak=NO_LEAK,
    variants=(),
    modal_check=None,
    drift_model: str | None = None,
) -> OnePort:
    """Eq. (38) designed *as built*: the best band-averaged dB reduction with NICs on single-pole op-amps
    ``(A0, GBW)``, stable for every op-amp model of :func:`opamp_models` ``(A0, GBW, spread)`` and every drift of
    ``Cp`` in ``[-drift, drift]`` (verified by :func:`as_built_check` and :func:`modal_as_built_check`).

    The constraint is the exact crossing criterion of :func:`shuntcircuit.stability.nyquist.drift_crossings` on
    the host's undamped infinite plate: ``Phi = (Y_s + Y_sh) / (j omega Cp)`` keeps ``clearance`` from the real
    segment ``[-drift, drift]`` (its DC and high-frequency limits too), so that no loop zero reaches the ``j omega``
    axis for any drift in it; the feasible points are verified exactly (winding number, drift range covering
    ``drift + margin``, every model and leak). With ``modal_source`` the clearance holds on every eigenvalue branch
    of the modal plate too, with ``variants`` on each variant's host (:class:`_RobustProblem`; search: :func:`_search`).

    Parameters
    ----------
    host : HostModel
    drift, margin, clearance : float
        Relative drift of ``Cp`` to survive (>= 0), the extra drift the verified range must cover (>= 0) and the
        distance kept from the segment in the search (> 0, >= ``margin``).
    A0, GBW, spread : float
        Op-amp DC gain, gain-bandwidth product (Hz) and GBW spread factor (>= 1) of :func:`opamp_models`.
    start : dict, optional
        Eq. (38) values ``Cn``, ``Co`` (F), ``Ro`` (ohm), ``Lo1``, ``Lo2`` (H) joining the initial population.
    seed, popsize, maxiter, polish_iter : int
        Seed (or a ``numpy.random.Generator``), population multiplier and generations of the differential
        evolution, iterations of the polish (>= 1).
    modal_source, modal_check : PlateSourceMatrix, callable, optional
        All patches on the modal plate (blocked capacitance ``host.Cp``), each to carry this shunt, and the exact
        verdict there, ``modal_check(shunt) -> bool`` (default :func:`modal_as_built_check` on ``modal_source``).
    dc_resistance : float, optional
        Magnitude (ohm) of the DC path ``Rn = -dc_resistance`` (:func:`~shuntcircuit.circuits.topologies.eq38`).
    leak : sequence of float
        Leak resistances (ohm, ``inf``: none) of every verification (the penalty runs without: a leak of >= 1e6
        ohm moves the band's loop zeros by under 1 % above 160 Hz on a 100 nF patch; the verification decides).
    variants : sequence of (str, HostModel, PlateSourceMatrix or None)
        Other electromechanical models of the patch (with all patches' modal source under each, or None): the
        penalty and verification hold on each (drift relative to its own ``Cp``); the objective stays ``host``'s.
    drift_model : {"cb", "whole", "both"}, optional
        How the patch drifts: the slab of ``Phi`` (blocked capacitance alone), of ``Psi = (Y_s + Y_sh) / Y_s`` (the
        whole patch: ``Y_s -> (1 + delta) Y_s``; on the modal plate ``1 + Y_sh / eig Y_s``), or both, in the penalty
        and the verification; default the ``modal_source``'s ``drift_model`` ("cb" without one).

    Returns
    -------
    OnePort
        The ideal-valued Eq. (38) one-port (F, ohm, H).

    Raises
    ------
    ValueError
        On a negative ``drift`` or ``margin``, ``clearance`` not > 0 or below ``margin``, an iteration count below
        1, or a ``modal_source`` with another blocked capacitance.
    RuntimeError
        When no feasible point is found.
    FloatingPointError
        When a verification meets a NaN (an error, not a refusal).
    """
    drift, margin, clearance, iterations, Rn = _checked_settings(
        drift, margin, clearance, (popsize, maxiter, polish_iter), dc_resistance
    )
    if drift_model is None:
        drift_model = getattr(modal_source, "drift_model", "cb")
    prob = _RobustProblem(
        host, drift, margin, clearance, (A0, GBW, spread), modal_source, Rn, tuple(leak), variants,
        check_drift_model(drift_model),
    )  # fmt: skip
    prob.modal_check = modal_check
    x = _search(prob, start, seed, *iterations)
    if x is None:
        raise RuntimeError(
            "no Eq. (38) design is stable as built for every op-amp model and drift in the box"
            + _floor_note(modal_source)
        )
    return prob.build(x)


def _floor_note(modal_source) -> str:
    """Why a lightly damped plate below the band can rule Eq. (38) out ("" without a loss floor)."""
    zs = getattr(modal_source, "zetas", None)
    f_fl = (getattr(modal_source, "options", None) or {}).get("f_floor")
    if zs is None or f_fl is None or not float(np.min(zs)) < float(modal_source.zeta):
        return ""
    return (
        f" with the plate's modes below {f_fl:g} Hz at loss factor {2.0 * float(np.min(zs)):.3g} "
        "([uncertainty] plate_loss_factor): an Eq. (38) shunt's negative DC conductance, which holds its DC root "
        "against the leak, feeds them (docs/stability.md, section 6b)"
    )


def _checked_settings(drift, margin, clearance, iterations, dc_resistance) -> tuple:
    """The validated ``drift``, ``margin``, ``clearance``, ``(popsize, maxiter, polish_iter)`` and ``Rn`` (None:
    no DC path) of :func:`robust_design`."""
    drift = v.nonnegative("drift", drift)
    margin = v.nonnegative("margin", margin)
    clearance = v.positive("clearance", clearance)
    if not clearance >= margin:
        raise ValueError(f"clearance must be >= margin; got clearance={clearance!r}, margin={margin!r}")
    popsize, maxiter, polish_iter = (int(x) for x in iterations)
    for name, val in (("popsize", popsize), ("maxiter", maxiter), ("polish_iter", polish_iter)):
        if val < 1:
            raise ValueError(f"{name} must be an integer >= 1; got {val}")
    Rn = None if dc_resistance is None else -v.positive("dc_resistance", dc_resistance, "ohm")
    return drift, margin, clearance, (popsize, maxiter, polish_iter), Rn


def _search(prob: _RobustProblem, start: dict | None, seed, popsize: int, maxiter: int, polish_iter: int):
    """Differential evolution (``scipy``, ``start`` in the initial population, ``seed`` an int or a
    ``numpy.random.Generator``) over log-values in :data:`EQ38_BOX`, then Nelder-Mead from its best verified point:
    the best point that passes the exact checks (None: none did)."""
    from scipy.optimize import differential_evolution, minimize

    bounds = [(math.log(EQ38_BOX[k][0]), math.log(EQ38_BOX[k][1])) for k in prob.keys]
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    init = rng.uniform([b[0] for b in bounds], [b[1] for b in bounds], size=(popsize * len(prob.keys), len(prob.keys)))
    if start is not None:
        init[0] = [math.log(min(max(abs(start[k]) / prob.unit[k], EQ38_BOX[k][0]), EQ38_BOX[k][1])) for k in prob.keys]
    # the verdicts (best_verified) run with numpy's warnings on: a NaN there raises FloatingPointError (the
    # checks refuse it), which propagates: a point that cannot be checked is an error, not a refused point
    differential_evolution(prob.cost, bounds, init=init, maxiter=maxiter, tol=1e-8, polish=False, rng=rng)
    # the modal-plate check (seconds) runs on the polished answer first; the DE points are its fallback
    de_feasible = list(prob.feasible)
    x = prob.best_verified(modal=False)
    if x is not None:
        x_de = x
        prob.feasible.clear()
        prob.cost(x)  # the verified point is a candidate of the polish too
        opts = {"maxiter": polish_iter, "xatol": 1e-7, "fatol": 1e-8}
        minimize(prob.cost, x, method="Nelder-Mead", options=opts)
        x = prob.best_verified()
        if x is None and prob.modal_source is not None:  # none of the polish passed: the DE's best that does
            prob.feasible[:] = de_feasible
            x = prob.best_verified()
        elif x is None:  # more than 50 better points, none verified: keep the verified one
            x = x_de
    return x


class _RobustProblem:
    """The search problem of :func:`robust_design`: the penalised cost over log-values in :data:`EQ38_BOX`
    (slab clearance on the infinite plate and, with ``modal_source``, on every eigenvalue branch of the modal
    plate) and the exact verification of the feasible points it collects.

    On the modal plate, with one shunt ``Y_sh`` on every patch, the drift crossings are where an eigenvalue of
    ``Y_s / (j omega Cp)`` plus ``Y_sh / (j omega Cp)`` is real, so the eigenvalues of the source matrix are
    computed once on a grid that resolves the plate's resonances (ratio ``1 + zeta/3`` from half the first plate
    mode, at most 100 Hz, to 50 kHz) and each eigenvalue branch is held off the segment."""

    def __init__(
        self,
        host: HostModel,
        drift,
        margin,
        clearance,
        opamp,
        modal_source,
        Rn=None,
        leak=NO_LEAK,
        variants=(),
        drift_model: str = "cb",
    ):
        A0, GBW, spread = opamp
        self.drift_model = drift_model
        self.slabs = {"cb": (False,), "whole": (True,), "both": (False, True)}[drift_model]
        self.Rn, self.leak = Rn, tuple(leak)
        self.host, self.drift, self.margin, self.clearance = host, drift, margin, clearance
        self.A0, self.GBW, self.spread = A0, GBW, spread
        self.models = opamp_models(A0, GBW, spread)
        self.nominal = (float(A0), float(GBW))
        self.keys = tuple(EQ38_BOX)
        w0 = 2.0 * math.pi * float(host.f[0])
        Cp = host.Cp
        self.unit = {"Cn": Cp, "Co": Cp, "Ro": 1.0 / (w0 * Cp), "Lo1": 1.0 / (w0**2 * Cp), "Lo2": 1.0 / (w0**2 * Cp)}
        self.fg = np.geomspace(*ROBUST_GRID[:2], int(ROBUST_GRID[2]))
        self.sg = 2j * np.pi * self.fg
        self.modal_source = modal_source
        self.fm = self.sm = None
        if modal_source is not None:
            zeta = max(float(getattr(modal_source, "zeta", 0.0)), 1e-4)
            # from below the first plate mode: with a DC path the net DC conductance acts on the lowest modes
            f_lo = min(100.0, 0.5 * float(host.plate.natural_frequencies(1, 1)))
            self.fm = np.geomspace(f_lo, 5e4, int(math.log(5e4 / f_lo) / math.log1p(zeta / 3.0)) + 1)
            f_fl = (getattr(modal_source, "options", None) or {}).get("f_floor")
            z_lo = max(float(np.min(getattr(modal_source, "zetas", zeta))), 1e-4)
            if f_fl is not None and z_lo < zeta and f_fl > f_lo:  # the lightly damped modes below the band
                lo = np.geomspace(f_lo, f_fl, int(math.log(f_fl / f_lo) / math.log1p(z_lo / 2.0)) + 1)
                self.fm = np.concatenate([lo, self.fm[self.fm > f_fl * (1.0 + z_lo / 2.0)]])
            self.sm = 2j * np.pi * self.fm
        self.f_all = self.fg if self.fm is None else np.concatenate([self.fg, self.fm])
        # the host and every model variant: (name, host, source on fg, Cp, modal eigenvalues on fm or None)
        self.hosts = [self._prepared("default", host, modal_source)]
        self.hosts += [self._prepared(name, h, ms) for name, h, ms in variants]
        self.variants = [(name, h, ms) for name, h, ms in variants]
        self.feasible: list = []  # slab-feasible points (cost, x); the answer is the best one that passes verified()

    def _prepared(self, name, host, modal_source):
        Cp = host.Cp
        lam = None
        if modal_source is not None:
            if self.fm is None:
                raise ValueError(f"model variant {name}: a modal source needs the default model's modal source too")
            Cb = np.asarray(modal_source.Cp, dtype=float)
            if not np.allclose(Cb, Cp, rtol=1e-9):
                raise ValueError(
                    f"modal_source must hold patches with the host's blocked capacitance {Cp:.6g} F; got {Cb}"
                )
            lam = np.linalg.eigvals(np.asarray(modal_source(self.fm))) / (self.sm[:, None] * Cp)
        return (name, host, host.nyquist_source()(self.fg), Cp, lam)

    def _slab_penalty(self, Phi, lam_term, whole: bool, Ysg, Cp, lam, Ytm) -> float:
        """The slab penalty of one drift model: ``Phi`` on the search grid (its DC and 1 GHz limits), and on
        every eigenvalue branch of the modal plate (``lam``: those of ``Y_s / (s Cp)``; ``whole``: of ``Y_s^-1 F``,
        ``1 + Y_sh / eig Y_s``)."""
        pen = _slab_violation(Phi, Phi[0], float(Phi[-1].real), self.drift, self.clearance)
        if lam is not None:  # every eigenvalue branch of the modal plate
            Pm = 1.0 + Ytm[:, None] / (lam * (self.sm * Cp)[:, None]) if whole else lam + lam_term[:, None]
            d = np.abs(Pm - np.clip(Pm.real, -self.drift, self.drift))
            pen += float(np.sum(np.maximum(self.clearance - d, 0.0)))
        return pen

    def values(self, x) -> dict:
        vals = {k: EQ38_SIGNS[k] * self.unit[k] * math.exp(xi) for k, xi in zip(self.keys, x, strict=True)}
        return vals if self.Rn is None else {**vals, "Rn": self.Rn}

    def build(self, x) -> OnePort:
        return eq38(**self.values(x))

    @staticmethod
    def built(sh, m):
        return sh if m[0] is None else _realised(sh, m)  # ideal NICs: the same admittance

    def built_fast(self, x, m):  # what realise() builds for these signs (checked in tests), 80 times faster
        if m[0] is None:
            return self.build(x)
        return _eq38_as_built(self.values(x), A0=m[0], GBW=m[1])

    def cost(self, x) -> float:
        with np.errstate(all="ignore"):  # extreme trial values overflow: penalised below, never a verdict
            return self._cost(x)

    def _penalty(self, t) -> float:
        # both grids in one walk of the tree (elementwise arithmetic: the same values as two walks)
        n = self.fg.size
        Y_all = t.admittance(self.f_all)
        Yt, Ytm = Y_all[:n], (None if self.fm is None else Y_all[n:])
        pen = 0.0
        for _, _, Ysg, Cp, lam in self.hosts:
            for whole in self.slabs:
                Phi = (Ysg + Yt) / (Ysg if whole else self.sg * Cp)
                if not np.all(np.isfinite(Phi)):
                    return math.inf
                # 1 GHz stands for infinity here (three decades above the op-amps); the verdict is exact
                lam_term = None if (lam is None or whole) else Ytm / (self.sm * Cp)
                pen += self._slab_penalty(Phi, lam_term, whole, Ysg, Cp, lam, Ytm)
        return pen

    def _cost(self, x) -> float:
        try:
            pen = 0.0
            for m in self.models:
                p = self._penalty(self.built_fast(x, m))
                if math.isinf(p):
                    return 10.0
                pen += p
        except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError):
            return 10.0
        if pen > 0.0:
            return 2.0 + pen
        val = -_ratio_db(self.host, efficiency(self.host, self.built_fast(x, self.nominal))) / self.host.eq6_db
        self.feasible.append((val, np.array(x, dtype=float)))
        return val

    def verified(self, x) -> bool:
        """Winding number (nominal stability) and the exact drift range, every op-amp model and leak, on the
        host and every model variant."""
        from shuntcircuit.stability.nyquist import nyquist_check

        sh = self.build(x)
        return all(
            nyquist_check(
                h.nyquist_source(),
                with_leak(self.built(sh, m), r_leak),
                1e9,
                Cp=h.Cp,
                n_points=1500,
                drift_model=self.drift_model,
            ).stable_for(self.drift, self.margin)  # fmt: skip
            for _, h, _, _, _ in self.hosts
            for m in self.models
            for r_leak in self.leak
        )

    def verified_modal(self, x) -> bool:
        """The same with every patch on the modal plate (its winding is not in the penalty), the host's model
        (the variants' modal checks are the caller's ``accept``: they cost seconds each)."""
        if getattr(self, "modal_check", None) is not None:
            return bool(self.modal_check(self.build(x)))
        return modal_as_built_check(
            self.host.plate,
            None,
            self.build(x),
            drift=self.drift,
            margin=self.margin,
            A0=self.A0,
            GBW=self.GBW,
            spread=self.spread,
            source=self.modal_source,
            leak=self.leak,
        ).stable

    def best_verified(self, modal: bool = True):
        """The best feasible point that passes the exact checks (None if none of the best 50 does); ``modal``:
        the modal-plate check too (when there is a modal source)."""
        self.feasible.sort(key=lambda e: e[0])
        tries = 0
        for k, (_, x) in enumerate(self.feasible[:50]):
            if self.verified(x):
                if modal and self.modal_source is not None:
                    if tries == MODAL_TRIES:
                        return None
                    tries += 1
                    if not self.verified_modal(x):
                        continue
                del self.feasible[:k]
                return x
        return None
