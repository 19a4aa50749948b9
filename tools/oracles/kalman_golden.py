"""Golden outputs of filterpy's KalmanFilter for the array Kalman filter (issue 4).

State [b_1 .. b_N, w], F = I, H = [I_N | 1_N]; each step kf.predict() then kf.update(z)
(filterpy's update is the Joseph form P = (I-KH)P(I-KH)' + KRK'). Random correlated Q, R,
x0, P0 and random-walk data, N = 1, 4, 8, two seeds each. Also the Rauch-Tung-Striebel
smoother over the posteriors (kf.rts_smoother(Xs, Ps), F = I, the same Q).

    pip install -r tools/oracles/requirements.txt
    python3 tools/oracles/kalman_golden.py > tests/golden/kalman_filterpy.json
"""
import json
import sys

import filterpy
import numpy as np
from filterpy.kalman import KalmanFilter


def spd(rng, n, scale):
    """scale * diag(s) C diag(s): a random correlation matrix C, scales s in 0.5..2."""
    a = rng.standard_normal((n, n))
    m = a @ a.T / n + 0.2 * np.eye(n)
    d = np.sqrt(np.diag(m))
    s = rng.uniform(0.5, 2.0, n)
    return scale * (m / np.outer(d, d)) * np.outer(s, s)


def case(n, seed, steps):
    rng = np.random.default_rng(seed)
    s = n + 1
    dt = 0.01
    r = spd(rng, n, 0.05**2)
    q = spd(rng, s, 1e-6)
    q[n, n] = 1e-3
    x0 = rng.standard_normal(s) * 0.1
    p0 = spd(rng, s, 0.01)
    w = np.cumsum(0.03 * rng.standard_normal(steps)) + 0.5 * np.sin(0.628 * dt * np.arange(steps))
    b = np.cumsum(1e-3 * rng.standard_normal((steps, n)), axis=0) + rng.standard_normal(n) * 0.05
    noise = rng.multivariate_normal(np.zeros(n), r, size=steps)
    z = w[:, None] + b + noise
    kf = KalmanFilter(dim_x=s, dim_z=n)
    kf.F = np.eye(s)
    kf.H = np.hstack([np.eye(n), np.ones((n, 1))])
    kf.Q = q
    kf.R = r
    kf.x = x0.reshape(s, 1).copy()
    kf.P = p0.copy()
    out = []
    xs, ps = [], []
    for k in range(steps):
        kf.predict()
        kf.update(z[k].reshape(n, 1))
        out.append(float(kf.x[n, 0]))
        xs.append(kf.x.copy())
        ps.append(kf.P.copy())
    sx, _, _, _ = kf.rts_smoother(np.array(xs), np.array(ps))
    return {
        "n": n,
        "seed": seed,
        "model": {"dt": dt, "q": q.tolist(), "r": r.tolist(), "x0": x0.tolist(), "p0": p0.tolist()},
        "z": z.tolist(),
        "w": out,
        "x_final": kf.x[:, 0].tolist(),
        "p_final": kf.P.tolist(),
        "w_smooth": [float(v) for v in sx[:, n, 0]],
    }


def main():
    cases = [case(n, seed, 400) for n in (1, 4, 8) for seed in (1, 2)]
    json.dump({"filterpy": filterpy.__version__, "numpy": np.__version__, "cases": cases}, sys.stdout)


if __name__ == "__main__":
    main()
