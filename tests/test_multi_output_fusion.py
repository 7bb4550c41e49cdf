"""XLA's multi-output fusion: the command line's flag, and forward-mode Jacobians in both tracings."""

import json
import os
import subprocess
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from invrecon.autodiff import forward_jacobian
from invrecon.config import (
    MULTI_OUTPUT_FUSION_FLAG,
    MULTI_OUTPUT_FUSION_VARIABLE,
    enable_multi_output_fusion,
    multi_output_fusion_enabled,
    multi_output_fusion_environment,
    read_flags,
    with_flags,
)
from invrecon.models.trajectory import Settings, rest_state_forward
from invrecon.units import MPH

from .conftest import ACCORD


def test_the_command_line_adds_the_flag_to_those_given(monkeypatch):
    monkeypatch.setenv("XLA_FLAGS", "--xla_force_host_platform_device_count=2")
    monkeypatch.delenv(MULTI_OUTPUT_FUSION_VARIABLE, raising=False)
    assert multi_output_fusion_environment() == {
        "XLA_FLAGS": f"--xla_force_host_platform_device_count=2 {MULTI_OUTPUT_FUSION_FLAG}"
    }
    monkeypatch.setenv(MULTI_OUTPUT_FUSION_VARIABLE, "off")
    assert multi_output_fusion_environment() == {}
    monkeypatch.setenv("XLA_FLAGS", MULTI_OUTPUT_FUSION_FLAG)
    monkeypatch.delenv(MULTI_OUTPUT_FUSION_VARIABLE)
    assert multi_output_fusion_environment() == {}


def test_enabling_it_after_the_backend_started_is_an_error(monkeypatch):
    jnp.zeros(1).block_until_ready()
    monkeypatch.setenv("XLA_FLAGS", "")
    with pytest.raises(RuntimeError, match="before the first computation"):
        enable_multi_output_fusion()


def test_flags_are_added_where_xla_reads_them(monkeypatch):
    # XLA stops reading XLA_FLAGS at the first word that is not a flag (the common
    # "intra_op_parallelism_threads=1"): an added flag goes before it, and a flag after it counts as absent.
    recipe = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    assert read_flags(recipe) == ["--xla_cpu_multi_thread_eigen=false"]
    assert with_flags(recipe, MULTI_OUTPUT_FUSION_FLAG).split() == [
        "--xla_cpu_multi_thread_eigen=false",
        MULTI_OUTPUT_FUSION_FLAG,
        "intra_op_parallelism_threads=1",
    ]
    monkeypatch.delenv(MULTI_OUTPUT_FUSION_VARIABLE, raising=False)
    monkeypatch.setenv("XLA_FLAGS", f"{recipe} {MULTI_OUTPUT_FUSION_FLAG}")
    assert not multi_output_fusion_enabled()
    assert read_flags(multi_output_fusion_environment()["XLA_FLAGS"])[-1] == MULTI_OUTPUT_FUSION_FLAG


