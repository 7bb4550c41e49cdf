"""Time-step convergence of the trajectory model on the SAE 2020-01-0639 Accord spin-out.

Prints the rest state for a range of steps against a 0.25 ms reference, for the nominal run and for
two corners of the DOE design (steer +5 deg with aerodynamics on; steer -5 deg, friction 0.65).
Run: ``python benchmarks/trajectory_convergence.py``.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax
import jax.numpy as jnp

from invrecon.case import load_case
from invrecon.config import enable_float64
from invrecon.models.trajectory import Settings, rest_state_forward
from invrecon.units import FOOT, to_si
from invrecon.vehicle import Aerodynamics
from invrecon.workflows.inputs import initial_state, scene_from_case, vehicle_model, wheel_conditions

enable_float64()

CASE = Path(__file__).resolve().parents[1] / "cases" / "sae_2020_0639_accord_nominal.toml"
STEPS = (0.02, 0.0125, 0.01, 0.005, 0.002, 0.001, 0.0005)
REFERENCE = 0.00025


def variants():
    case = load_case(CASE)
    spec = case.vehicles[0]
    vehicle, wheels = vehicle_model(spec), wheel_conditions(spec)
    scene, initial = scene_from_case(case), initial_state(spec)
    yield "nominal", (vehicle, wheels, scene, initial)
    aero = Aerodynamics(
        frontal_drag_area=0.4 * to_si("25 ft^2", "area"),
        side_drag_area=0.8 * to_si("60 ft^2", "area"),
        side_force_arm=to_si("0.76 ft", "length"),
    )
    steer = math.radians(5.0)
    right = dataclasses.replace(wheels, steer=jnp.array([steer, steer, 0.0, 0.0]))
    yield "steer +5 deg, aero on", (dataclasses.replace(vehicle, aerodynamics=aero), right, scene, initial)
    left = dataclasses.replace(wheels, steer=jnp.array([-steer, -steer, 0.0, 0.0]))
    yield "steer -5 deg, friction 0.65", (vehicle, left, dataclasses.replace(scene, friction=0.65), initial)


def main() -> None:
    run = jax.jit(rest_state_forward, static_argnames="settings")
    print("dt [ms] | x [ft]   y [ft]   heading [deg] | |dx| [ft] |dy| [ft] |dheading| [deg] vs 0.25 ms")
    for name, args in variants():
        reference = run(*args, settings=Settings(dt=REFERENCE)).state
        print(f"-- {name}")
        for dt in STEPS:
            rest = run(*args, settings=Settings(dt=dt)).state
            x, y = float(rest.x) / FOOT, float(rest.y) / FOOT
            heading = math.degrees(float(rest.heading))
            dx = abs(float(rest.x - reference.x)) / FOOT
            dy = abs(float(rest.y - reference.y)) / FOOT
            dh = abs(math.degrees(float(rest.heading - reference.heading)))
            print(f"{dt * 1e3:7.2f} | {x:7.2f} {y:8.2f} {heading:9.2f} | {dx:8.3f} {dy:8.3f} {dh:8.3f}")


if __name__ == "__main__":
    main()
