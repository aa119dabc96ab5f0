"""Stage 7, design: from a configuration to recommended, verified shunts and the files a user builds from.

The job (:func:`~.job.design`) runs its stages in order, each in its own module:

* :mod:`.targets` -- each patch on its plate, its Eq. (22) target, the Eq. (38) fit and its verdicts;
* :mod:`.host`, :mod:`.candidates`, :mod:`.robust`, :mod:`.selection` -- one patch's candidate families, the
  family designed as built, and their ranking;
* :mod:`.verify` -- the ranked candidates verified as the set that would be built;
* :mod:`.build`, :mod:`.hardware`, :mod:`.built_checks`, :mod:`.bom` -- the circuits as built, their parts, trims and
  checks, the whole-patch drift and its compensation (:mod:`.compensation`);
* :mod:`.files`, :mod:`.report` -- netlists, bill of materials, summary, JSON and figures;
* :mod:`.results` -- the typed results.
"""

import sys as _sys
import types as _types


class _DesignPackage(_types.ModuleType):
    """``shuntcircuit.design`` is both this package and the job's function at the top level: once any design
    module is imported, Python binds the package to that name, so the package calls the job."""

    def __call__(self, *args, **kwargs):
        from shuntcircuit.design.job import design

        return design(*args, **kwargs)


_sys.modules[__name__].__class__ = _DesignPackage
