"""What the plate presents to a patch: point and line-moment mobilities.

* :mod:`.infinite` -- infinite thin plate, Eqs. (23)-(27) (fast, the paper's estimate);
* :mod:`.modal` -- one finite simply supported plate by modal summation, Eqs. (28)-(37);
* :mod:`.ensemble` -- randomised finite plates and their Monte Carlo mean (Fig. 8).

Units: mobilities in m/(N s) (line moment: edge-integrated rotation velocity per line-moment density).
"""

from importlib import import_module

_EXPORTS = {
    "point_force_mobility_infinite": "infinite",
    "line_moment_mobility_infinite": "infinite",
    "line_moment_mobility_finite": "modal",
    "line_moment_mobility_ensemble": "ensemble",
}

__all__ = list(_EXPORTS)


def __getattr__(name):
    if name in _EXPORTS:
        return getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
