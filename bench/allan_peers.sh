#!/usr/bin/env bash
# OADEV of 1e7 rate samples from a raw f64 file, whole process, gyroarray against
# numpy.fromfile + allantools.oadev, alternating, octave taus and 100 taus per decade.
#   bash bench/allan_peers.sh [REPEATS]
# Needs: cargo; python3 with numpy and allantools (pip install -r tools/oracles/requirements.txt).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
python3 -c "
import numpy as np
rng = np.random.default_rng(1)
y = 0.01 * rng.standard_normal(10_000_000) + np.cumsum(1e-5 * rng.standard_normal(10_000_000))
y.astype('<f8').tofile('$dir/y.f64')
"
for grid in octave per-decade:100; do
  case $grid in octave) pytaus='"octave"';; *) pytaus='np.unique(np.round(np.logspace(0, np.log10(len(y)/4), int(100*np.log10(len(y)/4))))).astype(float)/100.0';; esac
  for r in $(seq "$reps"); do
    t0=$(now); "$bin" allan "$dir/y.f64" --input-format f64 --rate 100 --taus "$grid" --format csv -o "$dir/g.csv"; t1=$(now)
    python3 - "$dir/y.f64" <<PY
import sys, numpy as np, allantools
y = np.fromfile(sys.argv[1], dtype="<f8")
taus = $pytaus
t, d, e, n = allantools.oadev(y, rate=100.0, data_type="freq", taus=taus)
open("$dir/p.txt", "w").write(str(len(t)))
PY
    t2=$(now)
    pts=$(($(wc -l < "$dir/g.csv") - 1))
    echo "$grid: gyroarray $(echo "$t0 $t1" | awk '{printf "%.2f", $2-$1}') s ($pts taus), allantools $(echo "$t1 $t2" | awk '{printf "%.2f", $2-$1}') s ($(cat "$dir/p.txt") taus): $(echo "$t0 $t1 $t2" | awk '{printf "%.1fx", ($3-$2)/($2-$1)}')"
  done
done
