"""invrecon: road-collision reconstruction as a differentiable inverse problem.

Importing invrecon imports no JAX and changes no global setting; see :mod:`invrecon.config` for the
float64 switch that the command line and the entry points that run models turn on themselves.
docs/architecture.md maps the packages.
"""

__version__ = "0.1.0"
