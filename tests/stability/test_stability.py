"""Loop poles and verdicts against closed forms, Routh-Hurwitz boundaries and a second method (MNA).

Expected numbers come from closed forms (quadratic roots, first-order poles), from Routh-Hurwitz
conditions derived in docs/stability.md, or from an independent computation (state-space eigenvalues,
the MNA pencil); never from a value the code printed.
"""

import math
from dataclasses import dataclass

import numpy as np
import pytest
from _helpers import CN, CP, TABLE1  # Table 1, Cn = -92.68 nF = -1.02 Cp

from shuntcircuit._poly import scaled_roots
from shuntcircuit.circuits import C, L, R, eq38
from shuntcircuit.circuits.nic import NIC
from shuntcircuit.stability import assess as sa
from shuntcircuit.stability import loop as st
from shuntcircuit.stability.loop import Branch


def _assert_same_poles(a, b, rtol):
    """Every pole of a has a distinct partner in b within rtol (order-free)."""
    a, b = list(np.asarray(a, complex)), list(np.asarray(b, complex))
    assert len(a) == len(b)
    for x in a:
        j = int(np.argmin([abs(x - y) for y in b]))
        assert abs(x - b[j]) <= rtol * abs(x), (x, b)
        b.pop(j)


def _nonzero(p):
    p = np.asarray(p)
    return np.sort_complex(p[np.abs(p) > 1e-3])


# --- closed forms ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["rational", "mna"])
def test_series_rlc_on_cp_matches_quadratic(method):
    r, l, c = 100.0, 0.1, 100e-9
    cs = CP * c / (CP + c)  # Cp and C in series around the loop
    wd = math.sqrt(1 / (l * cs) - (r / (2 * l)) ** 2)
    expected = np.sort_complex(np.array([-r / (2 * l) - 1j * wd, -r / (2 * l) + 1j * wd]))
    p = st.loop_poles(R(r) + L(l) + C(c), CP, method=method)
    # the third pole is the conserved loop charge at s = 0
    assert p.size == 3
    assert np.sum(np.abs(p) < 1e-6) == 1
    np.testing.assert_allclose(_nonzero(p), expected, rtol=1e-10)
    # the conserved charge makes it marginal, not stable: nothing holds the loop's DC charge
    v = sa.assess(R(r) + L(l) + C(c), CP)
    assert not v.stable and v.status == "marginal"
    assert "s = 0" in v.summary
    assert v.max_real == pytest.approx(-r / (2 * l), rel=1e-9)


def test_leak_discharges_a_positive_dc_capacitance():
    # series R L C on Cp with a leak G across the patch: (s Cp + G)(s^2 L C + s R C + 1) + s C = 0; the net DC
    # capacitance is Cp > 0, so the leak turns the pole at 0 into a decay
    r, l, c, g = 100.0, 0.1, 100e-9, 1e-7
    expected = np.roots(np.polymul([CP, g], [l * c, r * c, 1.0]) + np.array([0.0, 0.0, c, 0.0]))
    v = sa.assess(R(r) + L(l) + C(c), CP, leak=(math.inf, 1 / g))
    assert v.status == "marginal"  # the no-leak end of the range keeps its pole at s = 0
    v = sa.assess(R(r) + L(l) + C(c), CP, leak=(1 / g,))
    assert v.stable
    _assert_same_poles(v.poles, expected, 1e-8)
    assert max(expected.real) < 0


