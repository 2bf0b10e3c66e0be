"""Independent references the tests (and a benchmark) compare the toolkit with.

Each is written from the circuit or from the old algorithm, not from the code it checks:

* :mod:`tests.references.lcl`: one inverter's circuit (Fig. 2) solved numerically, its
  closed-loop poles and the Pade approximant from Taylor coefficients.
* :mod:`tests.references.feeder`: every inverter of a population with class feeders as
  its own circuit, a descriptor system whose eigenvalues are the closed-loop poles.
* :mod:`tests.references.compensated`: the same for a series-compensated grid.
* :mod:`tests.references.per_problem`: the per-problem Nyquist boundary search that the
  batched solver replaced, kept as it was.

Import them as a package from the repository root (``pythonpath = ["."]`` in
pyproject; the benchmarks put the root on ``sys.path``):
``from tests.references import lcl as ref``. Not collected: no ``test_`` names.
"""
