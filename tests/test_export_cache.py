"""Exported artefacts of the solve's compiled functions: the same answers, from memory or from disk."""

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.inverse import export_cache


class _Out(NamedTuple):
    total: jax.Array
    scaled: jax.Array


def _model(power: int, tree: dict, weight):
    """A stand-in for a solver entry point: a static integer, a pytree and a scalar."""
    return _Out(jnp.sum(tree["x"] ** power) * weight, tree["y"] * weight)


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setattr(export_cache, "export_dir", lambda: tmp_path)
    monkeypatch.setattr(export_cache, "_LOADED", {})
    return tmp_path


def _arguments():
    return {"x": jnp.arange(4.0), "y": jnp.ones((2, 3))}, 2.5


def test_plain_call_where_the_cache_is_off(monkeypatch):
    monkeypatch.setattr(export_cache, "export_dir", lambda: None)
    out = export_cache.exported_call(_model, (2,), *_arguments())
    assert float(out.total) == pytest.approx(2.5 * 14.0)


def test_exported_call_equals_the_plain_call_and_is_read_back_from_disk(folder):
    tree, weight = _arguments()
    expected = _model(3, tree, weight)
    first = export_cache.exported_call(_model, (3,), tree, weight)
    assert isinstance(first, _Out)
    np.testing.assert_array_equal(first.total, expected.total)
    np.testing.assert_array_equal(first.scaled, expected.scaled)
    (artefact,) = folder.glob("*.jax")
    export_cache._LOADED.clear()
    again = export_cache.exported_call(_model, (3,), tree, weight)
    np.testing.assert_array_equal(again.total, expected.total)
    assert list(folder.glob("*.jax")) == [artefact]


def test_each_static_argument_and_shape_has_its_own_artefact(folder):
    tree, weight = _arguments()
    export_cache.exported_call(_model, (2,), tree, weight)
    export_cache.exported_call(_model, (3,), tree, weight)
    export_cache.exported_call(_model, (2,), {"x": jnp.arange(5.0), "y": tree["y"]}, weight)
    assert len(list(folder.glob("*.jax"))) == 3


def test_a_damaged_artefact_falls_back_to_the_plain_call(folder):
    tree, weight = _arguments()
    export_cache.exported_call(_model, (2,), tree, weight)
    (artefact,) = folder.glob("*.jax")
    artefact.write_bytes(b"not an artefact")
    export_cache._LOADED.clear()
    out = export_cache.exported_call(_model, (2,), tree, weight)
    assert float(out.total) == pytest.approx(2.5 * 14.0)


def test_a_prefetched_artefact_is_made_once_and_gives_the_plain_answer(folder, monkeypatch):
    tree, weight = _arguments()
    made = []
    real = export_cache._made
    monkeypatch.setattr(export_cache, "_made", lambda *a, **k: made.append(a[1]) or real(*a, **k))
    export_cache.prefetch((_model, (2,), (tree, weight)))
    out = export_cache.exported_call(_model, (2,), tree, weight)
    np.testing.assert_array_equal(out.total, _model(2, tree, weight).total)
    export_cache.exported_call(_model, (2,), tree, weight)
    assert len(made) == 1
    assert len(list(folder.glob("*.jax"))) == 1


def test_callers_of_one_artefact_in_several_threads_share_one_load(folder, monkeypatch):
    tree, weight = _arguments()
    made = []
    real = export_cache._made
    monkeypatch.setattr(export_cache, "_made", lambda *a, **k: made.append(a[1]) or real(*a, **k))
    with ThreadPoolExecutor(max_workers=4) as pool:
        outs = list(pool.map(lambda _: export_cache.exported_call(_model, (3,), tree, weight), range(4)))
    assert len(made) == 1
    for out in outs:
        np.testing.assert_array_equal(out.total, _model(3, tree, weight).total)


def test_prefetch_does_nothing_where_the_cache_is_off(monkeypatch):
    monkeypatch.setattr(export_cache, "export_dir", lambda: None)
    monkeypatch.setattr(export_cache, "_LOADED", {})
    export_cache.prefetch((_model, (2,), _arguments()))
    assert export_cache._LOADED == {}


def test_a_failed_prefetch_leaves_the_call_to_the_plain_function(folder, monkeypatch):
    def broken(*args, **kwargs):
        raise RuntimeError("no artefact")

    monkeypatch.setattr(export_cache, "_made", broken)
    tree, weight = _arguments()
    export_cache.prefetch((_model, (2,), (tree, weight)))
    out = export_cache.exported_call(_model, (2,), tree, weight)
    assert float(out.total) == pytest.approx(2.5 * 14.0)
    assert list(folder.glob("*.jax")) == []


_TRACED_ONCE = """
import sys, time
from invrecon.config import enable_compilation_cache, enable_float64
enable_compilation_cache(sys.argv[1])
enable_float64()
import jax.numpy as jnp
from invrecon.inverse.export_cache import exported_call

def slow(x):
    print("traced", flush=True)
    time.sleep(2.0)  # long enough for the other process to ask for the same function meanwhile
    return jnp.sin(x) * 2.0

print(repr(float(exported_call(slow, (), jnp.arange(3.0)).sum())))
"""


def test_processes_sharing_a_cache_make_each_artefact_once(tmp_path):
    # Two processes start on the same function at once: one exports and compiles it, the other waits
    # for its lock and then reads the artefact (no trace of its own), with the same answer.
    command = [sys.executable, "-c", _TRACED_ONCE, str(tmp_path / "jax")]
    runs = [
        subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    outputs = [run.communicate(timeout=300) for run in runs]
    assert [run.returncode for run in runs] == [0, 0], [err[-2000:] for _, err in outputs]
    lines = [out.split() for out, _ in outputs]
    assert sum(words.count("traced") for words in lines) == 1
    assert lines[0][-1] == lines[1][-1]
    assert float(lines[0][-1]) == pytest.approx(2.0 * np.sum(np.sin(np.arange(3.0))), rel=1e-14)