@pytest.mark.parametrize("g", [1e-9, 1e-7])
def test_leak_pole_of_a_net_negative_dc_capacitance(g):
    # series NC + R, |Cn| > Cp: the blocked loop's net DC capacitance C_dc = Cp + Cn < 0. A leak G across the
    # patch: s^2 Cp R Cn + s (Cp + G R Cn + Cn) + G = 0, one real root near +G / |C_dc| (product of roots < 0)
    rr, cn = 1e3, -1.5 * CP
    roots = np.roots([CP * rr * cn, CP + g * rr * cn + cn, g])
    grow = float(roots.real.max())
    assert grow == pytest.approx(g / abs(CP + cn), rel=1e-3)
    v = sa.assess(C(cn) + R(rr), CP, leak=(1 / g,))
    assert v.status == "unstable"
    assert v.unstable[0].frequency == 0.0
    assert v.unstable[0].growth_rate == pytest.approx(grow, rel=1e-8)
    # a negative DC resistance across the negative capacitor (R + (Cn | -Rdc), Y(0) = 1 / (R - Rdc)) with
    # |Y(0)| > G makes the net DC conductance negative too: the root -G_dc / C_dc goes to the left half-plane
    rdc = rr + 1 / (3 * g)
    v = sa.assess(R(rr) + (C(cn) | R(-rdc)), CP, leak=(math.inf, 1 / g))
    assert v.stable, v.summary
    g_dc = 1 / (rr - rdc)
    slow = sorted(v.evidence["blocked_loop@leak=inf"]["poles"], key=abs)[0]
    assert slow.real == pytest.approx(-g_dc / (CP + cn), rel=1e-3)


@pytest.mark.parametrize("ratio, stable", [(0.98, True), (0.999, True), (1.001, False), (1.02, False)])
def test_parallel_nc_with_r_boundary(ratio, stable):
    rr = 10e3
    cn = -ratio * CP
    expected = -1.0 / (rr * (CP + cn))  # the single real pole
    p = st.loop_poles(C(cn) | R(rr), CP)
    np.testing.assert_allclose(p, [expected], rtol=1e-9)
    np.testing.assert_allclose(st.loop_poles(C(cn) | R(rr), CP, method="mna"), [expected], rtol=1e-9)
    v = sa.assess(C(cn) | R(rr), CP)
    assert v.stable is stable
    if not stable:
        assert v.status == "unstable"
        assert len(v.unstable) == 1
        assert v.unstable[0].frequency == 0.0
        assert v.unstable[0].growth_rate == pytest.approx(expected, rel=1e-9)
        assert "UNSTABLE" in v.summary


@pytest.mark.parametrize("ratio, stable", [(0.98, False), (1.02, True), (1.5, True)])
def test_series_nc_with_r_boundary(ratio, stable):
    # stable iff 1/Cp + 1/Cn > 0 with Cn < 0, i.e. |Cn| > Cp
    rr = 1e3
    cn = -ratio * CP
    cs = 1.0 / (1.0 / CP + 1.0 / cn)
    p = st.loop_poles(C(cn) + R(rr), CP)
    np.testing.assert_allclose(_nonzero(p), [-1.0 / (rr * cs)], rtol=1e-9)
    # without a DC path the loop charge is conserved: a pole at s = 0, marginal at best
    v = sa.assess(C(cn) + R(rr), CP)
    assert v.status == ("marginal" if stable else "unstable")


def test_lossless_lc_is_marginal_not_stable():
    v = sa.assess(L(0.1), CP)
    assert v.status == "marginal" and not v.stable
    np.testing.assert_allclose(np.abs(v.poles), 1 / math.sqrt(0.1 * CP), rtol=1e-10)


def test_margin_requirement():
    sh = C(-0.5 * CP) | R(10e3)
    pole = -1 / (10e3 * 0.5 * CP)
    assert sa.assess(sh, CP, decay_margin=0.5 * abs(pole)).stable
    v = sa.assess(sh, CP, decay_margin=2 * abs(pole))
    assert not v.stable and v.status == "marginal"


def test_cancelled_common_factor_is_not_a_pole():
    # R || R || C written twice: no spurious roots from the unreduced rational function
    sh = (R(2e3) | C(10e-9)) + (R(2e3) | C(10e-9))
    # independent: the series pair equals R 4k || C 5 nF, whose loop pole on Cp is -1/(4k (Cp + 5n))
    expected = -1.0 / (4e3 * (CP + 5e-9))
    p = st.loop_poles(sh, CP)
    np.testing.assert_allclose(p, [expected], rtol=1e-9)


