#!/usr/bin/env bash
# Byte-for-byte regression of the CLI: runs the fixed corpus of invocations in
# tools/regress/corpus.sh with the binary of BASE (a commit; default HEAD) and with the binary of
# the working tree, and compares every case's stdout, stderr, exit code and written files.
#
#   bash tools/regress.sh [BASE]        # e.g. before a refactor: bash tools/regress.sh HEAD
#
# Exit 0 when every case is identical; 1 with the differing cases listed (and a diff of the
# first few). BASE is built in a git worktree under target/regress/ (kept, so later runs only
# rebuild what changed). Needs python3 (one fixture is written with it).
base=${1:-HEAD}
# The base binary, from a worktree of BASE, and the working tree's.
source "$(dirname "${BASH_SOURCE[0]}")/base_and_new.sh"

# Runs every case of the corpus with binary $1 into directory $2. The fixtures are reached
# through one fixed path ($work/fixtures, a link to this run's), so messages that name them
# are alike in both runs.
run_corpus() {
  local bin=$1 out=$2
  rm -rf "$out"
  mkdir -p "$out/cases/fixtures"
  ln -sfn "$out/cases/fixtures" "$work/fixtures"
  local name cmd
  while IFS=$'\t' read -r name cmd; do
    case "$name" in ''|'#'*) continue ;; esac
    local dir=$out/cases/$name
    mkdir -p "$dir/cwd"
    (
      cd "$dir/cwd"
      G=$bin F=$work/fixtures R=$root timeout 300 bash -c "$cmd" >"$dir/stdout" 2>"$dir/stderr" </dev/null
      echo $? >"$dir/rc"
    ) || true
  done <"$root/tools/regress/corpus.sh"
  # What differs from run to run by nature: throughput figures and temporary file names.
  find "$out/cases" -type f \( -name stdout -o -name stderr \) -exec sed -i -E \
    -e 's/ in [0-9.]+ s \([0-9.]+ MB\/s\)/ in T s (S MB\/s)/' \
    -e 's/\.gyroarray-[A-Za-z0-9]{6}\.tmp/.gyroarray-XXXXXX.tmp/g' {} +
}

t0=$(date +%s)
run_corpus "$base_bin" "$work/out-base"
run_corpus "$new_bin" "$work/out-new"
cases=$(find "$work/out-base/cases" -mindepth 1 -maxdepth 1 -type d | wc -l)
if diff -rq "$work/out-base/cases" "$work/out-new/cases" >"$work/diff.txt"; then
  echo "regress: all $cases cases identical to $base ($(git rev-parse --short "$rev")) byte for byte ($(($(date +%s) - t0)) s)"
  exit 0
fi
echo "regress: differences against $base ($(git rev-parse --short "$rev")):"
sed -e "s#$work/out-base/cases/##g" -e "s#$work/out-new/cases/##g" "$work/diff.txt"
diff -r "$work/out-base/cases" "$work/out-new/cases" | head -60 || true
exit 1
