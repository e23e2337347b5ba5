"""Two-state Kalman filter and RTS smoother, compiled. Paper eqs. 22-24 (section 2.4).

The filter of `rig.fusion.kalman_tilt`: state x = [angle, gyro bias], a scalar
measurement z = H x + v with H = [1, 0], a scalar input u through B, and constant F, Q, R.
Each step is filterpy's ``KalmanFilter.predict`` then ``update`` (Joseph form), with the
same products written out for 2 x 2 matrices in the order of the matrix products; the
smoother is Rauch-Tung-Striebel from the saved priors, so the input B u is honoured.

What is kept: the filtered state (N, 2), overwritten by the smoothed one, and the
smoother's gains G_k = P_k F^T (P^-_{k+1})^-1 only until the covariance stops changing.
The covariance recursion does not depend on the data; once P_k equals P_{k-1} bit for
bit, every later P, prior and gain is the same (the same operations on the same
numbers), so one gain stands for all of them. The prior mean F x_k + B u_{k+1} is
computed again in the backward pass from the kept x_k, with the operations of the
forward pass. filterpy keeps four (N, 2, 1) and (N, 2, 2) arrays a pass and the NumPy
smoother builds (N, 2, 2) gains with an inverse.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["filter_and_smooth", "settling_step"]


@numba.njit(cache=True, error_model="numpy", inline="always")
def _predict_covariance(p, f, q):
    """P^- = F P F^T + Q, the products in matrix order (filterpy's ``predict``)."""
    a00 = f[0, 0] * p[0, 0] + f[0, 1] * p[1, 0]
    a01 = f[0, 0] * p[0, 1] + f[0, 1] * p[1, 1]
    a10 = f[1, 0] * p[0, 0] + f[1, 1] * p[1, 0]
    a11 = f[1, 0] * p[0, 1] + f[1, 1] * p[1, 1]
    return (
        (a00 * f[0, 0] + a01 * f[0, 1]) + q[0, 0],
        (a00 * f[1, 0] + a01 * f[1, 1]) + q[0, 1],
        (a10 * f[0, 0] + a11 * f[0, 1]) + q[1, 0],
        (a10 * f[1, 0] + a11 * f[1, 1]) + q[1, 1],
    )


@numba.njit(cache=True, error_model="numpy", inline="always")
def _update_covariance(m00, m01, m10, m11, r):
    """Gain K and the Joseph-form P = (I - K H) P^- (I - K H)^T + K R K^T, H = [1, 0]."""
    s = m00 + r
    si = 1.0 / s
    k0 = m00 * si
    k1 = m10 * si
    i00 = 1.0 - k0
    i10 = -k1
    # (I - K H) P^-, then times (I - K H)^T with (I - K H) = [[i00, 0], [i10, 1]].
    a00 = i00 * m00
    a01 = i00 * m01
    a10 = i10 * m00 + m10
    a11 = i10 * m01 + m11
    kr0 = k0 * r
    kr1 = k1 * r
    p00 = a00 * i00 + kr0 * k0
    p01 = (a00 * i10 + a01) + kr0 * k1
    p10 = a10 * i00 + kr1 * k0
    p11 = (a10 * i10 + a11) + kr1 * k1
    return k0, k1, p00, p01, p10, p11


@numba.njit(cache=True, error_model="numpy")
def settling_step(p0: np.ndarray, f: np.ndarray, q: np.ndarray, r: float, n: int) -> int:
    """First step m < n whose filtered covariance equals the one before bit for bit
    (then every step from m on has the same covariance and smoother gain), else n."""
    p = p0.copy()
    prev00 = prev01 = prev10 = prev11 = np.nan
    for k in range(n):
        m00, m01, m10, m11 = _predict_covariance(p, f, q)
        _, _, p[0, 0], p[0, 1], p[1, 0], p[1, 1] = _update_covariance(m00, m01, m10, m11, r)
        if (p[0, 0] == prev00 and p[0, 1] == prev01 and p[1, 0] == prev10
                and p[1, 1] == prev11):
            return k
        prev00, prev01, prev10, prev11 = p[0, 0], p[0, 1], p[1, 0], p[1, 1]
    return n


@numba.njit(cache=True, error_model="numpy")
def _run(z: np.ndarray, u: np.ndarray, x0: np.ndarray, p0: np.ndarray, f: np.ndarray,
         b: np.ndarray, q: np.ndarray, r: float, smooth: bool, states: np.ndarray,
         gains: np.ndarray) -> None:
    """The filter forward (paper eqs. 22-24: predict with F, B u[k], Q; update with z[k],
    Joseph form) into ``states`` (N, 2), keeping the smoother's gains of the first
    ``len(gains)`` steps; then, with ``smooth``, the RTS smoother backward in place."""
    p = p0.copy()
    x0_, x1_ = x0[0], x0[1]
    n = z.size
    for k in range(n):
        # Predict: x^- = F x + B u, P^- = F P F^T + Q.
        xp0 = (f[0, 0] * x0_ + f[0, 1] * x1_) + b[0] * u[k]
        xp1 = (f[1, 0] * x0_ + f[1, 1] * x1_) + b[1] * u[k]
        m00, m01, m10, m11 = _predict_covariance(p, f, q)
        if smooth and k >= 1 and k - 1 < gains.shape[0]:
            # Gain of step k - 1: P_{k-1} F^T (P^-_k)^-1, with p still P_{k-1}.
            det = m00 * m11 - m01 * m10
            v00, v01, v10, v11 = m11 / det, -m01 / det, -m10 / det, m00 / det
            c00 = p[0, 0] * f[0, 0] + p[0, 1] * f[0, 1]
            c01 = p[0, 0] * f[1, 0] + p[0, 1] * f[1, 1]
            c10 = p[1, 0] * f[0, 0] + p[1, 1] * f[0, 1]
            c11 = p[1, 0] * f[1, 0] + p[1, 1] * f[1, 1]
            g = gains[k - 1]
            g[0, 0] = c00 * v00 + c01 * v10
            g[0, 1] = c00 * v01 + c01 * v11
            g[1, 0] = c10 * v00 + c11 * v10
            g[1, 1] = c10 * v01 + c11 * v11
        # Update with z_k.
        k0, k1, p[0, 0], p[0, 1], p[1, 0], p[1, 1] = _update_covariance(m00, m01, m10, m11, r)
        y = z[k] - xp0
        x0_ = xp0 + k0 * y
        x1_ = xp1 + k1 * y
        states[k, 0] = x0_
        states[k, 1] = x1_
    if not smooth:
        return
    last = gains.shape[0] - 1
    for k in range(n - 2, -1, -1):
        g = gains[min(k, last)]
        xk0, xk1 = states[k, 0], states[k, 1]
        xp0 = (f[0, 0] * xk0 + f[0, 1] * xk1) + b[0] * u[k + 1]
        xp1 = (f[1, 0] * xk0 + f[1, 1] * xk1) + b[1] * u[k + 1]
        d0 = states[k + 1, 0] - xp0
        d1 = states[k + 1, 1] - xp1
        states[k, 0] = xk0 + (g[0, 0] * d0 + g[0, 1] * d1)
        states[k, 1] = xk1 + (g[1, 0] * d0 + g[1, 1] * d1)


def filter_and_smooth(
    z: np.ndarray,
    u: np.ndarray,
    x0: np.ndarray,
    p0: np.ndarray,
    transition: np.ndarray,
    control: np.ndarray,
    process: np.ndarray,
    measurement_variance: float,
    smooth: bool,
) -> np.ndarray:
    """Filtered (or RTS-smoothed) states, (N, 2). Paper eqs. 22-24.

    Parameters
    ----------
    z, u : (N,) arrays
        Measurements and inputs, step k predicts with u[k] then updates with z[k]
        (filterpy's ``batch_filter`` order).
    x0, p0 : (2,) and (2, 2) arrays
        Initial state and covariance (before the first prediction).
    transition, control, process : (2, 2), (2,) and (2, 2) arrays
        F, B (one input) and Q.
    measurement_variance : float
        R, for H = [1, 0].
    smooth : bool
        Run the RTS smoother backward over the filtered states.
    """
    z = np.ascontiguousarray(z, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    f = np.ascontiguousarray(transition, dtype=np.float64)
    b = np.ascontiguousarray(control, dtype=np.float64).reshape(2)
    q = np.ascontiguousarray(process, dtype=np.float64)
    p0 = np.ascontiguousarray(p0, dtype=np.float64)
    x0 = np.ascontiguousarray(x0, dtype=np.float64).reshape(2)
    n = z.size
    r = float(measurement_variance)
    if smooth and n > 1:
        # P_m == P_{m-1}: gains 0 .. m - 1 are kept, the last one stands for the rest.
        settled = settling_step(p0, f, q, r, n)
        gains = np.empty((max(1, min(settled, n - 1)), 2, 2))
    else:
        gains = np.empty((0, 2, 2))
        smooth = False
    states = np.empty((n, 2))
    _run(z, u, x0, p0, f, b, q, r, smooth, states, gains)
    return states
