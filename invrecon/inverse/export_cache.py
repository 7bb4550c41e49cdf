"""The solve's large compiled functions kept on disk as ``jax.export`` artefacts, for later processes.

JAX's persistent compilation cache (:mod:`invrecon.config`) spares a later process the XLA
compilation, but JAX still traces and lowers each function to find its entry: for the solve's
spin-out loops (a ``while_loop`` of Runge-Kutta steps under ``vmap`` and ``jvp``) that costs seconds
on every run. An exported function is its lowered StableHLO: read back, it only needs compiling,
which the compilation cache then answers. So :func:`exported_call` keeps one artefact per function,
static arguments, argument shapes and version of the code, next to the compilation cache.

It is on where the compilation cache is on (the ``invrecon`` command; a library user by
:func:`invrecon.config.enable_compilation_cache`), and a plain call otherwise. Any failure to
export, write or read an artefact falls back to the plain call: the cache can only save time.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
import threading
from functools import cache
from pathlib import Path

import jax
import jax.numpy as jnp

_LOCK = threading.Lock()
_LOADED: dict[str, tuple] = {}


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
    leaves, treedef = jax.tree_util.tree_flatten(args)
    leaves = [jnp.asarray(leaf) for leaf in leaves]
    avals = tuple((leaf.shape, str(leaf.dtype)) for leaf in leaves)
    key = _key(fun, static, treedef, avals)
    try:
        exported, out_tree = _artefact(folder, key, fun, static, treedef, leaves)
        return jax.tree_util.tree_unflatten(out_tree, exported.call(*leaves))
    except Exception:
        # Whatever went wrong with the artefact, the plain call gives the answer (or the real error).
        return fun(*static, *args)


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
            source_version(),
        )
    )
    return hashlib.sha256(text.encode()).hexdigest()


def _artefact(folder: Path, key: str, fun, static: tuple, treedef, leaves):
    """The exported function and its output tree: from memory, from disk, or exported and written."""
    with _LOCK:
        if key in _LOADED:
            return _LOADED[key]
        path = folder / f"{key}.jax"
        if path.is_file():
            exported_bytes, out_tree = pickle.loads(path.read_bytes())
            loaded = (jax.export.deserialize(bytearray(exported_bytes)), out_tree)
        else:
            loaded = _export(fun, static, treedef, leaves)
            _write(path, pickle.dumps((bytes(loaded[0].serialize()), loaded[1])))
        _LOADED[key] = loaded
        return loaded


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


def _write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (a reader never sees half a file)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".part")
    with os.fdopen(handle, "wb") as stream:
        stream.write(data)
    os.replace(temporary, path)
