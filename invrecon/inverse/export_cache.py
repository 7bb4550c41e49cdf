"""The solve's large compiled functions kept on disk as ``jax.export`` artefacts, for later processes.

JAX's persistent compilation cache (:mod:`invrecon.config`) spares a later process the XLA
compilation, but JAX still traces and lowers each function to find its entry: for the solve's
spin-out loops (a ``while_loop`` of Runge-Kutta steps under ``vmap`` and ``jvp``) that costs seconds
on every run. An exported function is its lowered StableHLO: read back, it only needs compiling,
which the compilation cache then answers. So :func:`exported_call` keeps one artefact per function,
static arguments, argument shapes, version of the code and ``XLA_FLAGS`` (which choose how some
functions are traced, :func:`invrecon.autodiff.forward_jacobian`), next to the compilation cache.

Even answered by the cache, compiling a large artefact reads its machine code back, which takes
about 0.2 s per MB on a CPU core (a forward-mode Jacobian through the spin-outs, the largest kind,
about 2 s). Each is compiled once per process and kept; :func:`prefetch` starts that in a
background thread, so that the caller can do other work meanwhile.

Processes that share the folder (a batch's workers) take a lock per artefact while one of them makes
and compiles it, so that each function is compiled once, not once a process (:func:`_made`).

It is on where the compilation cache is on (the ``invrecon`` command; a library user by
:func:`invrecon.config.enable_compilation_cache`), and a plain call otherwise. Any failure to
export, write or read an artefact falls back to the plain call: the cache can only save time.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pickle
import threading
from concurrent.futures import Future
from functools import cache
from pathlib import Path

import jax
import numpy as np

from invrecon.config import write_atomically

_LOCK = threading.Lock()
_LOADED: dict[str, Future] = {}
"""Per key, the compiled exported function and its output tree (or the failure to make them)."""


@cache
def source_version() -> str:
    """A digest of invrecon's own source files: an artefact of older code is never used."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def export_dir() -> Path | None:
    """``exported/`` beside JAX's persistent compilation cache, or None when that cache is off."""
    folder = jax.config.jax_compilation_cache_dir
    return Path(folder) / "exported" if folder else None


def exported_call(fun, static: tuple, *args):
    """``fun(*static, *args)``, through an exported artefact where the compilation cache is on.

    Parameters
    ----------
    fun
        A function of the static arguments and then of pytrees of arrays (not jitted, or jitted
        with those static arguments); it must be pure.
    static
        Hashable arguments with a deterministic ``repr`` (they are closed over in the artefact).
    args
        Pytrees of arrays or numbers: the traced arguments.
    """
    folder = export_dir()
    if folder is None:
        return fun(*static, *args)
    try:
        key, leaves, treedef = _flattened(fun, static, args)
        compiled, out_tree = _loaded(folder, key, fun, static, treedef, leaves)
        return jax.tree_util.tree_unflatten(out_tree, compiled(*leaves))
    except Exception:
        # Whatever went wrong with the artefact, the plain call gives the answer (or the real error).
        return fun(*static, *args)


def prefetch(*calls: tuple) -> threading.Thread | None:
    """Start reading (or exporting) and compiling the artefacts of ``calls``, each a tuple
    ``(fun, static, args)`` as :func:`exported_call` takes them, one after the other in a background
    thread, so that a later :func:`exported_call` with arguments of the same shapes finds each ready;
    nothing where the compilation cache is off.

    Reading a large compiled function back from the cache takes seconds (a forward-mode Jacobian
    through the spin-outs: about 2 s on a CPU core); started while the caller does other work (the
    crash3 estimate before the search), it costs the caller nothing where a core is free. A failure
    is left to the later call, which then makes the plain call. Returns the thread (join it before
    the process ends), or None.
    """
    folder = export_dir()
    if folder is None:
        return None

    def load_all() -> None:
        for fun, static, args in calls:
            try:
                key, leaves, treedef = _flattened(fun, static, args)
            except Exception:
                continue
            _loaded(folder, key, fun, static, treedef, leaves, quiet=True)

    thread = threading.Thread(target=load_all, daemon=True)
    thread.start()
    return thread


