# The fixed corpus of CLI invocations that tools/regress.sh runs with two binaries and compares
# byte for byte (stdout, stderr, exit code, every file written). One case per line:
#   NAME<TAB>COMMAND
# COMMAND runs under bash in an empty directory of its own, with $G the binary under test,
# $F the fixtures directory (made by the `fixture-*` cases, which run first, in order) and $R
# the repository's test data. Keep each case short: the whole corpus runs in about a minute.

# Fixtures, made by the binary under test (so they are compared too).
fixture-paper	$G simulate --duration 40 --seed 3 -o $F/paper.csv
fixture-sine	$G simulate --duration 40 --seed 4 --profile sine:20:0.1 -o $F/sine.csv
fixture-mpu	$G simulate --preset mpu6050 --duration 60 --rate 100 --seed 5 -o $F/mpu.csv
fixture-long	$G simulate --preset paper --gyros 3 --rate 100 --duration 300 --seed 6 --decimals 6 -o $F/long.csv
fixture-table	printf 'time_s,rate_dps\n0,0\n5,10\n10,-10\n20,0\n' > $F/table.csv && $G simulate --duration 20 --profile csv:$F/table.csv --seed 8 -o $F/table_run.csv
fixture-raw	$G simulate --preset mpu6050 --duration 30 --rate 100 --seed 9 | awk -F, 'NR>1{print $2}' | python3 -c 'import sys,struct; sys.stdout.buffer.write(b"".join(struct.pack("<d",float(l)) for l in sys.stdin))' > $F/one.f64
fixture-gappy	awk -F, 'NR==1 || (NR<2000 || NR>2010)' $F/paper.csv > $F/gappy.csv
fixture-nan	awk -F, 'BEGIN{OFS=","} NR==500{$3="NaN"} NR==900{$2=""} {print}' $F/paper.csv > $F/nan.csv
fixture-imu0	awk -F, 'BEGIN{OFS=","} {print $1,$2}' $F/paper.csv > $F/imu0.csv
fixture-imu1	awk -F, 'BEGIN{OFS=","} {print $1,$3}' $F/paper.csv > $F/imu1.csv
fixture-model	printf '{"dt":0.006666666666666667,"q":[[1e-8,0,0,0,0],[0,1e-8,0,0,0],[0,0,1e-8,0,0],[0,0,0,1e-8,0],[0,0,0,0,0.001]],"r":[[0.0026,0.0003,0.0003,0.0003],[0.0003,0.0026,0.0003,0.0003],[0.0003,0.0003,0.0026,0.0003],[0.0003,0.0003,0.0003,0.0026]],"x0":[0,0,0,0,0],"p0":[[0.0001,0,0,0,0],[0,0.0001,0,0,0],[0,0,0.0001,0,0],[0,0,0,0.0001,0],[0,0,0,0,1]]}' > $F/model.json

# Help texts.
help	$G --help
help-simulate	$G simulate --help
help-allan	$G allan --help
help-denoise	$G denoise --help
help-stream	$G stream --help
help-info	$G info --help
help-compare	$G compare --help
version	$G --version

# simulate
sim-default	$G simulate --samples 300
sim-mpu	$G simulate --preset mpu6050 --samples 300 --seed 2
sim-config	$G simulate --config $R/examples/sim/paper-array.toml --samples 200 --seed 7
sim-print	$G simulate --preset paper --print-config
sim-print-mpu	$G simulate --preset mpu6050 --gyros 3 --print-config
sim-sine	$G simulate --samples 400 --profile sine:20:0.1:30 --decimals 6
sim-static	$G simulate --samples 100 --profile static:5 --gyros 2
sim-file	$G simulate --samples 500 -o out.csv && cat out.csv | head -3
sim-bad-profile	$G simulate --profile wobble
sim-bad-config	printf '[noise]\narw = 0.3\n' > b.toml && $G simulate --config b.toml
sim-bad-corr	printf 'preset = "paper"\n[correlation]\narw = [[1, 0.9], [0.9, 1]]\n' > c.toml && $G simulate --config c.toml --gyros 3
sim-missing-table	$G simulate --profile csv:nope.csv

