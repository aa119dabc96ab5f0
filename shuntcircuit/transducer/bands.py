"""How the band is averaged: third-octave band figures and the two band means of the Eq. (6) reduction.

The headline "% of the Eq. (6) reduction" of a shunt is the ratio of two band means over the fit band
``[f_lo, f_hi]`` (``f(MOF=2)`` to ``f_max`` by default) of dB reductions::

    shunt:    10 log10(1 + eff(f) N / (2 pi MOF(f)))       Eq. (6):  10 log10(1 + N / (2 pi MOF(f)))

with ``MOF = n omega eta`` (Eq. 1) and ``eff`` the shunt's absorbed-power efficiency. Two means:

``"linear"`` (the headline convention)
    linear-frequency mean, ``(1 / (f_hi - f_lo)) Int r df``: every hertz counts the same, so the band's top
    octave (where Eq. 6 is smallest) weighs as much as all the octaves below it together;
``"log"``
    log-frequency mean, ``(1 / ln(f_hi / f_lo)) Int r d(ln f)``: every octave counts the same.

Per third-octave band (IEC 61260-1 base-10 bands: exact centres ``1000 * 10^(k/10)`` Hz, edges
``centre * 10^(+/-1/20)``, labelled by their nominal centre frequencies; the bands at the ends of the fit
band are clipped to it and marked partial) the same reductions are averaged over the band, with the
asymptotic modal density of Eq. (1) as printed, with the plate's actual modal density from a count of its
simply supported modes in the (full, unclipped) band, and with the edge-corrected formula
:func:`shuntcircuit.mechanics.plate.modal_density_simply_supported`. Conventions and the benchmark's table
in ``docs/averaging.md``. SI units (Hz, s/rad); reductions in dB.

Pure functions, vectorised over frequency. The integrals use Gauss-Legendre nodes in every band for a
callable efficiency (exact to rounding for smooth integrands) and the trapezoidal rule with the band edges
interpolated for values given on a grid.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit._io import jsonable
from shuntcircuit.mechanics.modal_basis import mode_indices
from shuntcircuit.mechanics.plate import Plate, modal_density_simply_supported

__all__ = [
    "CONVENTIONS",
    "HEADLINE_CONVENTION",
    "HEADLINE_TEXT",
    "MODAL_DENSITIES",
    "ThirdOctaveBands",
    "third_octave_bands",
    "nominal_centre",
    "band_mean",
    "counted_modal_density",
    "BandMean",
    "BandAverages",
    "band_averages",
    "shunt_efficiency",
]

#: the band means, in the order reported
CONVENTIONS = ("linear", "log")
#: the convention of the headline "% of the Eq. (6) reduction" (host.efficiency / targets._choice)
HEADLINE_CONVENTION = "linear"
#: what the headline is, in words
HEADLINE_TEXT = "linear-frequency mean of the dB reduction from f(MOF=2) to f_max"
#: the modal densities the Eq. (6) reduction is evaluated with
MODAL_DENSITIES = ("asymptotic", "counted", "simply_supported")
#: Gauss-Legendre nodes per band for a callable efficiency
POINTS_PER_BAND = 32
#: IEC 61260-1 nominal mid-band frequencies of one decade of third-octave bands (R10 series, Hz)
_NOMINAL_DECADE = (100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0, 500.0, 630.0, 800.0)
_CLIP = 1e-6  # 1 + eff x is clipped here before the log (an active shunt can feed power), as search._ratio_db


def _band_index(f) -> np.ndarray:
    """Index ``k`` of the base-10 third-octave band containing ``f`` (Hz): centre ``1000 * 10^(k/10)``."""
    return np.floor(10.0 * np.log10(np.asarray(f, float) / 1000.0) + 0.5)


def nominal_centre(index) -> np.ndarray:
    """IEC 61260-1 nominal mid-band frequency (Hz) of the base-10 third-octave band(s) ``index``.

    Parameters
    ----------
    index : int or array_like of int
        Band index ``k``: exact mid-band frequency ``1000 * 10^(k/10)`` Hz (``k = 0`` is 1 kHz, ``k = -7``
        200 Hz).

    Returns
    -------
    ndarray
        Nominal mid-band frequencies (the R10 series: ..., 200, 250, 315, 400, ... Hz), shape of ``index``.
    """
    k = np.asarray(index, dtype=int)
    decade, pos = np.divmod(k, 10)  # k = 10 d + p -> 1000 * 10^d * 10^(p/10); nominal 100 * R10[p] * 10^(d+1)
    return np.asarray(_NOMINAL_DECADE, float)[pos] * 10.0 ** (decade + 1.0)


@dataclass(frozen=True)
class ThirdOctaveBands:
    """Base-10 third-octave bands covering a fit band (built by :func:`third_octave_bands`).

    Attributes
    ----------
    index : ndarray of int
        Band index ``k`` (exact centre ``1000 * 10^(k/10)`` Hz).
    nominal : ndarray
        IEC 61260-1 nominal mid-band frequencies, Hz (the labels).
    centre : ndarray
        Exact mid-band frequencies, Hz.
    lower, upper : ndarray
        Exact band edges ``centre * 10^(-/+1/20)``, Hz.
    lo, hi : ndarray
        The part of each band inside the fit band (clipped edges), Hz.
    partial : ndarray of bool
        Bands clipped by the fit band (the first and/or the last).
    """

    index: np.ndarray
    nominal: np.ndarray
    centre: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    partial: np.ndarray

    @property
    def size(self) -> int:
        """Number of bands."""
        return int(self.index.size)

    @property
    def f_lo(self) -> float:
        """Lower end of the fit band, Hz."""
        return float(self.lo[0])

    @property
    def f_hi(self) -> float:
        """Upper end of the fit band, Hz."""
        return float(self.hi[-1])

    def to_dict(self) -> dict:
        """The bands as JSON-ready lists (Hz)."""
        return jsonable(
            {
                "nominal_hz": self.nominal,
                "centre_hz": self.centre,
                "lower_hz": self.lower,
                "upper_hz": self.upper,
                "lo_hz": self.lo,
                "hi_hz": self.hi,
                "partial": self.partial,
            }
        )


def third_octave_bands(f_lo: float, f_hi: float) -> ThirdOctaveBands:
    """The base-10 third-octave bands (IEC 61260-1) that cover ``[f_lo, f_hi]``, the end ones clipped.

    Exact mid-band frequencies ``1000 * 10^(k/10)`` Hz, edges ``centre * 10^(+/-1/20)``; a band is kept when
    it overlaps the fit band by more than rounding, and marked ``partial`` when the fit band clips it.

    Parameters
    ----------
    f_lo, f_hi : float
        The fit band, Hz (``0 < f_lo < f_hi``).

    Returns
    -------
    ThirdOctaveBands

    Raises
    ------
    ValueError
        A band end that is not a positive finite number, or ``f_lo >= f_hi``.
    """
    f_lo = v.positive("f_lo", f_lo, "Hz")
    f_hi = v.positive("f_hi", f_hi, "Hz")
    if not f_lo < f_hi:
        raise ValueError(f"the fit band must satisfy f_lo < f_hi; got f_lo={f_lo!r} Hz, f_hi={f_hi!r} Hz")
    tol = 1e-9
    k0, k1 = int(_band_index(f_lo * (1 + tol))), int(_band_index(f_hi * (1 - tol)))
    k = np.arange(k0, k1 + 1)
    centre = 1000.0 * 10.0 ** (k / 10.0)
    lower = centre * 10.0 ** (-1.0 / 20.0)
    upper = centre * 10.0 ** (1.0 / 20.0)
    lo = np.maximum(lower, f_lo)
    hi = np.minimum(upper, f_hi)
    partial = (lo > lower * (1 + tol)) | (hi < upper * (1 - tol))
    return ThirdOctaveBands(
        index=k,
        nominal=nominal_centre(k),
        centre=centre,
        lower=lower,
        upper=upper,
        lo=lo,
        hi=hi,
        partial=partial,
    )


# ----------------------------------------------------------------------------------------- quadrature


def _gauss_nodes(lo: float, hi: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss-Legendre nodes and weights for ``Int_lo^hi g df``."""
    x, w = np.polynomial.legendre.leggauss(n)
    half = 0.5 * (hi - lo)
    return lo + half * (x + 1.0), half * w


