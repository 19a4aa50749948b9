#!/usr/bin/env bash
# Reading a long CSV, whole process: `gyroarray allan` (read, not-at-rest scan, Allan analysis
# of every gyro column) against pyarrow's multi-threaded `read_csv` alone on the same file,
# alternating. The file: an hour of the paper board at 1 kHz (4 gyros and truth, 336 MB).
#   bash bench/csv_peers.sh [REPEATS] [DURATION_S]
# Needs: cargo; python3 with pyarrow (pip install pyarrow==27.0.0).
source "$(dirname "$0")/common.sh"
reps=${1:-3}
dur=${2:-3600}
"$bin" simulate --preset paper --rate 1000 --duration "$dur" -q -o "$dir/a.csv"
mb=$(stat -c %s "$dir/a.csv" | awk '{printf "%.0f", $1/1e6}')
cat "$dir/a.csv" > /dev/null # in the page cache for both
for r in $(seq "$reps"); do
  t0=$(now); "$bin" allan "$dir/a.csv" --format csv -q -o "$dir/g.csv"; t1=$(now)
  python3 -c "
import sys, pyarrow.csv as c
t = c.read_csv(sys.argv[1])
assert t.num_rows > 0" "$dir/a.csv"
  t2=$(now)
  echo "$mb MB: gyroarray allan $(echo "$t0 $t1" | awk '{printf "%.2f", $2-$1}') s, pyarrow read_csv $(echo "$t1 $t2" | awk '{printf "%.2f", $2-$1}') s: $(echo "$t0 $t1 $t2" | awk '{printf "%.2fx", ($3-$2)/($2-$1)}')"
done
