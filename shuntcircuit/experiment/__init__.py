"""Stage 6, experiment: the plate with its shunted patches under a stated excitation.

* :mod:`.virtual` -- the virtual experiment (the paper's Fig. 15): ensemble E0/Ec against Eq. (6);
* :mod:`.headroom` -- the signal swing of every op-amp at a stated vibration level, its clipping level;
* :mod:`.cosim` -- the co-simulation's Python side: shunt admittances from netlists, forced and rain responses,
  the statistics of a transient.
"""
