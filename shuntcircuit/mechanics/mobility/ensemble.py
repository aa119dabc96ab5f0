"""Randomised finite plates and their Monte Carlo mean line-moment mobility (paper's Fig. 8).

Two randomisations, each member reproducible from a seed or ``numpy.random.Generator``:

* ``"perturbation"`` (cheap): the plate's ``Lx``, ``Ly`` and ``h`` are scaled by independent log-normal
  factors ``exp(sigma N(0, 1))`` (defaults 3 %, 3 %, 2 %); the patch keeps its size and its relative position
  ``(x / Lx, y / Ly)`` (default ``anchor="relative"``, so the distances to all four edges scatter), or its
  absolute position (``anchor="absolute"``). See :class:`PerturbationModel`.
* ``"masses"`` (the paper's Eq. 12): equal point masses at uniformly random positions outside the patch
  footprint (defaults: 10 masses totalling 10 % of the plate mass), solved by exact modal reanalysis of the
  mass-loaded plate. See :class:`MassModel`.

Member ``k`` is drawn from child ``k`` of the ensemble generator (``Generator.spawn``), so the first
members of a larger ensemble are the members of a smaller one with the same seed. SI units throughout.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from shuntcircuit import _validation as v
from shuntcircuit.mechanics.mobility.modal import PointMasses, line_moment_mobility_finite
from shuntcircuit.mechanics.plate import PatchGeometry, Plate, footprint

__all__ = [
    "RANDOMISATIONS",
    "PerturbationModel",
    "MassModel",
    "Agreement",
    "MobilityEnsemble",
    "agreement",
    "line_moment_mobility_ensemble",
]

RANDOMISATIONS = ("perturbation", "masses")


@dataclass(frozen=True)
class PerturbationModel:
    """Log-normal scatter of the plate dimensions: ``L -> L exp(sigma N(0,1))``, independently per member.

    Parameters
    ----------
    sigma_Lx, sigma_Ly, sigma_h : float
        Standard deviations of ``log(Lx)``, ``log(Ly)``, ``log(h)`` (dimensionless, >= 0, < 0.5).
    anchor : {"relative", "absolute"}
        The patch centre keeps its relative position ``(x / Lx, y / Ly)`` on each member (default), or its
        absolute coordinates from the corner at the origin. With "absolute" the edges x = 0 and y = 0 do not
        move relative to the patch, so their reflections are randomised only through ``h``: the ensemble mean
        then keeps coherent ripples (docs/mobility_finite.md, "Randomisation models").

    Raises
    ------
    TypeError
        A ``sigma_*`` is not a real number.
    ValueError
        ``anchor`` is not one of the two names, or a ``sigma_*`` is outside [0, 0.5).
    """

    sigma_Lx: float = 0.03
    sigma_Ly: float = 0.03
    sigma_h: float = 0.02
    anchor: str = "relative"

    def __post_init__(self):
        if self.anchor not in ("relative", "absolute"):
            raise ValueError(f"anchor must be 'relative' or 'absolute'; got {self.anchor!r}")
        for name in ("sigma_Lx", "sigma_Ly", "sigma_h"):
            val = v.nonnegative(name, getattr(self, name))
            if val >= 0.5:
                raise ValueError(f"{name} must lie in [0, 0.5) (a relative scatter); got {val!r}")
            object.__setattr__(self, name, val)

    def draw(self, plate: Plate, rng: np.random.Generator) -> Plate:
        """One perturbed plate.

        Parameters
        ----------
        plate : Plate
            Nominal plate.
        rng : numpy.random.Generator
            Source of the three standard normal draws.

        Returns
        -------
        Plate
            ``plate`` with ``Lx``, ``Ly`` (m) and ``h`` (m) scaled by their log-normal factors.
        """
        z = rng.standard_normal(3)
        return dataclasses.replace(
            plate,
            Lx=plate.Lx * math.exp(self.sigma_Lx * z[0]),
            Ly=plate.Ly * math.exp(self.sigma_Ly * z[1]),
            h=plate.h * math.exp(self.sigma_h * z[2]),
        )

    def place(self, patch, nominal: Plate, member: Plate) -> PatchGeometry:
        """The patch footprint on a perturbed ``member`` of the ``nominal`` plate.

        Parameters
        ----------
        patch : PatchGeometry or object with ``.geometry``
            Footprint on the nominal plate.
        nominal, member : Plate
            The nominal plate and the perturbed one.

        Returns
        -------
        PatchGeometry
            Same sides; centre scaled by ``member.Lx / nominal.Lx`` and ``member.Ly / nominal.Ly`` (m) for
            ``anchor="relative"``, unchanged for ``"absolute"``.
        """
        g = footprint(patch)
        if self.anchor == "absolute":
            return g
        return PatchGeometry(x=g.x * member.Lx / nominal.Lx, y=g.y * member.Ly / nominal.Ly, a=g.a, b=g.b)


@dataclass(frozen=True)
class MassModel:
    """Random point masses (paper's Eq. 12): ``count`` equal masses, total ``mass_fraction`` x plate mass.

    Positions are uniform over the plate, excluding the patch footprint enlarged by ``clearance`` (m) on
    every side (a mass under the patch would be part of the patch, not of the host).

    Parameters
    ----------
    count : int
        Number of masses (>= 1).
    mass_fraction : float
        Total added mass as a fraction of the plate mass (dimensionless, > 0).
    clearance : float
        Margin around the patch footprint kept free of masses, m (>= 0).

    Raises
    ------
    TypeError
        ``mass_fraction`` or ``clearance`` is not a real number.
    ValueError
        ``count`` is not an integer >= 1, ``mass_fraction`` is not > 0 or ``clearance`` is negative.
    """

    count: int = 10
    mass_fraction: float = 0.10
    clearance: float = 0.0

    def __post_init__(self):
        if isinstance(self.count, bool) or not isinstance(self.count, int | np.integer) or self.count < 1:
            raise ValueError(f"count must be an integer >= 1; got {self.count!r}")
        object.__setattr__(self, "count", int(self.count))
        object.__setattr__(self, "mass_fraction", v.positive("mass_fraction", self.mass_fraction))
        object.__setattr__(self, "clearance", v.nonnegative("clearance", self.clearance, "m"))

    def draw(self, plate: Plate, patch, rng: np.random.Generator) -> PointMasses:
        """One set of masses on ``plate`` avoiding ``patch``.

        Parameters
        ----------
        plate : Plate
            The plate (its mass sets the size of each mass).
        patch : PatchGeometry or object with ``.geometry``
            The footprint to avoid (enlarged by ``clearance``).
        rng : numpy.random.Generator
            Source of the uniform positions.

        Returns
        -------
        PointMasses
            ``count`` equal masses, kg, at positions in m.

        Raises
        ------
        ValueError
            The masses could not be placed outside the (enlarged) footprint by rejection sampling.
        """
        g = footprint(patch)
        c = self.clearance
        xs, ys = [], []
        need = self.count
        for _ in range(1000):  # rejection sampling; the patch covers a small part of the plate
            x = rng.uniform(0.0, plate.Lx, 2 * need + 8)
            y = rng.uniform(0.0, plate.Ly, 2 * need + 8)
            ok = ~((x > g.x1 - c) & (x < g.x2 + c) & (y > g.y1 - c) & (y < g.y2 + c)) & (x > 0) & (y > 0)
            xs.extend(x[ok][:need])
            ys.extend(y[ok][:need])
            need = self.count - len(xs)
            if need <= 0:
                break
        else:
            raise ValueError(f"could not place {self.count} masses outside the patch (clearance={c} m)")
        total = self.mass_fraction * plate.mass_per_area * plate.area
        return PointMasses(np.array(xs), np.array(ys), np.full(self.count, total / self.count))


@dataclass(frozen=True)
class Agreement:
    """Ensemble mean vs infinite plate over the band ``f_lo <= f <= f_hi`` (``f_lo`` = f(MOF = 2)).

    ``rel_re = mean_band |Re(Ybar - Yinf)| / mean_band |Re Yinf|`` (and ``rel_im`` for Im): band-averaged
    absolute relative difference. ``bias_re = mean_band Re(Ybar) / mean_band Re(Yinf) - 1`` (signed;
    ``bias_im`` likewise). Means are over the supplied frequency points in the band.

    Attributes
    ----------
    f_lo, f_hi : float
        Band limits actually used, Hz.
    n_freq : int
        Number of frequency points in the band.
    rel_re, rel_im : float
        Band-averaged absolute relative differences of the real and imaginary parts (dimensionless).
    bias_re, bias_im : float
        Signed relative differences of the band means (dimensionless).
    """

    f_lo: float
    f_hi: float
    n_freq: int
    rel_re: float
    rel_im: float
    bias_re: float
    bias_im: float


def agreement(f, y_mean, y_inf, f_lo: float) -> Agreement | None:
    """Band statistic between ``y_mean`` and ``y_inf`` for ``f >= f_lo``.

    Parameters
    ----------
    f : array_like
        Frequencies, Hz.
    y_mean, y_inf : array_like of complex
        Ensemble-mean and infinite-plate mobilities on ``f`` (same units, e.g. m/(N s)).
    f_lo : float
        Lower band limit, Hz (usually f(MOF = 2)).

    Returns
    -------
    Agreement or None
        The statistic, or None if no frequency point lies in the band.
    """
    f = np.asarray(f, dtype=float).ravel()
    y_mean = np.asarray(y_mean).ravel()
    y_inf = np.asarray(y_inf).ravel()
    sel = f >= f_lo
    if not np.any(sel):
        return None
    ym, yi = y_mean[sel], y_inf[sel]

    def rel(a, b):
        return float(np.mean(np.abs(a - b)) / np.mean(np.abs(b)))

    return Agreement(
        f_lo=float(f_lo),
        f_hi=float(f[sel].max()),
        n_freq=int(sel.sum()),
        rel_re=rel(ym.real, yi.real),
        rel_im=rel(ym.imag, yi.imag),
        bias_re=float(np.mean(ym.real) / np.mean(yi.real) - 1.0),
        bias_im=float(np.mean(ym.imag) / np.mean(yi.imag) - 1.0),
    )


@dataclass(frozen=True)
class MobilityEnsemble:
    """Monte Carlo ensemble of finite-plate line-moment mobilities, m/(N s).

    Attributes
    ----------
    f : ndarray, shape (F,)
        Frequencies, Hz.
    members : ndarray of complex, shape (n, F)
        ``Y_L`` of each randomised plate.
    randomisation : str
        ``"perturbation"`` or ``"masses"``.
    model : PerturbationModel or MassModel
        Parameters of the randomisation.
    infinite : ndarray of complex or None
        Infinite-plate ``Y_L`` on ``f`` (None if not computed).
    f_mof2 : float
        f(MOF = 2) of the nominal plate, Hz.
    agreement : Agreement or None
        Mean vs infinite plate for ``f >= f_mof2``.
    """

    f: np.ndarray
    members: np.ndarray
    randomisation: str
    model: object
    infinite: np.ndarray | None = None
    f_mof2: float = math.nan
    agreement: Agreement | None = None

    def __post_init__(self):
        object.__setattr__(self, "f", v.readonly(self.f))
        object.__setattr__(self, "members", v.readonly(self.members))
        if self.infinite is not None:
            object.__setattr__(self, "infinite", v.readonly(self.infinite))

    @property
    def n(self) -> int:
        """Number of members."""
        return int(self.members.shape[0])

    @property
    def mean(self) -> np.ndarray:
        """Ensemble mean ``Y_L`` (complex), m/(N s)."""
        return v.readonly(self.members.mean(axis=0))

    @property
    def std_re(self) -> np.ndarray:
        """Standard deviation of ``Re(Y_L)`` over the members (ddof = 1 if n > 1)."""
        return v.readonly(self.members.real.std(axis=0, ddof=1 if self.n > 1 else 0))

    @property
    def std_im(self) -> np.ndarray:
        """Standard deviation of ``Im(Y_L)`` over the members (ddof = 1 if n > 1)."""
        return v.readonly(self.members.imag.std(axis=0, ddof=1 if self.n > 1 else 0))


def _generators(seed, n: int) -> list[np.random.Generator]:
    if isinstance(seed, np.random.Generator):
        return seed.spawn(n)
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int | np.integer)):
        raise TypeError(f"seed must be an int, a numpy.random.Generator or None; got {seed!r}")
    if seed is not None and seed < 0:
        raise ValueError(f"seed must be >= 0; got {seed!r}")
    return np.random.default_rng(seed).spawn(n)


def _check_n(n) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise ValueError(f"n (ensemble size) must be an integer >= 1; got {n!r}")
    return int(n)


def _check_randomisation(randomisation, model):
    if randomisation not in RANDOMISATIONS:
        raise ValueError(f"randomisation must be one of {RANDOMISATIONS}; got {randomisation!r}")
    expected = PerturbationModel if randomisation == "perturbation" else MassModel
    if model is None:
        return expected()
    if not isinstance(model, expected):
        raise TypeError(
            f"model for randomisation={randomisation!r} must be a {expected.__name__}; got {type(model).__name__}"
        )
    return model


def _infinite(plate, patch, f):
    from shuntcircuit.mechanics.mobility.infinite import line_moment_mobility_infinite

    return np.asarray(line_moment_mobility_infinite(plate, patch, f))


def line_moment_mobility_ensemble(
    plate: Plate,
    patch,
    f,
    n: int = 50,
    seed=0,
    randomisation: str = "perturbation",
    *,
    model: PerturbationModel | MassModel | None = None,
    f_cut: float | None = None,
    cutoff_factor: float | None = None,
    compare_infinite: bool = True,
) -> MobilityEnsemble:
    """Monte Carlo ensemble of the line-moment mobility ``Y_L`` of ``patch`` on randomised finite plates.

    Parameters
    ----------
    plate : Plate
        Nominal plate (simply supported).
    patch : PatchGeometry or object with ``.geometry``
        Patch footprint; must lie inside every perturbed plate.
    f : array_like
        Frequencies, Hz (> 0).
    n : int
        Number of members (>= 1), default 50.
    seed : int, numpy.random.Generator or None
        Source of randomness (default 0: reproducible). None draws fresh OS entropy (not reproducible).
    randomisation : {"perturbation", "masses"}
        Dimension/thickness scatter (cheap) or random point masses (paper's Eq. 12).
    model : PerturbationModel or MassModel, optional
        Parameters of the randomisation (defaults documented on the classes).
    f_cut, cutoff_factor : optional
        Modal cut-off, passed to :func:`~shuntcircuit.mechanics.mobility.modal.line_moment_mobility_finite`.
    compare_infinite : bool
        Also compute the infinite-plate ``Y_L`` and the :class:`Agreement` over ``f >= f(MOF = 2)``.

    Returns
    -------
    MobilityEnsemble
        Members (n x F), mean, spreads, infinite-plate estimate and agreement statistic.

    Raises
    ------
    TypeError
        ``patch`` has no footprint, or ``seed`` or ``model`` has the wrong type.
    ValueError
        The patch is not inside the nominal plate or a perturbed member, ``f`` is not a valid frequency,
        ``n`` is not an integer >= 1, ``randomisation`` is unknown, or the cut-off is invalid.
    """
    g = footprint(patch)
    g.check_inside(plate)
    fv = np.atleast_1d(v.frequency(f)).ravel()
    n = _check_n(n)
    model = _check_randomisation(randomisation, model)
    gens = _generators(seed, n)
    members = np.empty((n, fv.size), dtype=complex)
    for k, gen in enumerate(gens):
        if randomisation == "perturbation":
            pk = model.draw(plate, gen)
            gk = model.place(g, plate, pk)
            gk.check_inside(pk, name="patch (on a perturbed plate member)")
            members[k] = line_moment_mobility_finite(pk, gk, fv, f_cut=f_cut, cutoff_factor=cutoff_factor)
        else:
            members[k] = line_moment_mobility_finite(
                plate, g, fv, masses=model.draw(plate, g, gen), f_cut=f_cut, cutoff_factor=cutoff_factor
            )
    f_mof2 = plate.frequency_at_mof(2.0) if plate.eta > 0 else math.inf
    y_inf = _infinite(plate, g, fv) if compare_infinite else None
    agr = agreement(fv, members.mean(axis=0), y_inf, f_mof2) if y_inf is not None else None
    return MobilityEnsemble(
        f=fv,
        members=members,
        randomisation=randomisation,
        model=model,
        infinite=y_inf,
        f_mof2=f_mof2,
        agreement=agr,
    )
