"""Stage 5, stability: is the shunted patch (or the plate with N shunted patches) stable, and over which drift?

* :mod:`.loop` -- the blocked loop (patch capacitance + shunt): rational and MNA poles, the single-mode
  patch (physics only, no verdicts);
* :mod:`.coupled` -- the modal plate with N shunted patches: state space, closed-loop poles, frequency
  response (energies, powers);
* :mod:`.nyquist` -- the argument principle on one patch and the exact capacitance-drift range;
* :mod:`.nyquist_matrix` -- the same for N patches on the modal plate (determinant of the admittance
  matrix);
* :mod:`.codrift` -- the exact drift range of shunts whose elements drift with the patch (tracking references)
  and the overlap of trim states (adaptive or scheduled compensation);
* :mod:`.tolerance` -- the tolerance Monte Carlo: the share of as-built shunts, parts drawn within their
  tolerances, that pass a check;
* :mod:`.assess` -- verdicts: combines the evidence (Python poles, ngspice ``.pz`` and transients, the
  coupled plate), netlists read back, and the NIC orientation choice judged by those verdicts.
"""
