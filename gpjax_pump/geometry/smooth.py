"""C1 versions of max, min and max(x, 0), exact outside a band of width e, and a C1 step.

The geometry has corners (an opening starts, a window's edge is reached); the ODE should not
see them, but a smoothing that is never exactly zero would leave every closed opening slightly
open. These blend with a quadratic inside |x - y| < e and equal the plain functions outside.
"""

import jax.numpy as jnp


def smoothstep(x):
    """C1 step from 0 (x <= -1) to 1 (x >= 1)."""
    u = jnp.clip(0.5 * (x + 1.0), 0.0, 1.0)
    return u * u * (3.0 - 2.0 * u)


def relu(x, e):
    """max(x, 0), with x^2 / (2 e) on [0, e] and x - e/2 beyond: C1, exactly 0 for x <= 0."""
    xc = jnp.clip(x, 0.0, e)
    return jnp.where(x >= e, x - 0.5 * e, xc * xc / (2.0 * e))


def smax(x, y, e):
    """max(x, y) + e (1 - |x - y|/e)^2 / 4 inside the band: C1, exact outside it."""
    u = jnp.clip(jnp.abs(x - y) / e, 0.0, 1.0)
    return jnp.maximum(x, y) + 0.25 * e * (1.0 - u) ** 2


def smin(x, y, e):
    """min(x, y) - e (1 - |x - y|/e)^2 / 4 inside the band: C1, exact outside it."""
    u = jnp.clip(jnp.abs(x - y) / e, 0.0, 1.0)
    return jnp.minimum(x, y) - 0.25 * e * (1.0 - u) ** 2
