"""Stage 6, experiment: the plate with its shunted patches under a stated excitation.

* :mod:`.virtual` -- the virtual experiment (the paper's Fig. 15): ensemble E0/Ec against Eq. (6);
* :mod:`.headroom` -- the signal swing of every op-amp at a stated vibration level, its clipping level.
"""