# allan
allan-table	$G allan $F/paper.csv
allan-json	$G allan $F/paper.csv --format json
allan-csv	$G allan $F/mpu.csv --format csv --taus per-decade:10
allan-adev	$G allan $F/paper.csv --deviation adev --columns gyro_1,gyro_3
allan-mdev	$G allan $F/paper.csv --deviation mdev --columns 2
allan-ohdev	$G allan $F/long.csv --deviation ohdev --taus decade
allan-all	$G allan $F/mpu.csv --taus all --tau-max full --format csv
allan-seconds	$G allan $F/long.csv --taus 0.1,1,10 --ci 0.95
allan-fitmin	$G allan $F/long.csv --fit-tau-min 0.5
allan-plot	$G allan $F/paper.csv --plot a.svg --kalibr imu.yaml -o a.txt
allan-stream	$G allan $F/long.csv --stream
allan-stream-stdin	cat $F/long.csv | $G allan - --stream --format json
allan-raw	$G allan $F/one.f64 --input-format f64 --rate 100 --format json
allan-raw-stream	$G allan $F/one.f64 --input-format f64 --rate 100 --stream
allan-gaps-error	$G allan $F/gappy.csv
allan-gaps-split	$G allan $F/gappy.csv --gaps split
allan-gaps-interp	$G allan $F/gappy.csv --gaps interpolate --format csv
allan-nan-error	$G allan $F/nan.csv
allan-nan-skip	$G allan $F/nan.csv --missing skip
allan-multi	$G allan $F/imu0.csv $F/imu1.csv
allan-kth	$G allan $R/tests/data/kth_mimu4444_exp1_static_gz.csv --format json
allan-mcap	$G allan $R/crates/gyroarray-cli/tests/data/formats/imu3.mcap --format csv
allan-bag	$G allan $R/crates/gyroarray-cli/tests/data/formats/imu3.bag --format csv
allan-ulog	$G allan $R/crates/gyroarray-cli/tests/data/formats/imu3.ulg --format csv
allan-ulog-combined	$G allan $R/crates/gyroarray-cli/tests/data/formats/combined.ulg --format csv
allan-topic	$G allan $R/crates/gyroarray-cli/tests/data/formats/imu3.mcap --topic /imu1 --columns /imu1:z
allan-fuzz-mcap	$G allan $R/crates/gyroarray-cli/tests/data/formats/fuzz/mcap-attachment.mcap
allan-fuzz-ulog	$G allan $R/crates/gyroarray-cli/tests/data/formats/fuzz/ulog-short-message.ulg
allan-bad-col	$G allan $F/paper.csv --columns nope
allan-bad-taus	$G allan $F/paper.csv --taus sometimes
allan-no-file	$G allan nope.csv
allan-binary	printf '\x00\x01\x02binary\xff\xfe' > x.csv && $G allan x.csv
allan-empty	: > e.csv && $G allan e.csv
allan-short	printf 'time_s,a\n0,1\n0.1,2\n0.2,3\n' > s.csv && $G allan s.csv
allan-stream-bad	$G allan $F/paper.csv --stream --deviation mdev