def test_a_new_worker_process_runs_with_one_thread_and_the_fusion_flag():
    # A Dask worker started with the common recipe gets both flags where XLA reads them with its first
    # chunk; a process whose backend has started keeps its flags.
    env = {k: v for k, v in os.environ.items() if k != MULTI_OUTPUT_FUSION_VARIABLE}
    env["XLA_FLAGS"] = "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1"
    code = (
        "import os; from invrecon.batch.worker import prepare_worker; prepare_worker(); "
        "print(os.environ['XLA_FLAGS'])"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert read_flags(out.stdout) == ["--xla_cpu_multi_thread_eigen=false", MULTI_OUTPUT_FUSION_FLAG]
    code = "import jax, os; jax.numpy.zeros(1).block_until_ready(); " + code.split("; ", 1)[1]
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
    assert MULTI_OUTPUT_FUSION_FLAG not in out.stdout


def test_the_batch_workers_thread_flags_join_the_fusion_flag():
    joined = with_flags(MULTI_OUTPUT_FUSION_FLAG, "--xla_cpu_multi_thread_eigen=false")
    assert joined.split() == [MULTI_OUTPUT_FUSION_FLAG, "--xla_cpu_multi_thread_eigen=false"]
    assert with_flags("--xla_cpu_multi_thread_eigen=true", "--xla_cpu_multi_thread_eigen=false") == (
        "--xla_cpu_multi_thread_eigen=true"
    )


def _loop(x):
    """A small function with a while loop, and an output tree, to differentiate."""

    def body(carry):
        k, y = carry
        return k + 1, y + 0.1 * jnp.sin(y) * x[0] + 0.05 * x[1] ** 2

    _, y = jax.lax.while_loop(lambda c: c[0] < 20, body, (0, x))
    return {"y": y, "sum": jnp.sum(y * x)}


@pytest.mark.parametrize("flags", ["", MULTI_OUTPUT_FUSION_FLAG])
def test_forward_jacobian_is_jacfwd_traced_either_way(flags, monkeypatch):
    # vmap over the tangents without the flag, one tangent at a time (lax.map) with it.
    monkeypatch.setenv("XLA_FLAGS", flags)
    x = jnp.array([0.7, -0.3, 1.1])
    value, jacobian = jax.jit(lambda x: forward_jacobian(_loop, x))(x)
    for name, expected in jax.jacfwd(_loop)(x).items():
        np.testing.assert_allclose(jacobian[name], expected, rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(value[name], _loop(x)[name], rtol=1e-14)


def _flags_of_the_command(*words: str) -> str:
    """``XLA_FLAGS`` as the ``invrecon`` entry point leaves it for a command (here asked for --help)."""
    unset = ("XLA_FLAGS", MULTI_OUTPUT_FUSION_VARIABLE)
    environment = {k: v for k, v in os.environ.items() if k not in unset}
    script = "\n".join(
        [
            "import os, sys",
            "from invrecon.cli import main",
            f"sys.argv = ['invrecon', *{list(words)!r}, '--help']",
            "try:\n    main()\nexcept SystemExit:\n    pass",
            "print('XLA_FLAGS=' + os.environ.get('XLA_FLAGS', ''))",
        ]
    )
    command = [sys.executable, "-c", script]
    out = subprocess.run(command, env=environment, capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1].removeprefix("XLA_FLAGS=")


def test_the_command_line_fuses_for_the_commands_that_simulate_spin_outs_only():
    assert _flags_of_the_command("solve") == MULTI_OUTPUT_FUSION_FLAG
    assert _flags_of_the_command("posterior") == ""


def test_the_command_lines_fused_solve_converges_and_covers_the_true_speeds():
    # The README's main job as the `invrecon` script runs it: with multi-output fusion, cache off.
    unset = ("XLA_FLAGS", MULTI_OUTPUT_FUSION_VARIABLE)
    environment = {k: v for k, v in os.environ.items() if k not in unset} | {"INVRECON_CACHE_DIR": "off"}
    case = str(Path(__file__).resolve().parents[1] / "cases" / "intersection_honda_crownvic.toml")
    arguments = ["invrecon", "solve", case, "--json"]
    script = f"import sys; from invrecon.cli import main; sys.argv = {arguments!r}; main()"
    out = subprocess.run([sys.executable, "-c", script], env=environment, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    result = json.loads(out.stdout)
    assert result["converged"]
    true_speed = 50.0 * MPH  # both cars (the case file's comment)
    for vehicle in result["vehicles"].values():
        speed = vehicle["impact_speed_mps"]
        assert speed["lo"] < true_speed < speed["hi"]
        assert speed["value"] == pytest.approx(true_speed, rel=0.01)


SPIN_OUTS_AS_ONE_KERNEL = """
import sys
import jax, jax.numpy as jnp
from invrecon.case import load_case
from invrecon.config import enable_float64, enable_multi_output_fusion
enable_multi_output_fusion()
enable_float64()
from invrecon.models.trajectory import Settings, rest_state_forward
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

case = load_case(sys.argv[1])
spec = case.vehicles[0]
args = (vehicle_model(spec), wheel_conditions(spec), scene_from_case(case), initial_state(spec))
one = jax.jit(rest_state_forward, static_argnums=4).lower(*args, Settings()).compile()
two_starts = jax.tree_util.tree_map(lambda a: jnp.stack([a, a]), args[3])
two = jax.jit(jax.vmap(rest_state_forward, in_axes=(None, None, None, 0, None)), static_argnums=4)
two = two.lower(*args[:3], two_starts, Settings()).compile()
for program in (one, two):
    calls = [line for line in program.as_text().splitlines() if "xla_cpu_small_call" in line]
    print(sum(line.split("= ", 1)[1].startswith(("(f64[6]", "(f64[2,6]")) for line in calls))
rest = one(*args)
print(repr([float(rest.state.x), float(rest.state.y), float(rest.state.heading), float(rest.time)]))
"""


def test_one_spin_out_runs_as_one_kernel_with_the_command_lines_flag(accord):
    # With MULTI_OUTPUT_FUSION_FLAG, XLA's CPU compiler emits a loop under SMALL_LOOP_BYTES as one
    # kernel (a call marked xla_cpu_small_call): one spin-out's stepping loop, whose state is f64[6], is
    # such a call; the loop of two spin-outs (f64[2,6]) is not. The arithmetic is unchanged: the same
    # rest as this process's, which runs without the flag.
    environment = {
        k: v for k, v in os.environ.items() if k not in ("XLA_FLAGS", MULTI_OUTPUT_FUSION_VARIABLE)
    }
    command = [sys.executable, "-c", SPIN_OUTS_AS_ONE_KERNEL, str(ACCORD)]
    out = subprocess.run(command, env=environment, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr[-2000:]
    one, two, rest = out.stdout.strip().splitlines()[-3:]
    assert (int(one), int(two)) == (1, 0)
    vehicle, wheels, scene, start = accord
    expected = jax.jit(rest_state_forward, static_argnums=4)(vehicle, wheels, scene, start, Settings())
    x, y, heading, stop_time = json.loads(rest)
    state = expected.state
    np.testing.assert_allclose([x, y, heading], [state.x, state.y, state.heading], rtol=1e-12, atol=1e-12)
    assert stop_time == pytest.approx(float(expected.time), rel=1e-12)
