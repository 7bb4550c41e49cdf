"""Speed and memory of the trajectory model on the SAE 2020-01-0639 Accord spin-out.

Measures, in one run on this machine:

- the time of one compiled simulation to rest (``rest_state_forward`` and the differentiable
  ``rest_state``), median of repeated calls;
- the throughput of a ``vmap``ped batch of parameter sets drawn over the DOE study's factor ranges
  (Table 1: stiffnesses, weight, yaw inertia, CG height, friction, steer, initial velocities), keeping
  rest states only, sharded over the host's CPU devices;
- the peak resident memory of the process after the batch;
- the same model written plainly with NumPy and ``scipy.integrate.solve_ivp`` (RK45 with a terminal
  stop event), on the same case, and the ratio of its time to the compiled JAX run.

Run: ``python benchmarks/trajectory.py [--batch 10000] [--compare]``. Uses float64 and the default
step, with XLA's multi-output fusion on, as the command line runs (``--fusion off`` without it);
``--compare`` first runs the same measurements without it in a fresh process and prints the ratios.
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

# One XLA CPU device per core, so a batch can be spread over both (set before JAX starts).
os.environ.setdefault("XLA_FLAGS", f"--xla_force_host_platform_device_count={os.cpu_count() or 1}")

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec
from scipy.integrate import solve_ivp

from invrecon.case import load_case
from invrecon.config import enable_float64, enable_multi_output_fusion
from invrecon.models.tires import ROLLING_SPEED_FLOOR, SIGN_SPEED
from invrecon.models.trajectory import (
    Settings,
    rest_state,
    rest_state_forward,
    separation_state,
    steps_taken,
)
from invrecon.units import FOOT, to_si
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

enable_float64()

CASE = Path(__file__).resolve().parents[1] / "cases" / "sae_2020_0639_accord_nominal.toml"


def median_time(function, repeats: int) -> float:
    """Median wall time [s] of ``function()`` over ``repeats`` calls (it must block)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def doe_parameter_sets(count: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Uniform draws over SAE 2020-01-0639 Table 1's low-high ranges (SI)."""
    rng = np.random.default_rng(seed)

    def uniform(low, high, kind):
        return rng.uniform(to_si(low, kind), to_si(high, kind), count)

    return {
        "cornering_stiffness": uniform("12350 lbf/rad", "13650 lbf/rad", "cornering_stiffness"),
        "longitudinal_stiffness": uniform("9500 lbf", "10500 lbf", "force"),
        "mass": uniform("3027 lbf", "3345 lbf", "mass"),
        "yaw_inertia": uniform("1900 lbf*ft*s^2", "2100 lbf*ft*s^2", "yaw_inertia"),
        "cg_height": uniform("1.71 ft", "1.81 ft", "length"),
        "friction": rng.uniform(0.65, 0.75, count),
        "steer": uniform("-5 deg", "5 deg", "angle"),
        "lateral_velocity": uniform("17.71 ft/s", "18.62 ft/s", "speed"),
        "forward_velocity": uniform("57.56 ft/s", "60.51 ft/s", "speed"),
        "yaw_rate": -uniform("425.71 deg/s", "447.48 deg/s", "angular_velocity"),
    }


def batch_runner(vehicle, wheels, scene, settings):
    """A function of one parameter set (a dict of scalars) returning the rest (x, y, heading)."""

    def run(p):
        v = dataclasses.replace(
            vehicle,
            mass=p["mass"],
            yaw_inertia=p["yaw_inertia"],
            cg_height=p["cg_height"],
            tire=dataclasses.replace(
                vehicle.tire,
                cornering_stiffness=p["cornering_stiffness"],
                longitudinal_stiffness=p["longitudinal_stiffness"],
            ),
        )
        w = dataclasses.replace(wheels, steer=jnp.stack([p["steer"], p["steer"], 0.0, 0.0]))
        s = dataclasses.replace(scene, friction=p["friction"])
        start = separation_state(
            0.0, 0.0, -jnp.pi / 2, p["forward_velocity"], p["lateral_velocity"], p["yaw_rate"]
        )
        rest = rest_state_forward(v, w, s, start, settings)
        return jnp.stack([rest.state.x, rest.state.y, rest.state.heading, rest.time])

    return run


# --- The same model written plainly with NumPy and SciPy --------------------------------------------


def numpy_model(spec, friction: float):
    """The right-hand side of the spin-out in NumPy (the physics of invrecon.models, hand-written)."""
    vehicle = vehicle_model(spec)
    wheels = wheel_conditions(spec)
    m = float(vehicle.mass)
    inertia = float(vehicle.yaw_inertia)
    pos = np.asarray(vehicle.wheel_positions)
    wx, wy = pos[:, 0], pos[:, 1]
    static = np.asarray(vehicle.static_wheel_loads())
    h, rcd = float(vehicle.cg_height), float(vehicle.roll_couple_distribution)
    pitch = np.array([-0.5, -0.5, 0.5, 0.5]) * m * h / float(vehicle.wheelbase)
    roll = np.array([1.0, -1.0, 0.0, 0.0]) * rcd * m * h / float(vehicle.front_track) + np.array(
        [0.0, 0.0, 1.0, -1.0]
    ) * (1.0 - rcd) * m * h / float(vehicle.rear_track)
    c_alpha = float(vehicle.tire.cornering_stiffness)
    c_s = float(vehicle.tire.longitudinal_stiffness)
    drag, slip = np.asarray(wheels.drag), np.asarray(wheels.slip)
    locked, steer = np.asarray(wheels.locked), np.asarray(wheels.steer)
    cd, sd = np.cos(steer), np.sin(steer)
    mu = friction * float(vehicle.tire.friction_multiplier)

    def forces(u, v, normal):
        direction = u / np.sqrt(u * u + SIGN_SPEED**2)
        peak_share = np.sqrt(np.maximum(mu * mu - (drag * direction) ** 2, 1e-12))
        kx = c_s * slip / (1 - slip)
        ky = c_alpha * v / (np.sqrt(u * u + ROLLING_SPEED_FLOOR**2) * (1 - slip))
        k = np.sqrt(kx * kx + ky * ky + 1e-18)
        limit = 3 * peak_share * normal
        kc = np.clip(k, -limit, limit)
        brush = (kc - kc * np.abs(kc) / limit + kc**3 / (3 * limit * limit)) / k
        speed = np.sqrt(u * u + v * v + SIGN_SPEED**2)
        fx = locked * (-mu * normal * u / speed) + (1 - locked) * (-(drag * normal + brush * kx) * direction)
        fy = locked * (-mu * normal * v / speed) + (1 - locked) * (-brush * ky)
        return fx, fy

    def rhs(_, state):
        _x, _y, psi, vx, vy, r = state
        c, s = np.cos(psi), np.sin(psi)
        u, v = vx * c + vy * s, -vx * s + vy * c
        wu, wv = u - r * wy, v + r * wx
        pu, pv = wu * cd + wv * sd, -wu * sd + wv * cd
        ax = ay = 0.0
        for _ in range(4):  # quasi-static load transfer by fixed point
            normal = np.maximum(static + pitch * ax + roll * ay, 0.0)
            fxw, fyw = forces(pu, pv, normal)
            fx, fy = fxw * cd - fyw * sd, fxw * sd + fyw * cd
            ax, ay = fx.sum() / m, fy.sum() / m
        moment = (wx * fy - wy * fx).sum()
        return [vx, vy, r, ax * c - ay * s, ax * s + ay * c, moment / inertia]

    return rhs


def scipy_rest(spec, friction: float, settings: Settings):
    """Rest state by ``solve_ivp`` (RK45, rtol 1e-8) with a terminal event at the stop criteria."""
    rhs = numpy_model(spec, friction)
    sep = spec.separation
    start = separation_state(
        sep.x, sep.y, sep.heading, sep.forward_velocity, sep.lateral_velocity, sep.yaw_rate
    )

    def stopped(_, state):
        speed = np.hypot(state[3], state[4])
        return max(speed / settings.stop_speed, abs(state[5]) / settings.stop_yaw_rate) - 1.0

    stopped.terminal = True
    stopped.direction = -1
    solution = solve_ivp(
        rhs,
        (0.0, settings.max_time),
        np.asarray(start.as_array()),
        method="RK45",
        rtol=1e-8,
        atol=1e-8,
        events=stopped,
    )
    return solution.y[:, -1], solution.t[-1], solution.nfev


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=10_000, help="parameter sets in the vmapped batch")
    parser.add_argument("--repeats", type=int, default=50, help="repeats of the single-run timing")
    parser.add_argument("--fusion", choices=("on", "off"), default="on", help="XLA's multi-output fusion")
    parser.add_argument("--compare", action="store_true", help="also measure with --fusion off, first")
    args = parser.parse_args()
    baseline = _baseline(args) if args.compare else None
    if args.fusion == "on":
        enable_multi_output_fusion()  # before the first computation

    case = load_case(CASE)
    spec = case.vehicles[0]
    vehicle, wheels = vehicle_model(spec), wheel_conditions(spec)
    scene, initial = scene_from_case(case), initial_state(spec)
    settings = Settings()
    rows = []

    fast = jax.jit(rest_state_forward, static_argnames="settings")
    differentiable = jax.jit(rest_state, static_argnames="settings")
    start = time.perf_counter()
    rest = jax.block_until_ready(fast(vehicle, wheels, scene, initial, settings=settings))
    compile_fast = time.perf_counter() - start
    jax.block_until_ready(differentiable(vehicle, wheels, scene, initial, settings=settings))
    one_fast = median_time(
        lambda: jax.block_until_ready(fast(vehicle, wheels, scene, initial, settings=settings)),
        args.repeats,
    )
    one_diff = median_time(
        lambda: jax.block_until_ready(differentiable(vehicle, wheels, scene, initial, settings=settings)),
        args.repeats,
    )
    rows.append(("compile + first run (rest_state_forward)", f"{compile_fast:.2f} s"))
    rows.append(("one spin-out, rest_state_forward (while loop)", f"{one_fast * 1e3:.3f} ms"))
    rows.append(("one spin-out, rest_state (differentiable)", f"{one_diff * 1e3:.3f} ms"))
    steps = steps_taken(float(rest.time), settings.dt)
    rows.append(("steps to rest at the default dt", f"{steps} x {settings.dt * 1e3:g} ms"))

    base_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    params = doe_parameter_sets(args.batch)
    devices = jax.devices()
    count = args.batch - args.batch % len(devices)
    params = {k: v[:count] for k, v in params.items()}
    mesh = jax.make_mesh((len(devices),), ("batch",), axis_types=(jax.sharding.AxisType.Auto,))
    sharding = NamedSharding(mesh, PartitionSpec("batch"))
    params = jax.device_put(params, sharding)
    batched = jax.jit(jax.vmap(batch_runner(vehicle, wheels, scene, settings)))
    jax.block_until_ready(batched(params))
    start = time.perf_counter()
    out = jax.block_until_ready(batched(params))
    batch_time = time.perf_counter() - start
    peak_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out = np.asarray(out)
    rows.append((f"batch of {count} (vmap, {len(devices)} CPU devices)", f"{batch_time:.2f} s"))
    rows.append(("batch throughput", f"{count / batch_time:,.0f} trajectories/s"))
    rows.append(("peak resident memory (process)", f"{peak_rss:,.0f} MiB (before batch {base_rss:,.0f} MiB)"))
    rows.append(("batch rest x spread (ft)", f"{out[:, 0].min() / FOOT:.1f} to {out[:, 0].max() / FOOT:.1f}"))
    rows.append(("all finite", str(bool(np.isfinite(out).all()))))

    start = time.perf_counter()
    scipy_state, scipy_time_to_rest, nfev = scipy_rest(spec, case.scene.friction, settings)
    scipy_time = time.perf_counter() - start
    scipy_time = min(scipy_time, median_time(lambda: scipy_rest(spec, case.scene.friction, settings), 3))
    rows.append(
        (
            "NumPy + solve_ivp (RK45, rtol 1e-8), one spin-out",
            f"{scipy_time * 1e3:.1f} ms ({nfev} evaluations)",
        )
    )
    rows.append(("speed-up of rest_state_forward over NumPy/SciPy", f"{scipy_time / one_fast:.0f}x"))
    rows.append(
        (
            "rest (x, y ft; heading deg): invrecon / SciPy",
            f"({float(rest.state.x) / FOOT:.2f}, {float(rest.state.y) / FOOT:.2f}, "
            f"{np.degrees(float(rest.state.heading)):.1f}) / ({scipy_state[0] / FOOT:.2f}, "
            f"{scipy_state[1] / FOOT:.2f}, {np.degrees(scipy_state[2]):.1f})",
        )
    )
    rows.append(("time to rest: invrecon / SciPy", f"{float(rest.time):.3f} s / {scipy_time_to_rest:.3f} s"))

    width = max(len(name) for name, _ in rows)
    print(
        f"invrecon trajectory benchmark (JAX {jax.__version__}, {os.cpu_count()} CPUs, float64, "
        f"multi-output fusion {args.fusion})"
    )
    for name, value in rows:
        print(f"  {name:<{width}}  {value}")
    if baseline is not None:
        print("against multi-output fusion off (measured first, in a fresh process):")
        for name, value in rows:
            if name in baseline and name in RATIO_ROWS:
                ratio = _number(baseline[name]) / _number(value)
                print(f"  {name:<{width}}  {baseline[name]} off; off / on = {ratio:.2f}")
    sys.stdout.flush()


RATIO_ROWS = (
    "compile + first run (rest_state_forward)",
    "one spin-out, rest_state_forward (while loop)",
    "one spin-out, rest_state (differentiable)",
    "batch throughput",
)
"""The rows whose values ``--compare`` sets against the baseline's (throughput: the inverse ratio)."""


def _number(text: str) -> float:
    value = float(re.match(r"[\d,.]+", text).group().replace(",", ""))
    return 1.0 / value if "/s" in text else value


def _baseline(args) -> dict[str, str]:
    """The rows of this benchmark with multi-output fusion off, from a fresh process."""
    command = [
        sys.executable,
        __file__,
        "--fusion",
        "off",
        "--batch",
        str(args.batch),
        "--repeats",
        str(args.repeats),
    ]
    out = subprocess.run(command, capture_output=True, text=True, check=True).stdout
    rows = {}
    for line in out.splitlines()[1:]:
        name, _, value = line.strip().partition("  ")
        rows[name.strip()] = value.strip()
    return rows


if __name__ == "__main__":
    main()
