"""Real polynomial helpers (numpy coefficient arrays, highest power first, variable ``s`` in rad/s).

The one place for them: trimming, sums and products, rational series/parallel combination, and roots
with the variable scaled for conditioning.
"""

from __future__ import annotations

import numpy as np

__all__ = ["trim", "padd", "pmul", "pmul_all", "scaled_roots", "nonzero_roots"]


def trim(p) -> np.ndarray:
    """``p`` as a float array without leading zeros (the zero polynomial is ``[0.]``)."""
    p = np.atleast_1d(np.asarray(p, dtype=float))
    nz = np.flatnonzero(p)
    return p[nz[0] :] if nz.size else np.zeros(1)


def padd(a, b) -> np.ndarray:
    """Sum of two polynomials, trimmed."""
    return trim(np.polyadd(np.atleast_1d(a), np.atleast_1d(b)))


def pmul(a, b) -> np.ndarray:
    """Product of two polynomials, trimmed."""
    return trim(np.convolve(np.atleast_1d(np.asarray(a, float)), np.atleast_1d(np.asarray(b, float))))


def pmul_all(*ps) -> np.ndarray:
    """Product of any number of polynomials (``[1.]`` for none), trimmed."""
    out = np.ones(1)
    for p in ps:
        out = np.convolve(out, np.atleast_1d(np.asarray(p, float)))
    return trim(out)


def scaled_roots(p) -> tuple[np.ndarray, float, int]:
    """All roots of ``p``, computed with ``s = w0 z``, ``w0`` the geometric mean of the root magnitudes.

    Exact zero roots (trailing zero coefficients) are split off first and appended as zeros.

    Returns
    -------
    roots : ndarray of complex
        All ``deg p`` roots (1/s when ``s`` is in rad/s).
    w0 : float
        The scale used (1.0 when it is not defined).
    k0 : int
        Multiplicity of the root at ``s = 0``.
    """
    p = trim(p)
    nz = np.flatnonzero(p)
    k0 = len(p) - 1 - nz[-1] if nz.size else 0
    q = p[: len(p) - k0]
    n = len(q) - 1
    if n <= 0:
        return np.zeros(k0, dtype=complex), 1.0, k0
    w0 = abs(q[-1] / q[0]) ** (1.0 / n)
    if not (np.isfinite(w0) and w0 > 0):
        w0 = 1.0
    qs = q * w0 ** np.arange(n, -1, -1)  # coefficient of z^k gets w0^k
    qs = qs / np.max(np.abs(qs))
    r = np.roots(qs) * w0
    return np.concatenate([r.astype(complex), np.zeros(k0, dtype=complex)]), w0, k0


def nonzero_roots(p) -> tuple[np.ndarray, int]:
    """The non-zero roots of ``p`` (scaled as :func:`scaled_roots`) and the multiplicity of the root at 0."""
    r, _, k0 = scaled_roots(p)
    return r[: r.size - k0], k0