def _trapezoid_nodes(f: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``[lo, grid points strictly inside, hi]`` and their trapezoidal weights for ``Int_lo^hi g df``."""
    inside = f[(f > lo) & (f < hi)]
    nodes = np.concatenate([[lo], inside, [hi]])
    d = np.diff(nodes)
    w = np.zeros(nodes.size)
    w[:-1] += 0.5 * d
    w[1:] += 0.5 * d
    return nodes, w


def _check_grid(f, values, name: str = "values") -> tuple[np.ndarray, np.ndarray]:
    f = v.frequency(f).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if y.shape != f.shape:
        raise ValueError(f"{name} must have the shape of f {f.shape}; got {np.shape(values)}")
    if f.size < 2 or np.any(np.diff(f) <= 0):
        raise ValueError("f must be a strictly increasing grid of at least two frequencies (Hz)")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{name} must be finite")
    return f, y


def _mean_over(nodes: np.ndarray, weights: np.ndarray, r: np.ndarray, lo: float, hi: float, convention: str):
    if convention == "linear":
        return float(np.sum(weights * r) / (hi - lo))
    if convention == "log":
        return float(np.sum(weights * r / nodes) / math.log(hi / lo))
    raise ValueError(f"convention must be one of {CONVENTIONS}; got {convention!r}")


def band_mean(f, values, f_lo: float, f_hi: float, convention: str = "linear") -> float:
    """Mean of ``values`` given on the grid ``f`` over ``[f_lo, f_hi]``: linear- or log-frequency.

    ``"linear"``: ``Int y df / (f_hi - f_lo)``; ``"log"``: ``Int y df / f / ln(f_hi / f_lo)``; trapezoidal
    rule on the grid points inside the band with ``y`` interpolated linearly at the ends.

    Parameters
    ----------
    f : array_like
        Strictly increasing frequencies, Hz, covering ``[f_lo, f_hi]``.
    values : array_like
        Values on ``f`` (any unit; e.g. dB), finite.
    f_lo, f_hi : float
        The band, Hz (``f[0] <= f_lo < f_hi <= f[-1]``).
    convention : {"linear", "log"}
        Which mean.

    Returns
    -------
    float
        The mean, in the unit of ``values``.

    Raises
    ------
    ValueError
        A bad grid or values, a band outside the grid, or an unknown ``convention``.
    """
    f, y = _check_grid(f, values)
    lo, hi = _band_within(f, f_lo, f_hi)
    nodes, w = _trapezoid_nodes(f, lo, hi)
    return _mean_over(nodes, w, np.interp(nodes, f, y), lo, hi, convention)


def _band_within(f: np.ndarray, f_lo, f_hi) -> tuple[float, float]:
    lo = v.positive("f_lo", f_lo, "Hz")
    hi = v.positive("f_hi", f_hi, "Hz")
    span = f[-1] - f[0]
    if not (lo < hi and lo >= f[0] - 1e-9 * span and hi <= f[-1] + 1e-9 * span):
        raise ValueError(
            f"the band [{lo!r}, {hi!r}] Hz must satisfy f_lo < f_hi and lie within the grid "
            f"[{float(f[0])!r}, {float(f[-1])!r}] Hz"
        )
    return max(lo, float(f[0])), min(hi, float(f[-1]))


# ------------------------------------------------------------------------------------ modal densities


def counted_modal_density(plate: Plate, lower, upper) -> tuple[np.ndarray, np.ndarray]:
    """The plate's actual modal density in frequency bands, from a count of its simply supported modes.

    ``n = count / (2 pi (upper - lower))`` (s/rad), ``count`` the modes with ``lower <= f_mn < upper``.

    Parameters
    ----------
    plate : Plate
        The simply supported plate.
    lower, upper : array_like
        Band edges, Hz (``0 < lower < upper``), same shape.

    Returns
    -------
    density : ndarray
        Modal density per rad/s (s/rad), shape of ``lower``.
    count : ndarray of int
        The number of modes in each band.

    Raises
    ------
    ValueError
        Band edges that are not positive, or ``lower >= upper`` somewhere.
    """
    lower = np.atleast_1d(np.asarray(lower, float))
    upper = np.atleast_1d(np.asarray(upper, float))
    if lower.shape != upper.shape or not np.all((lower > 0) & (upper > lower) & np.isfinite(upper)):
        raise ValueError("band edges must satisfy 0 < lower < upper (Hz), same shape")
    m, n = mode_indices(plate, float(upper.max()))
    fm = np.sort(plate.natural_frequencies(m, n)) if m.size else np.zeros(0)
    count = np.searchsorted(fm, upper, side="left") - np.searchsorted(fm, lower, side="left")
    return count / (2.0 * math.pi * (upper - lower)), count


def _density_fn(plate: Plate, which: str, density_band: float | None):
    """``f -> n(f)`` (s/rad) in one band for a modal-density choice."""
    if which == "asymptotic":
        n = plate.modal_density()
        return lambda f: np.full(np.shape(f), n)
    if which == "counted":
        return lambda f: np.full(np.shape(f), density_band)
    if which == "simply_supported":
        return lambda f: modal_density_simply_supported(plate, f)
    raise ValueError(f"modal density must be one of {MODAL_DENSITIES}; got {which!r}")


# --------------------------------------------------------------------------------------------- results


@dataclass(frozen=True)
class BandMean:
    """One band mean of the dB reductions: Eq. (6), the shunt, and the ratio.

    Attributes
    ----------
    eq6_db : float
        Mean of ``10 log10(1 + N / (2 pi MOF))``, dB.
    shunt_db : float
        Mean of ``10 log10(1 + eff N / (2 pi MOF))``, dB.
    fraction : float
        ``shunt_db / eq6_db``: the "% of the Eq. (6) reduction" (as a fraction).
    """

    eq6_db: float
    shunt_db: float
    fraction: float

    def to_dict(self) -> dict:
        """JSON-ready dict."""
        return jsonable({"eq6_db": self.eq6_db, "shunt_db": self.shunt_db, "fraction": self.fraction})


@dataclass(frozen=True)
class BandAverages:
    """The Eq. (6) and shunt reductions per third-octave band and their band means (:func:`band_averages`).

    Per-band arrays (one value per band of :attr:`bands`) are linear-frequency means over the clipped band
    (inside one third-octave band the log-frequency mean is higher by at most 0.42 % of the value for
    integrands falling as fast as ``1/f``, the Eq. 6 reduction's high-MOF limit); the whole-band means, in
    both conventions, are in :attr:`means`.

    Attributes
    ----------
    bands : ThirdOctaveBands
        The bands covering the fit band.
    n_patches : int
        N of Eq. (6).
    modes : ndarray of int
        Simply supported modes counted in each (full, unclipped) band.
    density : dict
        Modal density per band (s/rad) for each of :data:`MODAL_DENSITIES` (``"simply_supported"``: its
        mean over the band).
    efficiency : ndarray
        Linear-frequency mean of the efficiency per band (dimensionless).
    eq6_db, shunt_db, ratio : dict
        For each modal density, per band: the Eq. (6) reduction (dB), the shunt's (dB) and their ratio.
    means : dict
        ``means[convention][density]`` -> :class:`BandMean` over the fit band, for ``convention`` in
        :data:`CONVENTIONS` and each modal density.
    headline : str
        The headline convention (:data:`HEADLINE_CONVENTION`).
    headline_text : str
        The headline convention in words (:data:`HEADLINE_TEXT` unless the band ends were named otherwise).
    label : str
        What the efficiency belongs to (e.g. the shunt's name).
    """

    bands: ThirdOctaveBands
    n_patches: int
    modes: np.ndarray
    density: dict
    efficiency: np.ndarray
    eq6_db: dict
    shunt_db: dict
    ratio: dict
    means: dict
    headline: str = HEADLINE_CONVENTION
    headline_text: str = HEADLINE_TEXT
    label: str = ""

    def fraction(self, convention: str = HEADLINE_CONVENTION, density: str = "asymptotic") -> float:
        """The "% of the Eq. (6) reduction" (as a fraction) under a band mean and a modal density.

        Parameters
        ----------
        convention : {"linear", "log"}
            Band mean (default the headline's, linear).
        density : {"asymptotic", "counted", "simply_supported"}
            Modal density of Eq. (6) (default the printed, asymptotic one).

        Returns
        -------
        float
        """
        return self.means[convention][density].fraction

    @property
    def headline_fraction(self) -> float:
        """The headline figure: :meth:`fraction` with the headline convention and the printed Eq. (6)."""
        return self.fraction(self.headline, "asymptotic")

    def to_dict(self) -> dict:
        """JSON-ready dict (``shuntcircuit._io.jsonable``): bands, per-band figures, both means."""
        return jsonable(
            {
                "label": self.label,
                "headline": {
                    "convention": self.headline,
                    "text": self.headline_text,
                    "fraction": self.headline_fraction,
                },
                "fit_band_hz": [self.bands.f_lo, self.bands.f_hi],
                "n_patches": self.n_patches,
                "bands": self.bands.to_dict(),
                "modes_counted": self.modes,
                "modal_density_s_per_rad": self.density,
                "efficiency_mean": self.efficiency,
                "eq6_db": self.eq6_db,
                "shunt_db": self.shunt_db,
                "ratio": self.ratio,
                "means": {c: {d: m.to_dict() for d, m in per.items()} for c, per in self.means.items()},
            }
        )

    def table(self) -> str:
        """Plain-text (ASCII) table: one row per band, then both band means and the headline's name.

        Returns
        -------
        str
        """
        lines = [
            f"Third-octave bands over the fit band {self.bands.f_lo:.1f}-{self.bands.f_hi:.0f} Hz, "
            f"N = {self.n_patches}{' (' + self.label + ')' if self.label else ''}; per band: linear-frequency "
            "mean over the band; Eq. (6) with the asymptotic (printed) and the counted modal density; "
            "* = band clipped by the fit band",
            f"{'band Hz':>8} {'from-to Hz':>13} {'modes':>5} {'n/n_asy':>7} {'eff':>6} {'Eq6 dB':>7} "
            f"{'Eq6cnt':>7} {'shunt':>7} {'%Eq6':>6} {'%cnt':>6}",
        ]
        b = self.bands
        n_asy = self.density["asymptotic"]
        for i in range(b.size):
            mark = "*" if b.partial[i] else " "
            lines.append(
                f"{b.nominal[i]:>7g}{mark} {b.lo[i]:>6.0f}-{b.hi[i]:<6.0f} {int(self.modes[i]):>5d} "
                f"{self.density['counted'][i] / n_asy[i]:>7.3f} {self.efficiency[i]:>6.3f} "
                f"{self.eq6_db['asymptotic'][i]:>7.3f} {self.eq6_db['counted'][i]:>7.3f} "
                f"{self.shunt_db['asymptotic'][i]:>7.3f} {100 * self.ratio['asymptotic'][i]:>5.1f}% "
                f"{100 * self.ratio['counted'][i]:>5.1f}%"
            )
        for c in CONVENTIONS:
            m, mc = self.means[c]["asymptotic"], self.means[c]["counted"]
            name = "linear-frequency mean" if c == "linear" else "log-frequency mean   "
            tag = " (headline)" if c == self.headline else ""
            lines.append(
                f"{name}: Eq. (6) {m.eq6_db:.3f} dB, shunt {m.shunt_db:.3f} dB -> {100 * m.fraction:.1f} % of "
                f"Eq. (6) (counted modal density: {mc.eq6_db:.3f} dB, {mc.shunt_db:.3f} dB -> "
                f"{100 * mc.fraction:.1f} %){tag}"
            )
        lines.append(f"headline '% of the Eq. (6) reduction': {self.headline_text}")
        return "\n".join(lines)


def band_averages(
    plate: Plate,
    n_patches: int,
    efficiency,
    band=None,
    *,
    f=None,
    points_per_band: int = POINTS_PER_BAND,
    lower_name: str = "f(MOF=2)",
    upper_name: str = "f_max",
    label: str = "",
) -> BandAverages:
    """Per third-octave band and band-mean reductions of Eq. (6) and of a shunt of efficiency ``efficiency``.

    Parameters
    ----------
    plate : Plate
        The damped plate (``eta > 0``).
    n_patches : int
        N of Eq. (6) (>= 1): the patches, each with this efficiency.
    efficiency : callable, float or array_like
        Absorbed-power efficiency (dimensionless, <= 1): a vectorised callable ``f -> eff`` (Hz), a
        constant, or values on the grid ``f``.
    band : (float, float), optional
        Fit band ``(f_lo, f_hi)``, Hz; default ``(f(MOF=2), 3000)``.
    f : array_like, optional
        Strictly increasing grid (Hz) of ``efficiency`` given as values; it must cover the fit band.
    points_per_band : int
        Gauss-Legendre nodes per band for a callable or constant efficiency (>= 2).
    lower_name, upper_name : str
        How the fit band's ends are named in :attr:`BandAverages.headline_text`.
    label : str
        What the efficiency belongs to.

    Returns
    -------
    BandAverages

    Raises
    ------
    TypeError
        ``plate`` is not a Plate.
    ValueError
        An undamped plate, a bad band, grid or ``n_patches``, an efficiency above 1 or not finite, values
        without their grid, or a grid that does not cover the fit band.
    """
    if not isinstance(plate, Plate):
        raise TypeError(f"plate must be a Plate; got {type(plate).__name__}")
    if plate.eta <= 0:
        raise ValueError(f"plate.eta must be > 0 for a finite uncontrolled energy; got eta={plate.eta!r}")
    N = int(n_patches)
    if N < 1 or N != n_patches:
        raise ValueError(f"n_patches must be an integer >= 1; got {n_patches!r}")
    if band is None:
        band = (plate.frequency_at_mof(2.0), 3000.0)
    bands = third_octave_bands(band[0], band[1])
    f_lo, f_hi = bands.f_lo, bands.f_hi

    if callable(efficiency) or np.ndim(efficiency) == 0:
        if f is not None and not callable(efficiency):
            raise ValueError("a constant efficiency takes no grid f")
        npb = int(points_per_band)
        if npb < 2:
            raise ValueError(f"points_per_band must be >= 2; got {points_per_band!r}")
        fn: Callable = efficiency if callable(efficiency) else (lambda ff, e=float(efficiency): np.full(ff.shape, e))
        quad = [_gauss_nodes(a, b, npb) for a, b in zip(bands.lo, bands.hi, strict=True)]
        effs = [np.broadcast_to(np.asarray(fn(nodes), dtype=float), nodes.shape) for nodes, _ in quad]
    else:
        if f is None:
            raise ValueError("an efficiency given as values needs its grid f (Hz)")
        fg, eg = _check_grid(f, efficiency, "efficiency")
        _band_within(fg, f_lo, f_hi)
        quad = [_trapezoid_nodes(fg, a, b) for a, b in zip(bands.lo, bands.hi, strict=True)]
        effs = [np.interp(nodes, fg, eg) for nodes, _ in quad]
    for e in effs:
        if not np.all(np.isfinite(e)) or np.any(e > 1.0 + 1e-12):
            raise ValueError(f"efficiency must be finite and <= 1 (1 = conjugate match); got max {np.max(e)!r}")

    n_cnt, modes = counted_modal_density(plate, bands.lower, bands.upper)
    eq6 = {d: np.zeros(bands.size) for d in MODAL_DENSITIES}
    sh = {d: np.zeros(bands.size) for d in MODAL_DENSITIES}
    dens = {d: np.zeros(bands.size) for d in MODAL_DENSITIES}
    # whole-band integrals: sums over the bands of Int r df and Int r df / f
    acc = {(c, d, q): 0.0 for c in CONVENTIONS for d in MODAL_DENSITIES for q in ("eq6", "shunt")}
    eff_mean = np.zeros(bands.size)
    with np.errstate(divide="ignore", invalid="ignore"):
        for i, ((nodes, w), e) in enumerate(zip(quad, effs, strict=True)):
            lo, hi = float(bands.lo[i]), float(bands.hi[i])
            eff_mean[i] = float(np.sum(w * e) / (hi - lo))
            for d in MODAL_DENSITIES:
                n = _density_fn(plate, d, float(n_cnt[i]))(nodes)
                dens[d][i] = float(np.sum(w * n) / (hi - lo))
                x = N / (2.0 * math.pi * n * 2.0 * math.pi * nodes * plate.eta)  # N / (2 pi MOF)
                r6 = 10.0 * np.log10(1.0 + x)
                rs = 10.0 * np.log10(np.maximum(1.0 + e * x, _CLIP))
                eq6[d][i] = float(np.sum(w * r6) / (hi - lo))
                sh[d][i] = float(np.sum(w * rs) / (hi - lo))
                acc[("linear", d, "eq6")] += float(np.sum(w * r6))
                acc[("linear", d, "shunt")] += float(np.sum(w * rs))
                acc[("log", d, "eq6")] += float(np.sum(w * r6 / nodes))
                acc[("log", d, "shunt")] += float(np.sum(w * rs / nodes))
        ratio = {d: sh[d] / eq6[d] for d in MODAL_DENSITIES}
    span = {"linear": f_hi - f_lo, "log": math.log(f_hi / f_lo)}
    means = {}
    for c in CONVENTIONS:
        means[c] = {}
        for d in MODAL_DENSITIES:
            e6, es = acc[(c, d, "eq6")] / span[c], acc[(c, d, "shunt")] / span[c]
            means[c][d] = BandMean(e6, es, es / e6 if e6 > 0 and math.isfinite(e6) else math.nan)
    text = HEADLINE_TEXT.replace("f(MOF=2)", lower_name).replace("f_max", upper_name)
    return BandAverages(
        bands=bands,
        n_patches=N,
        modes=modes,
        density=dens,
        efficiency=eff_mean,
        eq6_db=eq6,
        shunt_db=sh,
        ratio=ratio,
        means=means,
        headline=HEADLINE_CONVENTION,
        headline_text=f"{text} ({f_lo:.1f}-{f_hi:.0f} Hz)",
        label=label,
    )


def shunt_efficiency(plate: Plate, patch, shunt, electromechanics=None, mobility="infinite") -> Callable:
    """``f -> eff``: the absorbed-power efficiency of ``shunt`` on ``patch`` (as ``targets._choice`` uses).

    ``eff = 4 Re(Y_s) Re(Y_sh) / |Y_s + Y_sh|^2`` with the Norton source ``Y_s`` of
    :meth:`shuntcircuit.transducer.piezo.Electromechanics.source_admittance` on the line-moment mobility of
    :func:`shuntcircuit.transducer.target.line_moment_mobility` (infinite plate by default).

    Parameters
    ----------
    plate : Plate
        The host plate.
    patch : piezo.Patch
        The patch.
    shunt : OnePort or callable
        The shunt (its ``admittance(f)``), or a callable ``f -> Y_sh`` (S).
    electromechanics : Electromechanics, optional
        The patch's electromechanics (default ``patch.electromechanics(plate)``).
    mobility : str, callable or array_like
        As :func:`shuntcircuit.transducer.target.line_moment_mobility`.

    Returns
    -------
    callable
        ``f`` (Hz, array) -> efficiency (dimensionless).
    """
    from shuntcircuit.transducer import target

    em = patch.electromechanics(plate) if electromechanics is None else electromechanics
    admittance = shunt.admittance if hasattr(shunt, "admittance") else shunt

    def eff(f):
        f = np.asarray(f, dtype=float)
        Ys = em.source_admittance(f, target.line_moment_mobility(plate, patch, f, mobility))
        return target.absorbed_power_efficiency(Ys, admittance(f))

    return eff
