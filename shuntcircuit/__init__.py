"""shuntcircuit: optimal piezoelectric shunt circuits for non-deterministic (MOF > 2) thin plates.

The subpackages are the stages of the data flow; each imports only from the stages before it::

    mechanics -> transducer -> circuits -> spice -> stability -> experiment -> design
    (plate,      (patch on     (one-ports,  (writer,  (blocked loop,  (virtual     (search, as-built
     mobility,    its plate,    NIC, GIC,    reader,   coupled plate,  experiment,  checks, main job,
     modal        Eq. 22,       fitting)     runner,   Nyquist, drift, Fig. 15)     report)
     basis)       Eqs. 2-6)                  checks)   verdicts)

with :mod:`.config` (TOML -> validated options), :mod:`.plots` and :mod:`.cli` around them. Importing the
package is cheap: lcapy, PySpice and matplotlib are imported only where they are used. All quantities are SI
(m, kg, s, Pa, F, H, ohm, Hz) unless a docstring says otherwise.
"""

__version__ = "0.1.0"