# --- the paper's Table 1 design -----------------------------------------------------------------------
@pytest.mark.parametrize("name", sorted(TABLE1))
def test_table1_designs_are_unstable(name):
    ro, lo1, co, lo2 = TABLE1[name]
    sh = eq38(ro, lo1, co, lo2, CN)
    assert CN == pytest.approx(-1.02 * CP, rel=1e-3)
    v = sa.assess(sh, CP)
    assert v.status == "unstable" and not v.stable
    assert len(v.unstable) == 1
    u = v.unstable[0]
    # independent estimate: above ~1 kHz Lo1 is open, Co is large, so the loop is (Cp + Cn) - Lo2 - Ro:
    # an RLC loop with L < 0 and C < 0, i.e. negative damping: growth Ro / (2 |Lo2|),
    # frequency 1 / (2 pi sqrt(Lo2 Ceff)), Ceff = series of (Cp + Cn) and Co
    ceff = 1.0 / (1.0 / (CP + CN) + 1.0 / co)
    assert u.growth_rate == pytest.approx(ro / (2 * abs(lo2)), rel=0.01)
    assert u.frequency == pytest.approx(1 / (2 * math.pi * math.sqrt(lo2 * ceff)), rel=0.02)
    # the MNA pencil (second method) agrees
    assert v.evidence["blocked_loop_mna"]["agrees_with_rational"]


def test_table1_unstable_even_with_cn_smaller_than_cp():
    # Lo2 < 0 alone makes the loop unstable: with Cp + Cn > 0 the high-frequency loop
    # (Cp + Cn) Lo2 s^2 + (Cp + Cn) Ro s + 1 has coefficients of both signs -> a real RHP root
    ro, lo1, co, lo2 = TABLE1["P1"]
    cn = -0.98 * CP
    v = sa.assess(eq38(ro, lo1, co, lo2, cn), CP)
    assert v.status == "unstable"
    a, b = (CP + cn) * lo2, (CP + cn) * ro
    approx = max(np.roots([a, b, 1.0]).real)
    assert approx > 0
    assert v.unstable[0].frequency == 0.0
    assert v.unstable[0].growth_rate == pytest.approx(approx, rel=0.03)


# --- coupled check asked for but failed -> never "stable" ----------------------------------------------
def test_coupled_check_requested_but_failed_is_not_stable():
    # the blocked loop alone is stable; the coupled model refuses the (bogus) plate and patch
    v = sa.assess(C(-0.5 * CP) | R(10e3), CP, plate=object(), patches=[object()])
    assert v.evidence["blocked_loop"]["status"] == "stable"
    assert not v.stable and v.status == "unconfirmed"
    assert v.evidence["coupled"]["ran"] is False and "PatchGeometry" in v.evidence["coupled"]["reason"]
    assert "failed" in v.summary


def test_plate_without_patches_is_an_error():
    with pytest.raises(ValueError, match="plate and patches"):
        sa.assess(R(1.0), CP, plate=object())


@pytest.mark.parametrize("bad", [0.0, -1e-9, math.inf, math.nan])
def test_bad_cp(bad):
    with pytest.raises(ValueError, match="Cp"):
        st.loop_poles(R(1e3), bad)


def test_verdict_is_frozen_and_jsonable():
    import json

    v = sa.assess(eq38(*TABLE1["P1"], CN), CP)
    with pytest.raises(AttributeError):
        v.stable = True  # type: ignore[misc]
    with pytest.raises(ValueError):
        v.poles[0] = 0
    d = json.loads(json.dumps(v.to_dict(), allow_nan=False))
    assert d["status"] == "unstable" and d["unstable"][0]["frequency_hz"] > 0
    # shuntcircuit._io.jsonable: complex as [re, im], +/-inf as strings, NaN as null
    ev = sa.Verdict(
        False, "unconfirmed", -math.inf, 0.0, np.array([1 + 2j]), (), {"x": {"ran": True, "ratio": math.nan}}
    ).to_dict()
    assert ev["max_real"] == "-inf" and ev["poles"] == [[1.0, 2.0]] and ev["evidence"]["x"]["ratio"] is None


