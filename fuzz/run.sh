#!/usr/bin/env bash
# Runs every fuzz target for $1 seconds (default 600), seeded from the test fixtures.
set -euo pipefail
secs=${1:-600}
cd "$(dirname "$0")"
data=../crates/gyroarray-cli/tests/data/formats
mkdir -p corpus/{csv,raw,mcap,bag,ulog}
cp "$data"/imu3.csv corpus/csv/ 2>/dev/null || true
head -c 4000 ../tests/data/kth_mimu4444_exp1_static_gz.csv > corpus/csv/kth.csv
head -c 4096 "$data"/imu3.mcap > corpus/raw/seed
cp "$data"/imu3.mcap corpus/mcap/
cp "$data"/imu3.bag "$data"/imu3_bz2.bag "$data"/imu3_plain.bag corpus/bag/
cp "$data"/imu3.ulg "$data"/combined.ulg corpus/ulog/
for t in ${TARGETS:-csv raw mcap bag ulog}; do
  echo "== $t: ${secs} s"
  RUSTC_BOOTSTRAP=1 cargo fuzz run "$t" "corpus/$t" -- -max_total_time="$secs" -max_len=262144 -rss_limit_mb=4096 2>&1 | grep -E "^(#[0-9]+ +DONE|Done|==[0-9]+==|SUMMARY|thread|panicked)" || true
done
