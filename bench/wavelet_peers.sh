#!/usr/bin/env bash
# Wavelet denoising of 1e7 samples (db4, level 6, symmetric, universal soft threshold from
# the finest details), whole process from a raw f64 file to a raw f64 file: gyroarray
# against numpy.fromfile + pywt.wavedec / threshold / waverec + tofile, alternating; then
# checks that the two outputs are the same bytes.
#   bash bench/wavelet_peers.sh [REPEATS]
# Needs: cargo; python3 with numpy and PyWavelets (pip install -r tools/oracles/requirements.txt).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
python3 -c "
import numpy as np
rng = np.random.default_rng(1)
n = 10_000_000
y = np.sin(np.arange(n) * 2e-4) + 0.3 * rng.standard_normal(n)
y.astype('<f8').tofile('$dir/y.f64')
"
for r in $(seq "$reps"); do
  t0=$(now)
  "$bin" denoise "$dir/y.f64" -q --input-format f64 --rate 1000 --method wavelet --wavelet db4 --level 6 \
    --output-format f64 -o "$dir/g.f64"
  t1=$(now)
  python3 - "$dir/y.f64" "$dir/p.f64" <<'PY'
import sys, numpy as np, pywt
x = np.fromfile(sys.argv[1], dtype="<f8")
c = pywt.wavedec(x, "db4", "symmetric", 6)
t = np.median(np.abs(c[-1])) / 0.6745 * np.sqrt(2 * np.log(len(x)))
c[1:] = [pywt.threshold(d, t, "soft") for d in c[1:]]
pywt.waverec(c, "db4", "symmetric")[: len(x)].astype("<f8").tofile(sys.argv[2])
PY
  t2=$(now)
  same=$(cmp -s "$dir/g.f64" "$dir/p.f64" && echo "same bytes" || echo "OUTPUTS DIFFER")
  echo "db4 level 6, 1e7 samples: gyroarray $(echo "$t0 $t1" | awk '{printf "%.2f", $2-$1}') s, pywt $(echo "$t1 $t2" | awk '{printf "%.2f", $2-$1}') s: $(echo "$t0 $t1 $t2" | awk '{printf "%.1fx", ($3-$2)/($2-$1)}'); $same"
done
