#!/usr/bin/env bash
# A speed regression check: times the main jobs with the binary of BASE (a commit; default
# HEAD) and with the working tree's, in alternation, and prints each job's medians and the
# ratio base/new (above 1: the working tree is faster). Run it before every
# performance-relevant commit; BENCHMARKS.md keeps its table.
#
#   bash bench/compare_commits.sh [BASE] [REPEATS]      # e.g. bash bench/compare_commits.sh HEAD 5
#   JOBS="allan-octave allan-dense" bash bench/compare_commits.sh HEAD 9   # some of the jobs
#
# The jobs, whole process on the same inputs:
#   allan-octave   allan, 1e7 f64 samples, octave taus
#   allan-dense    allan, 1e6 f64 samples, 100 taus per decade
#   allan-csv      allan, 10 min of a 1 kHz 4-gyro CSV (55 MB, every column)
#   compare        compare on the built-in paper preset (HTML report)
#   kalman         denoise --method kalman, the same CSV
#   sage-husa      denoise (default method), the same CSV
#   wavelet        denoise --method wavelet, the same CSV
# BASE is built in a git worktree under target/regress/ (shared with tools/regress.sh). Needs
# only cargo and python3 (standard library: it writes the f64 inputs).
base=${1:-HEAD}
reps=${2:-3}
source "$(dirname "${BASH_SOURCE[0]}")/../tools/base_and_new.sh"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT

echo "== writing the inputs" >&2
python3 - "$dir" <<'PY'
import array, random, sys
d = sys.argv[1]
rng = random.Random(1)
for n, name in ((10_000_000, "y1e7.f64"), (1_000_000, "y1e6.f64")):
    walk, y = 0.0, array.array("d", bytes(8 * n))
    for i in range(n):
        walk += 1e-5 * rng.gauss(0.0, 1.0)
        y[i] = 0.01 * rng.gauss(0.0, 1.0) + walk
    if sys.byteorder != "little":
        y.byteswap()
    with open(f"{d}/{name}", "wb") as f:
        y.tofile(f)
PY
"$new_bin" simulate --preset paper --rate 1000 --duration 600 -q -o "$dir/a.csv"

read -r -a jobs <<< "${JOBS:-allan-octave allan-dense allan-csv compare kalman sage-husa wavelet}"
run_job() { # BIN JOB: one whole-process run, its output in $dir/out-JOB
  local bin=$1 job=$2 out=$dir/out-$2
  case $job in
    allan-octave) "$bin" allan "$dir/y1e7.f64" --input-format f64 --rate 100 --taus octave --format csv -q -o "$out" ;;
    allan-dense) "$bin" allan "$dir/y1e6.f64" --input-format f64 --rate 100 --taus per-decade:100 --format csv -q -o "$out" ;;
    allan-csv) "$bin" allan "$dir/a.csv" --format csv -q -o "$out" ;;
    compare) "$bin" compare -q --format html -o "$out" ;;
    kalman) "$bin" denoise "$dir/a.csv" --method kalman -q -o "$out" ;;
    sage-husa) "$bin" denoise "$dir/a.csv" -q -o "$out" ;;
    wavelet) "$bin" denoise "$dir/a.csv" --method wavelet -q -o "$out" ;;
  esac
}
seconds() { # BIN JOB: wall-clock seconds of one run
  local t0 t1
  t0=$(date +%s.%N)
  run_job "$1" "$2" >/dev/null
  t1=$(date +%s.%N)
  echo "$t0 $t1" | awk '{printf "%.4f", $2-$1}'
}
median() { tr ' ' '\n' | sort -g | awk '{a[NR]=$1} END {print (NR%2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }

printf '%-13s %10s %10s %7s  %s\n' job "base s" "new s" ratio "(median of $reps, alternating; base $(git rev-parse --short "$rev"))"
for job in "${jobs[@]}"; do
  run_job "$new_bin" "$job" >/dev/null # warm the page cache
  b="" n=""
  for _ in $(seq "$reps"); do
    b="$b $(seconds "$base_bin" "$job")"
    n="$n $(seconds "$new_bin" "$job")"
  done
  mb=$(echo $b | median)
  mn=$(echo $n | median)
  printf '%-13s %10.3f %10.3f %6.2fx\n' "$job" "$mb" "$mn" "$(echo "$mb $mn" | awk '{print $1/$2}')"
done
