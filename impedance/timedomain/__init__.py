"""The time domain: three simulators, each an independent check of a frequency-domain
verdict.

* :mod:`impedance.timedomain.sampled`: a population on its grid with the exact
  sampled-data model of :mod:`impedance.sampled`, advanced by its one-period map
  (:func:`~impedance.timedomain.sampled.simulate`, :func:`~impedance.timedomain.sampled.growth_rate`).
* :mod:`impedance.timedomain.circuit`: the circuit laws integrated between sampling
  instants and the controller as difference equations, sharing no code with the
  sampled-data model (:func:`~impedance.timedomain.circuit.circuit_run`).
* :mod:`impedance.timedomain.nonlinear`: the nonlinear inverter with its PLL and dc
  link, and its small-signal dq scan (:func:`~impedance.timedomain.nonlinear.simulate_pll`,
  :func:`~impedance.timedomain.nonlinear.dq_frequency_scan`); it loads scipy, so it is
  imported where it is used.
"""

from . import circuit, sampled  # noqa: F401  (numpy only: ``import impedance`` stays quick)