# denoise
dn-sh	$G denoise $F/paper.csv
dn-sh-quiet	$G denoise $F/paper.csv -q --method sage-husa -o out.csv && md5sum out.csv
dn-kalman	$G denoise $F/sine.csv --method kalman
dn-kalman-q	$G denoise $F/sine.csv --method kalman --q-omega 0.5
dn-kalman-model	$G denoise $F/paper.csv --method kalman --model $F/model.json
dn-kalman-smooth	$G denoise $F/sine.csv --method kalman --smooth
dn-sh-model	$G denoise $F/paper.csv --method sage-husa --model $F/model.json --forgetting 0.97
dn-sh-paper	$G denoise $F/sine.csv --method sage-husa --r-update paper
dn-sh-biased	$G denoise $F/sine.csv --method sage-husa --r-update biased
dn-sh-residual	$G denoise $F/sine.csv --method sage-husa --r-update residual
dn-sh-rq	$G denoise $F/paper.csv --method sage-husa --adapt rq
dn-sh-single	$G denoise $F/mpu.csv --method sage-husa
dn-avg	$G denoise $F/paper.csv --method average
dn-avg-equal	$G denoise $F/paper.csv --method average --weights equal --columns gyro_1,gyro_2
dn-ma	$G denoise $F/paper.csv --method moving-average --window 15
dn-ma-centered	$G denoise $F/paper.csv --method moving-average --window 16 --centered
dn-ma-each	$G denoise $F/paper.csv --method moving-average --window 8 --each --weights equal
dn-wav	$G denoise $F/paper.csv --method wavelet
dn-wav-swt	$G denoise $F/paper.csv --method wavelet --wavelet sym8 --transform swt --threshold sure
dn-wav-opts	$G denoise $F/mpu.csv --method wavelet --wavelet coif3 --level 4 --mode periodization --threshold minimax --thresholding hard --noise per-level
dn-wav-bayes	$G denoise $F/mpu.csv --method wavelet --threshold bayes --thresholding garrote --shifts 4
dn-wav-heur	$G denoise $F/mpu.csv --method wavelet --threshold heursure --transform swt --level 3
dn-wav-causal	$G denoise $F/paper.csv --method wavelet --causal-window 128 --causal-delay 16
dn-wav-causal-each	$G denoise $F/paper.csv --method wavelet --causal-window 64 --each
dn-wav-each	$G denoise $F/paper.csv --method wavelet --each
dn-f64	$G denoise $F/paper.csv --method kalman --output-format f64 | md5sum
dn-stdin	cat $F/paper.csv | $G denoise - --method average
dn-gaps-split	$G denoise $F/gappy.csv --gaps split --method kalman
dn-gaps-split-ma	$G denoise $F/gappy.csv --gaps split --method moving-average --window 9 --centered
dn-gaps-split-smooth	$G denoise $F/gappy.csv --gaps split --method kalman --smooth
dn-gaps-interp	$G denoise $F/gappy.csv --gaps interpolate --method sage-husa
dn-nan-skip	$G denoise $F/nan.csv --missing skip --method kalman
dn-nan-skip-sh	$G denoise $F/nan.csv --missing skip --method sage-husa
dn-nan-skip-wav	$G denoise $F/nan.csv --missing skip --method wavelet
dn-multi	$G denoise $F/imu0.csv $F/imu1.csv --method average
dn-kth	$G denoise $R/tests/data/kth_mimu4444_exp1_static_gz.csv --method sage-husa
dn-kth-ma	$G denoise $R/tests/data/kth_mimu4444_exp1_static_gz.csv --method moving-average --window 15
dn-mcap	$G denoise $R/crates/gyroarray-cli/tests/data/formats/imu3.mcap --method average --weights equal
dn-raw	$G denoise $F/one.f64 --input-format f64 --rate 100 --method moving-average --window 5
dn-bad-method	$G denoise $F/paper.csv --method magic
dn-bad-each	$G denoise $F/paper.csv --method kalman --each
dn-bad-smooth	$G denoise $F/paper.csv --method sage-husa --smooth
dn-bad-window	$G denoise $F/paper.csv --method moving-average
dn-bad-window0	$G denoise $F/paper.csv --method moving-average --window 0
dn-bad-window-big	$G denoise $F/paper.csv --method moving-average --window 100000000
dn-bad-window-flag	$G denoise $F/paper.csv --method kalman --window 4
dn-bad-wavelet	$G denoise $F/paper.csv --method wavelet --wavelet db99
dn-bad-mode	$G denoise $F/paper.csv --method wavelet --mode sideways
dn-bad-level	$G denoise $F/paper.csv --method wavelet --level 40
dn-bad-causal	$G denoise $F/paper.csv --method wavelet --causal-window 16 --causal-delay 16
dn-bad-causal-big	$G denoise $F/paper.csv --method wavelet --causal-window 10000000
dn-bad-forgetting	$G denoise $F/paper.csv --method sage-husa --forgetting 1.5
dn-bad-model-width	$G denoise $F/imu0.csv --method kalman --model $F/model.json
dn-bad-model-file	printf '{"dt":0.01,\n"q": [[1]' > m.json && $G denoise $F/paper.csv --method kalman --model m.json
dn-bad-model-missing	$G denoise $F/paper.csv --method kalman --model none.json
dn-untunable	printf 'time_s,a,b\n' > u.csv && for k in $(seq 0 400); do echo "$k,1,1" >> u.csv; done && $G denoise u.csv --method kalman
dn-inf	awk -F, 'BEGIN{OFS=","} NR==300{$2="1e400"} {print}' $F/paper.csv > i.csv && $G denoise i.csv --method kalman
dn-bad-out	$G denoise $F/paper.csv --method average -o /no/such/dir/x.csv

