"""Global JAX settings that invrecon's entry points switch on, and a library user may.

Importing invrecon changes no global setting. The command line and the entry points that run models
(the workflows, :func:`invrecon.inverse.build_problem`, the calibration) call :func:`enable_float64`
themselves; a library user who calls the models directly calls it once first:

>>> import invrecon.config
>>> invrecon.config.enable_float64()

The command line also keeps JAX's compiled code between runs in a per-user folder
(:func:`compilation_cache_dir`); a library user switches that on with
:func:`enable_compilation_cache`. For the commands that simulate spin-outs
(:data:`MULTI_OUTPUT_FUSION_COMMANDS`) it starts XLA's CPU backend with multi-output fusion
(:data:`MULTI_OUTPUT_FUSION_FLAG`), which makes the spin-out loops 1.6 to 4 times faster, and with
one spin-out's loop compiled as one kernel (:data:`SMALL_LOOP_BYTES`); a library user switches that on
with :func:`enable_multi_output_fusion` before JAX's first computation.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

CACHE_DIR_VARIABLE = "INVRECON_CACHE_DIR"
"""Environment variable naming the folder of the compilation cache, or ``off`` to switch it off."""

_OFF = ("off", "0", "false", "no", "")

SMALL_LOOP_BYTES = 24_576
"""XLA's CPU compiler emits a ``while_loop`` that accesses fewer bytes than this (by its cost analysis)
as one kernel, not as a kernel launch per operation and step (the backend option
``xla_cpu_small_while_loop_byte_threshold``). One spin-out's loop accesses between 20,000 and 21,000
bytes, so it runs as one kernel, three to four times faster. Larger loops stay as they are: a loop of
two or more spin-outs (a solve's vehicles, a batch), and the crash3 trajectory option's Broyden loop
around one spin-out (28,000 to 32,768 bytes), which compiled whole costs a one-vehicle solve seconds
of compiling (docs/trajectory.md, "Speed")."""

_BACKEND_OPTIONS = "--xla_backend_extra_options"
_FUSION_OPTION = "xla_cpu_use_multi_output_fusion"

MULTI_OUTPUT_FUSION_FLAG = (
    f"{_BACKEND_OPTIONS}={_FUSION_OPTION},xla_cpu_small_while_loop_byte_threshold={SMALL_LOOP_BYTES}"
)
"""The ``XLA_FLAGS`` entry that lets XLA's CPU compiler fuse operations whose results several others
use into one kernel with several outputs, and compile a loop smaller than :data:`SMALL_LOOP_BYTES`
as one kernel. A Runge-Kutta step of the spin-out has many such results (each wheel's slip, load and
force); without fusion the step is about 120 small kernels, with it about 66, whose launches dominate
the run of a loop of kernels (docs/trajectory.md, "Speed").

It is an experimental option of XLA's CPU compiler. With jaxlib 0.10.2 it aborts the process while
compiling some reverse-mode programs (NumPyro's NUTS sampler, the gradient of an occupant's ridedown
acceleration) and takes minutes on a ``vmap`` of tangents through a ``while_loop``
(:func:`invrecon.autodiff.forward_jacobian` takes those one at a time instead), so the command line
uses it only for :data:`MULTI_OUTPUT_FUSION_COMMANDS`, whose compiled functions the tests run with it."""

MULTI_OUTPUT_FUSION_COMMANDS = ("solve", "simulate", "batch", "doe", "sweep")
"""The commands that the command line runs with multi-output fusion."""

MULTI_OUTPUT_FUSION_VARIABLE = "INVRECON_MULTI_OUTPUT_FUSION"
"""Environment variable that switches the command line's multi-output fusion off (``off``, ``0``,
``false``, ``no``)."""


THREADS_VARIABLE = "INVRECON_THREADS"
"""Environment variable capping the threads that one solve runs its starts on (:func:`solve_threads`);
a batch's workers set it to 1."""