# --- NIC orientation with a finite-GBW op-amp ----------------------------------------------------------
def test_nic_orientation_finite_gbw():
    a0, gbw, rr = 1e5, 1e6, 10e3
    tau = a0 / (2 * math.pi * gbw)
    for cn, ideal_stable in ((0.8 * CP, True), (1.02 * CP, False)):
        sh = NIC(C(cn), 1e3, 1e3, A0=a0, GBW=gbw) | R(rr)
        p_rat = st.loop_poles(sh, CP)
        _assert_same_poles(p_rat, st.loop_poles(sh, CP, method="mna"), 1e-8)
        assert bool(p_rat.real.max() < 0) == ideal_stable
        # the same ideal impedance with the op-amp inputs swapped (port on the inverting input):
        # open-circuit-stable port facing a capacitor -> unstable even where the ideal loop is stable
        br = [
            Branch("C", 2, 1, cn),
            Branch("R", 2, 3, 1e3),
            Branch("R", 3, 0, 1e3),
            Branch("OPAMP", 3, 1, a0, (2, 0), tau),
            Branch("R", 1, 0, rr),
            Branch("C", 1, 0, CP),
        ]
        assert st.mna_poles(br, 3).real.max() > 0
    # ideal-pole limit: large GBW -> the slow pole tends to -1/(R (Cp - Cn))
    sh = NIC(C(0.8 * CP), 1e3, 1e3, A0=1e7, GBW=1e9) | R(rr)
    p = st.loop_poles(sh, CP)
    slow = p[np.argmin(np.abs(p))]
    assert slow.real == pytest.approx(-1 / (rr * 0.2 * CP), rel=1e-3)


# --- single-mode patch: Routh-Hurwitz boundaries vs state-space eigenvalues ---------------------------
@dataclass(frozen=True)
class SingleModePatch:
    """One structural mode ``m q'' + c q' + k q - theta V = 0``, charge ``Q = theta q + Cp V`` (docs/stability.md,
    section 3): the Routh-Hurwitz tests' patch."""

    Cp: float
    theta: float
    m: float
    c: float
    k: float

    @property
    def capacitance_blocked(self):
        return self.Cp

    @property
    def capacitance_lowfreq(self):
        return self.Cp + self.theta**2 / self.k


def parallel_nc_state_matrix(patch, Cn, R):
    """Reference route: the state matrix of the patch shunted by ``Cn || R`` (states q, q', V)."""
    Cq = patch.Cp + Cn
    m, c, k, th = patch.m, patch.c, patch.k, patch.theta
    return np.array([[0.0, 1.0, 0.0], [-k / m, -c / m, th / m], [0.0, -th / Cq, -1.0 / (R * Cq)]])


def series_nc_state_matrix(patch, Cn, R):
    """Reference route: the state matrix of the patch shunted by ``Cn + R`` (states q, q', Q, V_n; the conserved
    ``Q + Cn V_n`` gives one eigenvalue at 0)."""
    m, c, k, th, Cs = patch.m, patch.c, patch.k, patch.theta, patch.Cp
    # V = (Q - th q)/Cp ; i = (V - V_n)/R ; Q' = -i ; V_n' = i / Cn ; m q'' = -c q' - k q + th V
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 0] = (-k - th**2 / Cs) / m
    A[1, 1] = -c / m
    A[1, 2] = th / (Cs * m)
    dV = np.array([-th / Cs, 0.0, 1.0 / Cs, 0.0])  # V as a row of the state
    di = (dV - np.array([0.0, 0.0, 0.0, 1.0])) / R
    A[2] = -di
    A[3] = di / Cn
    return A


