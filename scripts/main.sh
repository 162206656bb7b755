#!/usr/bin/env bash
# The main job, from a fresh clone: the pendulum-world push experiment (open loop vs
# capture steps vs the capturability bound). Prints a table and, as its last line, a
# JSON summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release --example lipm_push_recovery -- "$@"
