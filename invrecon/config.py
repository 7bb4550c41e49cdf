"""Global JAX settings that invrecon's entry points switch on, and a library user may.

Importing invrecon changes no global setting. The command line and the entry points that run models
(the workflows, :func:`invrecon.inverse.build_problem`, the calibration) call :func:`enable_float64`
themselves; a library user who calls the models directly calls it once first:

>>> import invrecon.config
>>> invrecon.config.enable_float64()

The command line also keeps JAX's compiled code between runs in a per-user folder
(:func:`compilation_cache_dir`); a library user switches that on with
:func:`enable_compilation_cache`.
"""

from __future__ import annotations

import os
from pathlib import Path

CACHE_DIR_VARIABLE = "INVRECON_CACHE_DIR"
"""Environment variable naming the folder of the compilation cache, or ``off`` to switch it off."""

_OFF = ("off", "0", "false", "no", "")


def enable_float64() -> None:
    """Switch JAX to 64-bit floats (``jax_enable_x64``), as every model of invrecon expects."""
    import jax

    jax.config.update("jax_enable_x64", True)


def compilation_cache_dir() -> Path | None:
    """The folder of the persistent compilation cache, or None when it is switched off.

    ``$INVRECON_CACHE_DIR`` when set (``off``, ``0``, ``false``, ``no`` or empty switch the cache
    off), else ``$XDG_CACHE_HOME/invrecon/jax``, else ``~/.cache/invrecon/jax``.
    """
    given = os.environ.get(CACHE_DIR_VARIABLE)
    if given is not None:
        return None if given.strip().lower() in _OFF else Path(given).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "invrecon" / "jax"


def compilation_cache_environment(folder: Path | None) -> dict[str, str]:
    """The JAX environment variables that keep every compiled function in ``folder`` (none for None).

    JAX reads them when it is first imported, so a process can set them without importing JAX.
    """
    if folder is None:
        return {}
    return {
        "JAX_COMPILATION_CACHE_DIR": str(folder),
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
        "JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES": "0",
    }


def enable_compilation_cache(folder: str | Path | None = None) -> Path:
    """Keep JAX's compiled code on disk, so a later process with the same functions skips compiling.

    Parameters
    ----------
    folder
        Where to keep it; default :func:`compilation_cache_dir` (or the XDG default when that is off).

    Returns
    -------
    The folder used.
    """
    import jax

    path = Path(folder) if folder is not None else compilation_cache_dir()
    if path is None:
        path = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "invrecon" / "jax"
    jax.config.update("jax_compilation_cache_dir", str(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path