def single_mode_poles(patch, shunt):
    """Second route for the same poles: roots of ``Y_p(s) + Y_sh(s) = 0``, ``Y_p = s Cp + s theta^2 / (m s^2 + c s
    + k)``, the shunt's from ``loop.admittance_polynomials``."""
    mech = np.array([patch.m, patch.c, patch.k])
    pn = np.polyadd(np.polymul([patch.Cp, 0.0], mech), [patch.theta**2, 0.0])
    yn, yd = st.admittance_polynomials(shunt)
    return np.sort_complex(scaled_roots(np.polyadd(np.polymul(pn, yd), np.polymul(yn, mech)))[0])


def _patch(k2=0.1, f=500.0, zeta=0.01, m=0.01):
    k = m * (2 * math.pi * f) ** 2
    theta = math.sqrt(k2 * k * CP)  # theta^2 / (k Cp) = k2
    return SingleModePatch(Cp=CP, theta=theta, m=m, c=2 * zeta * math.sqrt(k * m), k=k)


def test_single_mode_capacitances():
    p = _patch(k2=0.1)
    assert p.capacitance_blocked == CP
    assert p.capacitance_lowfreq == pytest.approx(1.1 * CP, rel=1e-12)


@pytest.mark.parametrize("ratio, stable", [(0.99, True), (1.01, False), (1.05, False)])
def test_single_mode_parallel_nc_bounded_by_blocked(ratio, stable):
    patch = _patch()
    cn = -ratio * patch.capacitance_blocked
    eig = np.linalg.eigvals(parallel_nc_state_matrix(patch, cn, 5e3))
    assert bool(eig.real.max() < 0) == stable
    poly = single_mode_poles(patch, C(cn) | R(5e3))
    np.testing.assert_allclose(np.sort_complex(poly), np.sort_complex(eig), rtol=1e-8)


@pytest.mark.parametrize("ratio, stable", [(1.05, False), (1.09, False), (1.11, True), (1.3, True)])
def test_single_mode_series_nc_bounded_by_lowfreq(ratio, stable):
    # C_lf = 1.1 Cp: |Cn| between Cp and C_lf passes the blocked test but fails on the host
    patch = _patch()
    cn = -ratio * patch.capacitance_blocked
    eig = np.linalg.eigvals(series_nc_state_matrix(patch, cn, 200.0))
    neutral = np.abs(eig) < 1e-6 * np.abs(eig).max()
    assert neutral.sum() == 1  # conserved charge Q + Cn V_n
    assert bool(eig[~neutral].real.max() < 0) == stable
    blocked = sa.assess(C(cn) + R(200.0), patch.capacitance_blocked)
    assert blocked.status == "marginal" and blocked.max_real < 0  # |Cn| > Cp always here; s = 0: marginal
    poly = single_mode_poles(patch, C(cn) + R(200.0))
    np.testing.assert_allclose(_nonzero(poly), _nonzero(eig), rtol=1e-7)


def test_single_mode_routh_rules_random():
    rng = np.random.default_rng(20261212)
    for _ in range(60):
        k2 = rng.uniform(0.01, 0.5)
        patch = _patch(k2=k2, f=rng.uniform(100, 5000), zeta=rng.uniform(0.001, 0.05))
        rr = 10 ** rng.uniform(1, 5)
        cn = -rng.uniform(0.5, 1.8) * CP
        e_par = np.linalg.eigvals(parallel_nc_state_matrix(patch, cn, rr))
        assert (e_par.real.max() < 0) == (patch.Cp + cn > 0)
        e_ser = np.linalg.eigvals(series_nc_state_matrix(patch, cn, rr))
        e_ser = e_ser[np.abs(e_ser) > 1e-6 * np.abs(e_ser).max()]
        assert (e_ser.real.max() < 0) == (cn + patch.capacitance_lowfreq < 0)


