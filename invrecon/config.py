"""Global JAX settings that invrecon's entry points switch on, and a library user may.

Importing invrecon changes no global setting. The command line and the entry points that run models
(the workflows, :func:`invrecon.inverse.build_problem`, the calibration) call :func:`enable_float64`
themselves; a library user who calls the models directly calls it once first:

>>> import invrecon.config
>>> invrecon.config.enable_float64()
"""

from __future__ import annotations


def enable_float64() -> None:
    """Switch JAX to 64-bit floats (``jax_enable_x64``), as every model of invrecon expects."""
    import jax

    jax.config.update("jax_enable_x64", True)
