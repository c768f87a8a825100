"""Jacobians by central finite differences of any model function (seed 004: "in order to obtain
the discrete model gradients required for the EKF, a central finite differencing approach is
followed"). The estimator uses the model as it is, whatever its complexity: swap the model
function, keep the filter.

    J[i, j] = (f(x + h_j e_j) - f(x - h_j e_j))_i / (2 h_j),   h_j = step (max(|x_j|, scale_j))

with ``step`` = eps^(1/3) (about 6e-6: the central difference's truncation error, of order
h^2, balances its rounding error, of order eps / h) unless given. A ``batched`` function
(one that maps states (k, n) to (k, m)) gets x and all 2 n perturbed states in one call, and
``with_value`` returns f(x) beside the Jacobian (an EKF's prediction and its F in one call).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

DEFAULT_STEP = float(np.finfo(float).eps ** (1.0 / 3.0))


def central_difference(f: Callable[..., np.ndarray], x: np.ndarray, *args, step: float = DEFAULT_STEP,
                       scale: np.ndarray | float = 1.0, batched: bool = False, with_value: bool = False):
    """d f(x, *args) / d x (m, n) at ``x`` (n,) for a function returning (m,); ``scale`` (n,)
    or scalar: the magnitude below which a component's step stops shrinking with |x_j| (its
    unit's typical size); ``batched``, ``with_value`` (then (J, f(x))): see the module
    docstring."""
    x = np.asarray(x, dtype=float)
    h = step * np.maximum(np.abs(x), np.broadcast_to(np.asarray(scale, float), x.shape))
    n = x.size
    if batched:
        steps = np.diag(h)
        values = np.asarray(f(np.concatenate([x[None], x + steps, x - steps]), *args))
        jac = (values[1:n + 1] - values[n + 1:]).T / (2.0 * h)
        return (jac, values[0]) if with_value else jac
    columns = []
    for j in range(x.size):
        dx = np.zeros_like(x)
        dx[j] = h[j]
        columns.append((np.asarray(f(x + dx, *args)) - np.asarray(f(x - dx, *args))) / (2.0 * h[j]))
    jac = np.column_stack(columns)
    return (jac, np.asarray(f(x, *args))) if with_value else jac
