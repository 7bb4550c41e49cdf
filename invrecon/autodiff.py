"""Forward-mode Jacobians that compile quickly with or without XLA's multi-output fusion."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax import Array

from invrecon.config import multi_output_fusion_enabled


def forward_jacobian(fun, x: Array):
    """``fun(x)`` and its Jacobian in forward mode: one ``jvp`` per unit vector of ``x`` (1-D).

    Returns
    -------
    (value, jacobian): ``value`` is ``fun(x)`` (any tree of arrays); ``jacobian`` has, for each of its
    leaves, the leaf's shape followed by ``x``'s (as :func:`jax.jacfwd`).

    Notes
    -----
    The ``jvp``s are batched by ``vmap``, or taken one after another (``lax.map``) where XLA's CPU
    multi-output fusion is on (:func:`invrecon.config.multi_output_fusion_enabled`): that pass takes
    minutes on a batch of tangents through the spin-outs' ``while_loop`` (a single tangent compiles
    in seconds), and with it a tangent at a time is faster than the batch without it
    (docs/inverse.md, "Speed").
    """
    basis = jnp.eye(x.shape[0], dtype=x.dtype)

    def column(v):
        return jax.jvp(fun, (x,), (v,))

    if multi_output_fusion_enabled():
        values, tangents = jax.lax.map(column, basis)
    else:
        values, tangents = jax.vmap(column)(basis)
    value = jax.tree_util.tree_map(lambda a: a[0], values)
    return value, jax.tree_util.tree_map(lambda a: jnp.moveaxis(a, 0, -1), tangents)
