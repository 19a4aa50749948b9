# Shared preamble of the bench scripts (sourced, not run): strict mode, the repository root as
# the working directory, the release binary built ($bin), a scratch directory removed on exit
# ($dir), and now() for wall-clock stamps.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cargo build --release -q -p gyroarray-cli
bin=$PWD/target/release/gyroarray
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
now() { date +%s.%N; }
