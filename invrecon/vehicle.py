"""Vehicle, tire and wheel layout as JAX pytrees (SI units), with derived quantities.

Axes are SAE: the vehicle frame has x forward, y right, z down. Wheels are ordered left front, right
front, left rear, right rear (``WHEEL_NAMES``); their positions are relative to the CG.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jax import Array

from invrecon.units import STANDARD_GRAVITY

WHEEL_NAMES = ("lf", "rf", "lr", "rr")
"""Wheel order in every per-wheel array: left front, right front, left rear, right rear."""


def pytree(cls):
    """Make a frozen dataclass a JAX pytree whose fields are all array leaves."""
    return jax.tree_util.register_dataclass(dataclasses.dataclass(frozen=True)(cls))


def body_corners(length, width, cg_to_front):
    """Corners of a vehicle's rectangular outline relative to its CG, shape (4, 2), vehicle frame [m].

    Front left, front right, rear right, rear left: the body runs ``cg_to_front`` ahead of the CG
    and ``length - cg_to_front`` behind it, ``width / 2`` to each side.
    """
    front, rear, half = cg_to_front, cg_to_front - length, 0.5 * width
    return jnp.stack(
        [
            jnp.stack([front, -half]),
            jnp.stack([front, half]),
            jnp.stack([rear, half]),
            jnp.stack([rear, -half]),
        ]
    )


@pytree
class Tire:
    """Tire properties, the same on the four wheels.

    Attributes
    ----------
    cornering_stiffness : [N/rad] side force per radian of slip angle, per tire, at small slip.
    longitudinal_stiffness : [N] longitudinal force per unit brake slip, per tire.
    friction_multiplier : [-] the tire's share of the scene's tire-road friction (1 for a sound tire).
    """

    cornering_stiffness: Array | float
    longitudinal_stiffness: Array | float
    friction_multiplier: Array | float = 1.0


@pytree
class Aerodynamics:
    """Aerodynamic drag, SAE 2020-01-0639: F = 1/2 rho Cd A v|v| frontal and side.

    Attributes
    ----------
    frontal_drag_area : [m^2] frontal drag coefficient times frontal area, Cd_F * A_F.
    side_drag_area : [m^2] side drag coefficient times side area, Cd_L * A_L.
    side_force_arm : [m] distance of the side force behind the CG (gives a yaw moment).
    """

    frontal_drag_area: Array | float
    side_drag_area: Array | float
    side_force_arm: Array | float

    @classmethod
    def off(cls) -> Aerodynamics:
        """No aerodynamic force."""
        return cls(frontal_drag_area=0.0, side_drag_area=0.0, side_force_arm=0.0)


@pytree
class WheelConditions:
    """Post-impact condition of the four wheels (arrays of shape (4,), order ``WHEEL_NAMES``).

    Attributes
    ----------
    drag : [-] rolling, driveline or brake drag as a fraction of the wheel's normal load.
    slip : [-] longitudinal brake slip in [0, 1) acting through the longitudinal stiffness.
    locked : [-] 1 for a locked wheel (sliding opposite its velocity), 0 otherwise; values between
        blend the two force laws, which keeps the model differentiable.
    steer : [rad] steer angle of the wheel, positive to the right (clockwise seen from above).
    """

    drag: Array
    slip: Array
    locked: Array
    steer: Array

    @classmethod
    def from_lists(cls, drag, slip, locked, steer) -> WheelConditions:
        """Build from four-element sequences."""
        return cls(
            drag=np.asarray(drag, dtype=float),
            slip=np.asarray(slip, dtype=float),
            locked=np.asarray(locked, dtype=float),
            steer=np.asarray(steer, dtype=float),
        )


@pytree
class Vehicle:
    """A two-axle, four-wheeled vehicle.

    Attributes
    ----------
    mass : [kg]
    yaw_inertia : [kg m^2] about the vertical axis through the CG.
    cg_to_front_axle, cg_to_rear_axle : [m] horizontal distances a and b.
    front_track, rear_track : [m] track widths (wheel centre to wheel centre).
    cg_height : [m] height of the CG above the ground.
    length, width : [m] overall body dimensions.
    cg_to_front : [m] CG to the front of the body.
    roll_couple_distribution : [-] share of the lateral load transfer taken by the front axle.
    tire : the tires.
    aerodynamics : aerodynamic drag (zero areas for none).
    """

    mass: Array | float
    yaw_inertia: Array | float
    cg_to_front_axle: Array | float
    cg_to_rear_axle: Array | float
    front_track: Array | float
    rear_track: Array | float
    cg_height: Array | float
    length: Array | float
    width: Array | float
    cg_to_front: Array | float
    roll_couple_distribution: Array | float
    tire: Tire
    aerodynamics: Aerodynamics

    @property
    def wheelbase(self):
        """Wheelbase a + b [m]."""
        return self.cg_to_front_axle + self.cg_to_rear_axle

    @property
    def cg_to_rear(self):
        """CG to the rear of the body [m]."""
        return self.length - self.cg_to_front

    @property
    def radius_of_gyration_squared(self):
        """k^2 = I_z / m [m^2]."""
        return self.yaw_inertia / self.mass

    @property
    def wheel_positions(self) -> Array:
        """Wheel centres relative to the CG, shape (4, 2), vehicle frame (x forward, y right) [m]."""
        a, b = self.cg_to_front_axle, self.cg_to_rear_axle
        half_front, half_rear = 0.5 * self.front_track, 0.5 * self.rear_track
        x = jnp.stack([a, a, -b, -b])
        y = jnp.stack([-half_front, half_front, -half_rear, half_rear])
        return jnp.stack([x, y], axis=-1)

    def static_wheel_loads(self, gravity: float = STANDARD_GRAVITY) -> Array:
        """Static normal force on each wheel, shape (4,) [N]: m g b / (2L) front, m g a / (2L) rear."""
        weight = self.mass * gravity
        front = 0.5 * weight * self.cg_to_rear_axle / self.wheelbase
        rear = 0.5 * weight * self.cg_to_front_axle / self.wheelbase
        return jnp.stack([front, front, rear, rear])

    def outline(self) -> Array:
        """Body corners relative to the CG, shape (4, 2), vehicle frame [m] (front left first)."""
        return body_corners(self.length, self.width, self.cg_to_front)


def build_vehicle(
    *,
    mass: float,
    yaw_inertia: float,
    cg_to_front_axle: float,
    cg_to_rear_axle: float,
    front_track: float,
    rear_track: float,
    cg_height: float,
    length: float,
    width: float,
    cg_to_front: float,
    roll_couple_distribution: float,
    tire: Tire,
    aerodynamics: Aerodynamics | None = None,
) -> Vehicle:
    """A :class:`Vehicle` with float64 NumPy array leaves (all arguments SI, see :class:`Vehicle`): made
    on the host, without a JAX dispatch per leaf; jitted functions take them as they are."""
    vehicle = Vehicle(
        mass=mass,
        yaw_inertia=yaw_inertia,
        cg_to_front_axle=cg_to_front_axle,
        cg_to_rear_axle=cg_to_rear_axle,
        front_track=front_track,
        rear_track=rear_track,
        cg_height=cg_height,
        length=length,
        width=width,
        cg_to_front=cg_to_front,
        roll_couple_distribution=roll_couple_distribution,
        tire=tire,
        aerodynamics=aerodynamics if aerodynamics is not None else Aerodynamics.off(),
    )
    return jax.tree_util.tree_map(lambda leaf: np.asarray(leaf, dtype=float), vehicle)
