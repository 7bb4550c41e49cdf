"""Readers of the data files invrecon ships and reads: the priors, and barrier-test exports.

- :mod:`invrecon.data.priors`: stiffness classes, friction, restitution and inertia priors
  (the files of ``priors/``, installed as ``invrecon.priors``);
- :mod:`invrecon.data.nhtsa`: full-width rigid-barrier tests in the NHTSA export's columns;
- :mod:`invrecon.data.pulse`: crash-pulse CSV files (a time column and acceleration columns, units in
  the header).

All are plain Python (no JAX at import).
"""