# --- hidden modes ---------------------------------------------------------------------------------------
def test_hidden_unstable_mode_between_parallel_branches():
    # two identical (-R + C) branches in parallel: a circulating current through both branches has loop
    # impedance 2 (-R + 1/(sC)) = 0 -> s = +1/(R C), invisible at the port; the verdict must be unstable
    rr, cc = 1e3, 10e-9
    sh = (R(-rr) + C(cc)) | (R(-rr) + C(cc))
    v = sa.assess(sh, CP)
    assert v.status == "unstable"
    mna = v.evidence["blocked_loop_mna"]["poles"]
    assert np.any(np.isclose(mna, 1 / (rr * cc), rtol=1e-8))


# --- synthetic inductor (GIC) ----------------------------------------------------------------------------
def test_gic_loop_matches_ideal_inductor_and_mna():
    from shuntcircuit.circuits.gic import GIC

    rr, ll = 2.7e3, 3.0
    # ideal GIC: exactly the R + L series loop on Cp
    disc = np.roots([ll * CP, rr * CP, 1.0])
    np.testing.assert_allclose(
        np.sort_complex(st.loop_poles(R(rr) + GIC(ll, 10e3), CP)), np.sort_complex(disc), rtol=1e-9
    )
    # single-pole op-amps: two methods (the GIC's polynomials vs the MNA of the Antoniou topology) agree,
    # the slow pair stays close to the ideal one, and the loop is stable
    sh = R(rr) + GIC(ll, 10e3, A0=1e5, GBW=1e6)
    p_rat = st.loop_poles(sh, CP)
    _assert_same_poles(p_rat, st.loop_poles(sh, CP, method="mna"), 1e-7)
    slow = p_rat[np.argsort(np.abs(p_rat))[:2]]
    _assert_same_poles(slow, disc, 1e-2)
    assert sa.assess(sh, CP).stable


# --- rule check against the coupled plate model (shuntcircuit.stability.coupled) ---------------------------
@pytest.fixture(scope="module")
def bench():
    from shuntcircuit.config import benchmark_config
    from shuntcircuit.stability import coupled

    cfg = benchmark_config()
    pats = cfg.piezo_patches()
    cb = float(coupled.patch_parameters(cfg.plate, pats)[0][0])  # the model's high-frequency capacitance
    clf = float(pats[0].capacitance_bonded(cfg.plate))  # static capacitance on the host
    return cfg.plate, pats, cb, clf


@pytest.mark.parametrize(
    "kind, ratio, stable",
    [("parallel", 0.98, True), ("parallel", 1.02, False), ("series", 0.99, False), ("series", 1.01, True)],
)
def test_coupled_plate_obeys_nc_rules(bench, kind, ratio, stable):
    plate, pats, cb, clf = bench
    assert cb < clf
    sh = C(-ratio * cb) | R(1e3) if kind == "parallel" else C(-ratio * clf) + R(1e3)
    v = sa.assess(sh, cb, plate=plate, patches=pats, coupled_kwargs={"n_modes": 20})
    assert v.evidence["coupled"]["ran"]
    if kind == "parallel":
        assert v.stable is stable, v.summary
    else:
        # no DC path: the conserved charge keeps it marginal at best; |Cn| > C_b: the blocked-loop test alone
        # would have passed it
        assert v.evidence["blocked_loop"]["status"] == "marginal"
        assert v.evidence["coupled"]["status"] == ("marginal" if stable else "unstable")
        assert (v.evidence["coupled"]["max_re"] < 0) is stable


