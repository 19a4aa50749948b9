#!/usr/bin/env bash
# The array Kalman filter, 4 gyros, gyroarray against filterpy's KalmanFilter predict/update
# loop on the same matrices and data, alternating.
#   bash bench/kalman_peers.sh [REPEATS] [SAMPLES]
# filterpy is timed on its loop (numpy arrays in memory, no I/O, import excluded); gyroarray
# on its loop alone (examples/kalman_loop.rs, data read first) and whole process
# (`gyroarray denoise --method kalman --model`, CSV in and out).
# Needs: cargo; python3 with numpy and filterpy (pip install -r tools/oracles/requirements.txt).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
n=${2:-200000}
cargo build --release -q -p gyroarray-io --example kalman_loop
loop_bin=$PWD/target/release/examples/kalman_loop
python3 - "$dir" "$n" <<'PY'
import json, sys
import numpy as np
d, n = sys.argv[1], int(sys.argv[2])
rng = np.random.default_rng(1)
N, dt = 4, 0.01
r = (0.1**2) * (0.9 * np.eye(N) + 0.1)
q = np.diag([1e-8] * N + [1e-3])
json.dump({"dt": dt, "q": q.tolist(), "r": r.tolist(), "x0": [0.0] * (N + 1), "p0": np.eye(N + 1).tolist()}, open(f"{d}/model.json", "w"))
z = np.cumsum(0.03 * rng.standard_normal(n))[:, None] + rng.multivariate_normal(np.zeros(N), r, size=n)
np.save(f"{d}/z.npy", z)
t = np.arange(n) * dt
np.savetxt(f"{d}/z.csv", np.column_stack([t, z]), delimiter=",", header="time_s,g1,g2,g3,g4", comments="", fmt="%.17g")
PY
for r in $(seq "$reps"); do
  gl=$("$loop_bin" "$dir/z.csv" "$dir/model.json")
  t0=$(date +%s.%N)
  "$bin" denoise "$dir/z.csv" --method kalman --model "$dir/model.json" -o "$dir/g.csv" -q
  t1=$(date +%s.%N)
  py=$(python3 - "$dir" <<'PY'
import json, sys, time
import numpy as np
from filterpy.kalman import KalmanFilter
d = sys.argv[1]
m = json.load(open(f"{d}/model.json"))
z = np.load(f"{d}/z.npy")
N = z.shape[1]
kf = KalmanFilter(dim_x=N + 1, dim_z=N)
kf.F = np.eye(N + 1); kf.H = np.hstack([np.eye(N), np.ones((N, 1))])
kf.Q = np.array(m["q"]); kf.R = np.array(m["r"]); kf.x = np.zeros((N + 1, 1)); kf.P = np.array(m["p0"])
out = np.empty(len(z))
t = time.perf_counter()
for k in range(len(z)):
    kf.predict(); kf.update(z[k].reshape(N, 1)); out[k] = kf.x[N, 0]
el = time.perf_counter() - t
np.save(f"{d}/f.npy", out)
print(f"{el:.3f}")
PY
)
  g=$(echo "$t0 $t1" | awk '{printf "%.3f", $2-$1}')
  diff=$(python3 -c "
import numpy as np
g = np.genfromtxt('$dir/g.csv', delimiter=',', skip_header=1)[:, 1]
f = np.load('$dir/f.npy')
print(f'{np.abs(g - f).max():.1e}')")
  echo "$n samples: filterpy loop $py s; gyroarray loop $gl s ($(echo "$gl $py" | awk '{printf "%.0fx", $2/$1}')), whole process with CSV in and out $g s ($(echo "$g $py" | awk '{printf "%.0fx", $2/$1}')); max |difference| $diff deg/s"
done
