#!/usr/bin/env bash
# The pendulum-world push experiment, from a fresh clone (open loop vs capture steps
# vs the capturability bound): writes out/pendulum/, prints a table and, as its last
# line, a JSON summary. Flags go to the example (`--help`).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
cargo run --release --example lipm_push_recovery -- "$@"