# stream
st-ma	$G stream $F/paper.csv --method moving-average --window 15 --weights equal
st-ma-each	$G stream $F/paper.csv --method moving-average --window 4 --each
st-stdin	cat $F/paper.csv | $G stream --method average --weights equal
st-kalman	$G stream $F/paper.csv --method kalman --model $F/model.json
st-sh	$G stream $F/paper.csv --method sage-husa --model $F/model.json
st-avg-model	$G stream $F/paper.csv --method average --model $F/model.json
st-wav	$G stream $F/paper.csv --method wavelet --causal-window 64 --causal-delay 8 --weights equal
st-bad-lines	(head -50 $F/paper.csv; echo '1,2,x,4,5,6'; echo 'garbage'; tail -n +51 $F/paper.csv | head -50) | $G stream --method average --weights equal
st-no-model	$G stream $F/paper.csv --method kalman
st-optimal	$G stream $F/paper.csv --method average
st-smooth	$G stream $F/paper.csv --method kalman --smooth --model $F/model.json
st-centered	$G stream $F/paper.csv --method moving-average --window 3 --centered
st-wav-nowin	$G stream $F/paper.csv --method wavelet
st-raw	$G stream $F/one.f64 --input-format f64
st-empty	: | $G stream --method average --weights equal
st-rate	printf 'a,b\n1,2\n3,4\n' | $G stream --method average --weights equal --rate 10

# info
info-text	$G info $F/paper.csv
info-json	$G info $F/long.csv --format json
info-gappy	$G info $F/gappy.csv
info-raw	$G info $F/one.f64 --input-format f64 --channels 1 --rate 100
info-mcap	$G info $R/crates/gyroarray-cli/tests/data/formats/imu3.mcap
info-bag	$G info $R/crates/gyroarray-cli/tests/data/formats/imu3.bag --format json
info-ulog	$G info $R/crates/gyroarray-cli/tests/data/formats/imu3.ulg
info-kth	$G info $R/tests/data/kth_mimu4444_exp1_static_gz.csv
info-stdin	cat $F/mpu.csv | $G info -
info-nan	$G info $F/nan.csv --missing skip

# compare
cmp-default	$G compare
cmp-json	$G compare --format json
cmp-html	$G compare --format html -o r.html
cmp-mpu	$G compare --simulate mpu6050 --methods raw,kalman,sage-husa --format json
cmp-config	$G compare --simulate $R/examples/sim/paper-array.toml --seed 3 --methods raw,average,kalman
cmp-kth	$G compare $R/tests/data/kth_mimu4444_exp1_static_gz.csv --single imu6_gz_dps
cmp-kth-json	$G compare $R/tests/data/kth_mimu4444_exp1_static_gz.csv --format json --sine 10:0.5
cmp-moving	$G compare $F/paper.csv --moving $F/sine.csv --methods raw,kalman,sage-husa,moving-average
cmp-bandwidth	$G compare $F/paper.csv --bandwidth 5 --methods raw,kalman,moving-average,sage-husa
cmp-stdin	cat $F/paper.csv | $G compare - --methods raw,average,wavelet,wavelet-swt
cmp-bad-method	$G compare --methods raw,magic
cmp-bad-sine	$G compare --sine 20
cmp-bad-single	$G compare $F/paper.csv --single gyro_9
cmp-both	$G compare $F/paper.csv --simulate paper
cmp-bad-moving	$G compare $F/paper.csv --moving $F/mpu.csv
cmp-gappy	$G compare $F/gappy.csv
