"""Stage 1, mechanics: the bare plate, what it presents to a patch, and its modal basis.

* :mod:`.plate` -- :class:`~.plate.Plate` (Kirchhoff plate, modal density, MOF of Eq. 1) and
  :class:`~.plate.PatchGeometry` (a footprint on it);
* :mod:`.mobility` -- point and line-moment mobilities: infinite plate (Eqs. 23-27), one finite plate by
  modal summation (Eqs. 28-37), and the Monte Carlo ensemble of Fig. 8;
* :mod:`.modal_basis` -- the simply supported modes and their patch integrals with the residual modes, as
  used by the coupled plate model.

Imports nothing from the stages above (transducer, circuits, spice, stability, experiment, design).
"""
