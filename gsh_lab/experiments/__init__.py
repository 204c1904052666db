"""Measured triaxial tests against the model: read, reproduce, compare, calibrate.

Not to be confused with :mod:`gsh_lab.compare`, which compares two *model
levels* with each other (``gsh-lab run --compare-levels``).

Pipeline (one module each, contract in its docstring):

* :mod:`~gsh_lab.experiments.data` -- data files -> :class:`~gsh_lab.experiments.data.LabTest`
  objects (SI, compression-positive, logarithmic strains; the source's sign
  convention and strain measure undone in one place, ``to_model_convention``);
* :mod:`~gsh_lab.experiments.protocol` -- a test's initial state (``sigma_r0``,
  ``e_0``) -> a drained triaxial protocol (the void-ratio mapping is a stated,
  overridable choice);
* :mod:`~gsh_lab.experiments.metrics` -- simulated against measured curves on a
  common strain grid: RMSE of ``q`` and ``eps_v``, peak ``q``, final ``eps_v``;
* :mod:`~gsh_lab.experiments.fit` -- least-squares calibration of chosen
  parameters; writes a parameter set with origin ``fit``.

The CLI is ``gsh-lab compare`` (:mod:`gsh_lab.cli.compare_data`) and
``gsh-lab fit`` (:mod:`gsh_lab.cli.fit`); the user's guide is
``docs/compare-and-fit.md``.
"""
