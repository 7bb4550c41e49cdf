"""Planar frames and NaN-safe primitives shared by the models.

Axes are SAE (x forward or east, y right or south, z down), so an angle turns clockwise seen from
above. A vector's components in a frame turned by ``angle`` (a vehicle's heading, a wheel's steer)
become ground components by :func:`rotate` and go back by :func:`unrotate`. Every function works on
NumPy and JAX arrays alike, under ``jit``, ``grad`` and ``vmap``, with a leading batch shape.
"""

from __future__ import annotations

import jax.numpy as jnp

TINY = 1e-12
"""Denominators smaller than this in magnitude are replaced by it (:func:`safe_divide`)."""


def rotate(angle, vector):
    """Components in the frame turned by ``angle`` [rad] to the reference frame (vehicle to ground).

    .. math:: X = x \\cos\\psi - y \\sin\\psi, \\quad Y = x \\sin\\psi + y \\cos\\psi

    ``vector`` has the two components on its last axis.
    """
    vector = jnp.asarray(vector)
    c, s = jnp.cos(angle), jnp.sin(angle)
    return jnp.stack([c * vector[..., 0] - s * vector[..., 1], s * vector[..., 0] + c * vector[..., 1]], -1)


def unrotate(angle, vector):
    """Inverse of :func:`rotate`: reference-frame components into the frame turned by ``angle``."""
    return rotate(-angle, vector)


def cross(a, b):
    """z component of the planar cross product a x b (positive clockwise seen from above in SAE)."""
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def safe_sqrt(x):
    """sqrt(max(x, 0)) with a finite gradient at and below 0 (zero there)."""
    positive = x > 0.0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)


def safe_norm(vector):
    """Euclidean norm over the last axis, with a finite gradient at the zero vector."""
    return safe_sqrt(jnp.sum(jnp.asarray(vector) ** 2, axis=-1))


def safe_divide(numerator, denominator):
    """numerator / denominator, with a denominator smaller than :data:`TINY` replaced by it."""
    denominator = jnp.where(jnp.abs(denominator) > TINY, denominator, TINY)
    return numerator / denominator