def _flattened(fun, static: tuple, args: tuple):
    """The artefact's key, the argument leaves (committed arrays, never weakly typed, so that the
    compiled function accepts them) and their tree."""
    leaves, treedef = jax.tree_util.tree_flatten(args)
    leaves = jax.device_put([np.asarray(leaf) for leaf in leaves])
    avals = tuple((leaf.shape, str(leaf.dtype)) for leaf in leaves)
    return _key(fun, static, treedef, avals), leaves, treedef


def _key(fun, static: tuple, treedef, avals) -> str:
    text = repr(
        (
            fun.__module__,
            fun.__qualname__,
            static,
            str(treedef),
            avals,
            jax.__version__,
            jax.default_backend(),
            os.environ.get("XLA_FLAGS", ""),
            source_version(),
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()


def _loaded(folder: Path, key: str, fun, static: tuple, treedef, leaves, quiet: bool = False):
    """The compiled exported function and its output tree, made once per process and key.

    The first caller of a key makes it (:func:`_made`); a caller of the same key meanwhile, in
    another thread, waits for that one rather than make it again. ``quiet``: a failure is kept for the
    callers instead of raised (a background :func:`prefetch`).
    """
    with _LOCK:
        entry = _LOADED.get(key)
        owner = entry is None
        if owner:
            entry = _LOADED[key] = Future()
    if owner:
        try:
            entry.set_result(_made(folder, key, fun, static, treedef, leaves))
        except Exception as err:
            entry.set_exception(err)
    if quiet:
        return None
    return entry.result()


def _made(folder: Path, key: str, fun, static: tuple, treedef, leaves):
    """Read the artefact from disk, or export it and write it; then compile it (which the
    compilation cache answers where an earlier process compiled it).

    Under a lock that the processes sharing the folder take for this key (:func:`_one_process_at_a_time`):
    where several start on the same function at once (a batch's workers on their first case of a
    structure), one exports and compiles it while the others compile other functions, or wait, and
    then find it in the caches, so that each function is compiled once rather than once a process."""
    with _one_process_at_a_time(folder / f"{key}.lock"):
        path = folder / f"{key}.jax"
        if path.is_file():
            exported_bytes, out_tree = pickle.loads(path.read_bytes())
            exported = jax.export.deserialize(bytearray(exported_bytes))
        else:
            exported, out_tree = _export(fun, static, treedef, leaves)
            write_atomically(path, pickle.dumps((bytes(exported.serialize()), out_tree)))
        shapes = [jax.ShapeDtypeStruct(leaf.shape, leaf.dtype) for leaf in leaves]
        return jax.jit(exported.call).lower(*shapes).compile(), out_tree


@contextlib.contextmanager
def _one_process_at_a_time(path: Path):
    """Hold an exclusive lock on the file ``path`` (made where missing) while the block runs; no lock
    where the platform has no ``fcntl`` (the processes then compile side by side, as without it).

    The holder never waits for another lock, so processes that each hold one go on."""
    try:
        import fcntl
    except ImportError:
        yield
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as handle:
        fcntl.flock(handle, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _export(fun, static: tuple, treedef, leaves):
    out_tree = []

    def flat(*flat_leaves):
        result = fun(*static, *jax.tree_util.tree_unflatten(treedef, flat_leaves))
        out_leaves, tree = jax.tree_util.tree_flatten(result)
        out_tree.append(tree)
        return out_leaves

    shapes = [jax.ShapeDtypeStruct(leaf.shape, leaf.dtype) for leaf in leaves]
    exported = jax.export.export(jax.jit(flat))(*shapes)
    return exported, out_tree[0]
