"""Golden outputs of filterpy's KalmanFilter for the kinematic array Kalman filter (issue 16).

State [b_1 .. b_N, w, (a), (j), (s)]: the gyros' biases (a random walk, F = I, Q_b), the true
rate and its derivatives driven by white noise of PSD q at the highest derivative (the
random walk, constant acceleration, constant jerk), and optionally the sensor's first-order
low-pass s_k = (1 - alpha) s_(k-1) + alpha w_k; gyro i reads b_i + s (or b_i + w without the
sensor). The motion block's F and Q are the exact discretisation of the continuous model
(Van Loan, with scipy.linalg.expm), independent of the closed forms in the Rust code; the
sensor row is the discrete low-pass applied to the propagated rate. Each step kf.predict()
then kf.update(z) (filterpy's update is the Joseph form).

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/kinematic_golden.py > tests/golden/kinematic_filterpy.json
"""
import json
import sys

import filterpy
import numpy as np
import scipy
from filterpy.kalman import KalmanFilter
from scipy.linalg import expm


def spd(rng, n, scale):
    """scale * diag(s) C diag(s): a random correlation matrix C, scales s in 0.5..2."""
    a = rng.standard_normal((n, n))
    m = a @ a.T / n + 0.2 * np.eye(n)
    d = np.sqrt(np.diag(m))
    s = rng.uniform(0.5, 2.0, n)
    return scale * (m / np.outer(d, d)) * np.outer(s, s)


def van_loan(order, q, dt):
    """F, Q of the continuous chain of `order` integrators driven by white noise of PSD q."""
    a = np.diag(np.ones(order - 1), 1) if order > 1 else np.zeros((1, 1))
    g = np.zeros((order, 1))
    g[-1, 0] = 1.0
    m = np.zeros((2 * order, 2 * order))
    m[:order, :order] = -a
    m[:order, order:] = g @ g.T * q
    m[order:, order:] = a.T
    e = expm(m * dt)
    f = e[order:, order:].T
    return f, f @ e[:order, order:]


def motion(order, q, dt, alpha):
    f, qm = van_loan(order, q, dt)
    if alpha is None:
        return f, qm
    k = order + 1
    fa = np.zeros((k, k))
    qa = np.zeros((k, k))
    fa[:order, :order] = f
    fa[order, :order] = alpha * f[0, :]
    fa[order, order] = 1.0 - alpha
    qa[:order, :order] = qm
    qa[order, :order] = alpha * qm[0, :]
    qa[:order, order] = alpha * qm[:, 0]
    qa[order, order] = alpha * alpha * qm[0, 0]
    return fa, qa


def case(n, order, alpha, seed, steps):
    rng = np.random.default_rng(seed)
    dt = 1.0 / 150.0
    q = {1: 50.0, 2: 5e4, 3: 5e7}[order]
    fm, qm = motion(order, q, dt, alpha)
    m = fm.shape[0]
    s = n + m
    f = np.zeros((s, s))
    qf = np.zeros((s, s))
    f[:n, :n] = np.eye(n)
    qf[:n, :n] = spd(rng, n, 1e-8)
    f[n:, n:] = fm
    qf[n:, n:] = qm
    meas = s - 1 if alpha is not None else n
    h = np.zeros((n, s))
    h[:, :n] = np.eye(n)
    h[:, meas] = 1.0
    r = spd(rng, n, 0.1**2)
    x0 = rng.standard_normal(s) * 0.1
    p0 = spd(rng, s, 0.05)
    t = dt * np.arange(steps)
    w = 20.0 * np.sin(2 * np.pi * 0.7 * t) + np.cumsum(0.2 * rng.standard_normal(steps))
    b = rng.standard_normal(n) * 0.5
    noise = rng.multivariate_normal(np.zeros(n), r, size=steps)
    z = w[:, None] + b + noise
    kf = KalmanFilter(dim_x=s, dim_z=n)
    kf.F, kf.H, kf.Q, kf.R = f, h, qf, r
    kf.x = x0.reshape(s, 1).copy()
    kf.P = p0.copy()
    out = []
    for k in range(steps):
        kf.predict()
        kf.update(z[k].reshape(n, 1))
        out.append(float(kf.x[n, 0]))
    return {
        "n": n,
        "order": order,
        "alpha": alpha,
        "q_motion": q,
        "seed": seed,
        "dt": dt,
        "meas": meas,
        "f": f.tolist(),
        "q": qf.tolist(),
        "r": r.tolist(),
        "x0": x0.tolist(),
        "p0": p0.tolist(),
        "z": z.tolist(),
        "w": out,
        "x_final": kf.x[:, 0].tolist(),
        "p_final": kf.P.tolist(),
    }


def main():
    alpha = 1.0 - np.exp(-2.0 * np.pi * 40.0 / 150.0)
    cases = [
        case(n, order, a, seed, 300)
        for n in (1, 4)
        for order in (1, 2, 3)
        for a in (None, alpha)
        for seed in (1,)
    ]
    json.dump(
        {"filterpy": filterpy.__version__, "numpy": np.__version__, "scipy": scipy.__version__, "cases": cases},
        sys.stdout,
    )


if __name__ == "__main__":
    main()
