# Sourced (not run) by tools/regress.sh and bench/compare_commits.sh, with $base set to a
# commit: builds BASE's gyroarray in a git worktree under target/regress/ (kept, so later runs
# only rebuild what changed) and the working tree's, and sets $root, $rev, $work, $base_bin
# and $new_bin. Strict mode and the repository root as the working directory.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
rev=$(git rev-parse --verify "$base^{commit}")
work=$root/target/regress
mkdir -p "$work"
src=$work/base-src
if [ -d "$src" ]; then
  git -C "$src" checkout -q --detach "$rev"
else
  git worktree add -q --detach "$src" "$rev"
fi
echo "== building base $base ($(git rev-parse --short "$rev"))" >&2
(cd "$src" && CARGO_TARGET_DIR=$work/base-target cargo build --release -q -p gyroarray-cli)
echo "== building the working tree" >&2
cargo build --release -q -p gyroarray-cli
base_bin=$work/base-target/release/gyroarray
new_bin=$root/target/release/gyroarray
