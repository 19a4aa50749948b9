#!/usr/bin/env bash
# Issue 23's acceptance, end to end through the CLI: a simulated MPU-6050 axis as a cheap
# logger writes it (+-2000 deg/s so 0.061 deg/s steps, printed with 2 decimals, a 0.03 deg/s
# vibration line at 7.3 Hz, a bias drift) calibrated on 300 s at rest, then filtering 60 s
# of motion (a shaft swinging 250 +- 200 deg/s at 0.7 Hz, a 30 deg/s sine at 2 Hz, the KTH
# board's hand-held motion) with the default kalman and sage-husa. Prints, per case, the
# calibrated bandwidth and RMSE, angle error over 0.1 s and over 0.5 s, each over the raw gyro's.
#   cargo build --release && bash tools/mpu6050_sweep.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
G=${G:-$root/target/release/gyroarray}
BROAD=$root/crates/gyroarray-io/data/kth_random_motion.csv
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
score() {
  python3 - "$@" <<'PY'
import sys
import numpy as np
d = np.genfromtxt(sys.argv[1], delimiter=',', names=True)
o = np.genfromtxt(sys.argv[2], delimiter=',', names=True)
fs = float(sys.argv[3])
t, raw, y = d['truth'], d['gyro_1'], o[o.dtype.names[1]]
def ang(x, w):
    c = np.cumsum(x) / fs
    return c[w:] - c[:-w]
r = lambda a, b: np.sqrt(np.mean((a - b) ** 2))
w1, w5 = int(0.1 * fs), int(0.5 * fs)
print('RMSE %.3f  angle 0.1 s %.3f  angle 0.5 s %.3f' % (r(y, t) / r(raw, t),
      r(ang(y, w1), ang(t, w1)) / r(ang(raw, w1), ang(t, w1)), r(ang(y, w5), ang(t, w5)) / r(ang(raw, w5), ang(t, w5))))
PY
}
config() { # rate, dlpf, duration, profile lines
  printf 'preset = "mpu6050"\nrate_hz = %s.0\nduration_s = %s\ngyros = 1\n[noise]\nrrw_deg_h_sqrt_h = 300.0\n' "$1" "$3"
  printf '[sensor]\nsensitivity_lsb_per_dps = 16.4\nrange_dps = 2000.0\nbandwidth_hz = %s.0\n' "$2"
  printf 'turn_on_bias_std_dps = 0.0\nscale_factor_std_ppm = 0.0\n[profile]\n%s\n' "$4"
}
for fs in 100 200 1000; do
  for bw in 5 20 42 98; do
    config "$fs" "$bw" 300.0 $'type = "sine"\namplitude_dps = 0.03\nfrequency_hz = 7.3' > still.toml
    "$G" simulate --config still.toml --decimals 2 -q --seed 5 -o still.csv
    "$G" calibrate still.csv --columns gyro_1 -q -o model.json 2>/dev/null
    est=$(python3 -c "import json; print(json.load(open('model.json'))['sensor']['bandwidth_hz'])")
    for motion in shaft sine2 hand; do
      case $motion in
        shaft) prof=$'type = "sine"\namplitude_dps = 200.0\nfrequency_hz = 0.7\noffset_dps = 250.0' ;;
        sine2) prof=$'type = "sine"\namplitude_dps = 30.0\nfrequency_hz = 2.0' ;;
        hand) prof=$'type = "csv"\npath = "'"$BROAD"'"' ;;
      esac
      config "$fs" "$bw" 60.0 "$prof" > moving.toml
      "$G" simulate --config moving.toml --decimals 2 -q --seed 6 -o moving.csv
      for method in kalman sage-husa; do
        "$G" denoise moving.csv --columns gyro_1 --method "$method" --model model.json -q -o out.csv
        echo "$fs Hz, DLPF $bw Hz (calibrated: $est), $motion, $method: $(score moving.csv out.csv "$fs")"
      done
    done
  done
done
