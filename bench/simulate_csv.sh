#!/usr/bin/env bash
# End-to-end `gyroarray simulate` CSV throughput, alternating with a numpy peer that makes
# noise of the same shape (white + random walk per gyro, correlated) and writes it with
# numpy.savetxt at full precision.
#   bash bench/simulate_csv.sh [REPEATS]
# Needs: cargo; python3 with numpy (pip install numpy==2.1.3) for the peer (skipped without).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
out=$dir
args=(simulate --preset paper --rate 1000 --duration 600 -q -o "$out/g.csv")   # 4 gyros, 600,000 samples
have_numpy=0
python3 -c "import numpy" 2>/dev/null && have_numpy=1
for r in $(seq "$reps"); do
  t0=$(now); "$bin" "${args[@]}"; t1=$(now)
  bytes=$(stat -c %s "$out/g.csv")
  echo "gyroarray simulate: $(echo "$bytes $t0 $t1" | awk '{printf "%.1f MB in %.2f s = %.0f MB/s", $1/1e6, $3-$2, $1/1e6/($3-$2)}')"
  if [ "$have_numpy" = 1 ]; then
    t0=$(now)
    python3 - "$out/p.csv" <<'PY'
import sys, numpy as np
n, g, dt = 600_000, 4, 1e-3
rng = np.random.default_rng(1)
L = np.linalg.cholesky(np.full((g, g), 0.102) + np.eye(g) * (1 - 0.102))
white = (rng.standard_normal((n, g)) @ L.T) * (0.7 / 60 / np.sqrt(dt))
walk = np.cumsum((rng.standard_normal((n, g)) @ L.T) * (200 / 216000 * np.sqrt(dt)), axis=0)
t = np.arange(n) * dt
data = np.column_stack([t, white + walk, np.zeros(n)])
np.savetxt(sys.argv[1], data, delimiter=",", fmt="%.17g",
           header="time_s,gyro_1,gyro_2,gyro_3,gyro_4,truth", comments="")
PY
    t1=$(now)
    bytes=$(stat -c %s "$out/p.csv")
    echo "numpy + savetxt:    $(echo "$bytes $t0 $t1" | awk '{printf "%.1f MB in %.2f s = %.0f MB/s", $1/1e6, $3-$2, $1/1e6/($3-$2)}')"
  fi
done
