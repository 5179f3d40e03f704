"""
Fixed-step integrators for dy/dt = f(y): classical RK4 and the (1,1) Pade step.

The (1,1) Pade approximant of exp(hJ), applied as a linearly implicit step
(Price, Twizell & Wang 1987; Hua §2 'numerical method'):

    y_{n+1} = y_n + h (I - (h/2) J_n)^-1 f(y_n)

It is A-stable and second order; J_n is a central-difference Jacobian.
"""

from typing import Callable, List, Sequence

import numpy as np

Rhs = Callable[[Sequence[float]], List[float]]
INTEGRATORS = ('rk4', 'pade')


def rk4_step(f: Rhs, y: Sequence[float], h: float) -> List[float]:
    """Advance one classical fourth-order Runge-Kutta step."""
    k1 = f(y)
    k2 = f([a + 0.5 * h * b for a, b in zip(y, k1)])
    k3 = f([a + 0.5 * h * b for a, b in zip(y, k2)])
    k4 = f([a + h * b for a, b in zip(y, k3)])
    sixth = h / 6.0
    return [a + sixth * (b1 + 2.0 * (b2 + b3) + b4)
            for a, b1, b2, b3, b4 in zip(y, k1, k2, k3, k4)]


def jacobian(f: Rhs, y: Sequence[float], scale: Sequence[float]) -> np.ndarray:
    """Return the central-difference Jacobian of f at y with per-state step ``scale``."""
    n = len(y)
    jac = np.empty((n, n))
    base = list(y)
    for j in range(n):
        eps = 1e-6 * max(abs(base[j]), scale[j])
        plus, minus = list(base), list(base)
        plus[j] += eps
        minus[j] -= eps
        jac[:, j] = (np.asarray(f(plus)) - np.asarray(f(minus))) / (2.0 * eps)
    return jac


def pade_step(f: Rhs, y: Sequence[float], h: float, scale: Sequence[float]) -> List[float]:
    """Advance one linearly implicit (1,1) Pade step."""
    f0 = np.asarray(f(y))
    jac = jacobian(f, y, scale)
    increment = np.linalg.solve(np.eye(len(f0)) - 0.5 * h * jac, h * f0)
    return [float(value) for value in np.asarray(y) + increment]
