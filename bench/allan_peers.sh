#!/usr/bin/env bash
# OADEV of rate samples from a raw f64 file, whole process, gyroarray against
# numpy.fromfile + allantools.oadev, alternating: octave taus on 1e7 samples and 100 taus per
# decade on 1e6 (the sizes issue 27's targets name; DENSE_N=10000000 for the dense grid on 1e7).
#   bash bench/allan_peers.sh [REPEATS]
# Needs: cargo; python3 with numpy and allantools (pip install -r tools/oracles/requirements.txt).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
dense_n=${DENSE_N:-1000000}
python3 -c "
import numpy as np
rng = np.random.default_rng(1)
y = 0.01 * rng.standard_normal(10_000_000) + np.cumsum(1e-5 * rng.standard_normal(10_000_000))
y.astype('<f8').tofile('$dir/y.f64')
y[:$dense_n].astype('<f8').tofile('$dir/yd.f64')
"
for grid in octave per-decade:100; do
  case $grid in
    octave) pytaus='"octave"' input=$dir/y.f64 ;;
    *) pytaus='np.unique(np.round(np.logspace(0, np.log10(len(y)/4), int(100*np.log10(len(y)/4))))).astype(float)/100.0' input=$dir/yd.f64 ;;
  esac
  for r in $(seq "$reps"); do
    t0=$(now); "$bin" allan "$input" --input-format f64 --rate 100 --taus "$grid" --format csv -o "$dir/g.csv"; t1=$(now)
    python3 - "$input" <<PY
import sys, numpy as np, allantools
y = np.fromfile(sys.argv[1], dtype="<f8")
taus = $pytaus
t, d, e, n = allantools.oadev(y, rate=100.0, data_type="freq", taus=taus)
open("$dir/p.txt", "w").write(str(len(t)))
PY
    t2=$(now)
    pts=$(($(wc -l < "$dir/g.csv") - 1))
    echo "$grid, $(($(stat -c %s "$input") / 8)) samples: gyroarray $(echo "$t0 $t1" | awk '{printf "%.3f", $2-$1}') s ($pts taus), allantools $(echo "$t1 $t2" | awk '{printf "%.2f", $2-$1}') s ($(cat "$dir/p.txt") taus): $(echo "$t0 $t1 $t2" | awk '{printf "%.1fx", ($3-$2)/($2-$1)}')"
  done
done