def test_series_nc_dc_path_against_a_leak_destabilises_the_low_plate_modes(bench):
    # the DC path a series NC needs against a 10 Mohm leak (net DC conductance -1/3.3 Mohm, R + (Cn | -Rdc))
    # is, in series form, a negative resistance -1 / (Rdc omega^2 Cn^2): ~ -2.4 kohm at 13 Hz, more than R,
    # so the lowest plate modes grow; the parallel NC + R needs no such path (C_dc > 0, G_dc > 0)
    plate, pats, cb, clf = bench
    rdc = 1e3 + 3.3e6
    w = 2 * math.pi * 13.0
    assert 1 / (rdc * w**2 * (1.01 * clf) ** 2) > 1e3
    sh = R(1e3) + (C(-1.01 * clf) | R(-rdc))
    v = sa.assess(sh, cb, plate=plate, patches=pats, coupled_kwargs={"n_modes": 20}, leak=(math.inf, 1e7))
    assert v.evidence["blocked_loop@leak=1e+07"]["status"] == "stable"
    assert v.status == "unstable"
    assert all(u.frequency < 30.0 for u in v.unstable)
    v = sa.assess(
        C(-0.98 * cb) | R(1e3), cb, plate=plate, patches=pats, coupled_kwargs={"n_modes": 20}, leak=(math.inf, 1e7)
    )
    assert v.stable, v.summary


def test_nic_orientation_series_nc_needs_the_other_port():
    # series NC: the NIC's port faces R + Cp, i.e. ~R at high frequency, more than |Z_in| -> 0; the
    # short-circuit-stable orientation of circuits/nic.py then has a RHP pole at op-amp speed although
    # the ideal loop (|Cn| = 1.5 Cp > Cp) is stable; the open-circuit-stable (swapped) one is stable
    a0, gbw, rr, cn = 1e5, 1e6, 1e3, 1.5 * CP
    tau = a0 / (2 * math.pi * gbw)
    assert sa.assess(R(rr) + C(-cn), CP).status == "marginal"  # stable but for the conserved charge
    p = st.loop_poles(R(rr) + NIC(C(cn), 1e3, 1e3, A0=a0, GBW=gbw), CP)
    # at high frequency Zn -> 0 ties the + input to the output (positive feedback 1) against the negative
    # feedback R1 / (R1 + R2) = 1/2: the loop runs away at about (1 - 1/2) 2 pi GBW
    assert p.real.max() == pytest.approx(0.5 * 2 * math.pi * gbw, rel=0.02)
    br = [
        Branch("C", 1, 0, CP),
        Branch("R", 1, 2, rr),
        Branch("C", 3, 2, cn),
        Branch("R", 3, 4, 1e3),
        Branch("R", 4, 0, 1e3),
        Branch("OPAMP", 4, 2, a0, (3, 0), tau),
    ]
    ps, nul = st.mna_poles(br, 4, return_nullity=True)
    cls = sa.classify(ps, semisimple_zeros=nul)
    assert cls["status"] == "marginal" and cls["n_zero"] == 1 and cls["max_re"] < 0
    # its slow pole is the ideal one, -(1/Cp - 1/cn) / R
    slow = ps[np.argsort(np.abs(ps))[1]]
    assert slow.real == pytest.approx(-(1 / CP - 1 / cn) / rr, rel=1e-2)


def test_classify_structural_zero_count_cannot_hide_a_slow_unstable_pole():
    # a miscounted zero (n_neutral=1) must not swallow a genuine slow growing pole
    c = sa.classify(np.array([1e-3, -1e4, -2e4]), n_neutral=1)
    assert c["status"] == "unstable" and c["n_zero"] == 0
    c = sa.classify(np.array([1e-13, -1e4, -2e4]), n_neutral=1)
    assert c["status"] == "marginal" and c["n_zero"] == 1  # a pole at s = 0 is never "stable"
    c = sa.classify(np.array([-1e-3, -1e4, -2e4]))
    assert c["status"] == "stable" and c["n_zero"] == 0
    # two zeros where only one is semisimple: a ramp -> marginal
    c = sa.classify(np.array([0.0, 0.0, -1e4]), n_neutral=2, semisimple_zeros=1)
    assert c["status"] == "marginal"