def solve_threads() -> int:
    """Threads that one solve may run its Levenberg-Marquardt starts on at once: ``$INVRECON_THREADS``
    where it is a positive integer, else the CPU count. Each compiled call runs on its calling thread,
    so on a machine to itself a solve spreads its starts over the cores; a batch's worker, one per
    core, solves on its own thread only."""
    value = os.environ.get(THREADS_VARIABLE, "").strip()
    if value.isdigit() and int(value) > 0:
        return int(value)
    return os.cpu_count() or 1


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


def write_atomically(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in its folder (made where missing), so that
    a reader, in this process or another, never sees half a file: the caches' files."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".part")
    with os.fdopen(handle, "wb") as stream:
        stream.write(data)
    os.replace(temporary, path)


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


def read_flags(given: str) -> list[str]:
    """The flags of ``given`` (space-separated) that XLA reads: those before its first word that is
    not a flag (``--name`` or ``-name``). XLA silently ignores everything from such a word on: of
    ``"--a=1 b=2 --c=3"`` it takes ``--a`` only."""
    words = given.split()
    end = next((k for k, word in enumerate(words) if not word.startswith("-")), len(words))
    return words[:end]


def with_flags(given: str, added: str) -> str:
    """The flags ``given`` (space-separated) with those of ``added`` that XLA does not read in it
    (:func:`read_flags`, by name), placed where it reads them: after the flags it reads, before the
    rest of ``given``."""
    words, read = given.split(), read_flags(given)
    names = {word.split("=")[0] for word in read}
    missing = [flag for flag in added.split() if flag.split("=")[0] not in names]
    return " ".join(read + missing + words[len(read) :])


def multi_output_fusion_enabled() -> bool:
    """Whether ``XLA_FLAGS`` asks XLA's CPU compiler for multi-output fusion
    (:data:`MULTI_OUTPUT_FUSION_FLAG`) where XLA reads it (:func:`read_flags`)."""
    for flag in read_flags(os.environ.get("XLA_FLAGS", "")):
        name, _, options = flag.partition("=")
        if name == _BACKEND_OPTIONS and _FUSION_OPTION in options.split(","):
            return True
    return False


def multi_output_fusion_environment() -> dict[str, str]:
    """The ``XLA_FLAGS`` that add multi-output fusion to those of the process (none where it is
    there already, or where :data:`MULTI_OUTPUT_FUSION_VARIABLE` switches it off).

    XLA reads ``XLA_FLAGS`` when JAX starts its CPU backend, so a process can set it without importing JAX.
    """
    if multi_output_fusion_enabled():
        return {}
    if os.environ.get(MULTI_OUTPUT_FUSION_VARIABLE, "on").strip().lower() in _OFF:
        return {}
    return {"XLA_FLAGS": with_flags(os.environ.get("XLA_FLAGS", ""), MULTI_OUTPUT_FUSION_FLAG)}


def enable_multi_output_fusion() -> None:
    """Start XLA's CPU backend with multi-output fusion, as the command line does for
    :data:`MULTI_OUTPUT_FUSION_COMMANDS` (see :data:`MULTI_OUTPUT_FUSION_FLAG` for what not to run with it).

    Call it before the first JAX computation of the process: XLA reads its flags once, when the
    backend starts.

    Raises
    ------
    RuntimeError
        If JAX's backend has started already without the flag.
    """
    if multi_output_fusion_enabled():
        return
    from jax._src import xla_bridge

    if xla_bridge.backends_are_initialized():
        raise RuntimeError(
            "enable_multi_output_fusion: JAX's backend has started already, so XLA_FLAGS can no "
            "longer change; call it before the first computation, or set "
            f"XLA_FLAGS={MULTI_OUTPUT_FUSION_FLAG} before starting Python"
        )
    os.environ["XLA_FLAGS"] = with_flags(os.environ.get("XLA_FLAGS", ""), MULTI_OUTPUT_FUSION_FLAG)
