"""The time domain: five simulators, each an independent check of a frequency-domain
model or verdict.

* :mod:`impedance.timedomain.sampled`: a population on its grid with the exact
  sampled-data model of :mod:`impedance.sampled`, advanced by its one-period map
  (:func:`~impedance.timedomain.sampled.simulate`, :func:`~impedance.timedomain.sampled.growth_rate`).
* :mod:`impedance.timedomain.circuit`: the circuit laws integrated between sampling
  instants and the controller as difference equations, sharing no code with the
  sampled-data model (:func:`~impedance.timedomain.circuit.circuit_run`).
* :mod:`impedance.timedomain.grid_following`: the nonlinear inverter with its PLL and
  dc link, and its small-signal dq scan
  (:func:`~impedance.timedomain.grid_following.simulate_pll`,
  :func:`~impedance.timedomain.grid_following.dq_frequency_scan`).
* :mod:`impedance.timedomain.grid_forming`: the nonlinear grid-forming unit with a
  sampled controller, and its dq scan
  (:func:`~impedance.timedomain.grid_forming.gfm_frequency_scan`).
* :mod:`impedance.timedomain.mixed`: a plant of grid-forming and grid-following classes
  on one bus behind the grid, nonlinear, every controller sampled
  (:func:`~impedance.timedomain.mixed.simulate_plant`).

What they share, :mod:`impedance.timedomain.controllers`: the sampled controllers, the
PLL's phase detector, the exact first-order-hold step. The modes of a simulated
deviation, to set beside a model's poles: :mod:`impedance.timedomain.modes`
(:func:`~impedance.timedomain.modes.fit_modes`).

The nonlinear simulators load scipy, so they are imported where they are used.
"""

from . import circuit, sampled  # noqa: F401  (numpy only: ``import impedance`` stays quick)
