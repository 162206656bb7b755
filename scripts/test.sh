#!/usr/bin/env bash
# Every test of the project, from a fresh clone: set-up, format, lints, tests, docs,
# and the no_std build for the Cortex-M4F. This is exactly what CI runs.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== cargo fmt --check"
cargo fmt --all -- --check
echo "== cargo clippy (all targets, -D warnings)"
cargo clippy --workspace --all-targets -- -D warnings
echo "== cargo clippy with the optional features"
cargo clippy -p capture-step-core --all-targets --features serde -- -D warnings
cargo clippy -p capture-step-hal --all-targets --all-features -- -D warnings
echo "== cargo test"
cargo test --workspace
echo "== golden trace: unoptimised and release builds give the stored bits"
cargo test --profile debug-check --test golden_trace
cargo test --release --test golden_trace
echo "== cargo doc (warnings are errors)"
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
echo "== capture-step-core for thumbv7em-none-eabihf (no_std, no alloc)"
cargo build -p capture-step-core --target thumbv7em-none-eabihf --release
cargo build -p capture-step-core --target thumbv7em-none-eabihf --release --features defmt,serde
echo "== capture-step-hal for thumbv7em-none-eabihf (no_std, no alloc)"
cargo build -p capture-step-hal --target thumbv7em-none-eabihf --release
cargo build -p capture-step-hal --target thumbv7em-none-eabihf --release --features defmt
cargo build -p capture-step-hal --target thumbv7em-none-eabihf --release --features async,defmt
echo "== Cortex-M4F firmware (QEMU): fmt, clippy, instructions per tick, bit-identical trace"
(cd examples/mcu-qemu && cargo fmt -- --check && cargo clippy --release -- -D warnings)
# Gates the shipped build (opt-level 3): max ≤ 15,000 instructions per tick and the
# golden hash reproduced on the emulated M4F.
MCU_PROFILES=release bash scripts/mcu-instructions.sh
echo "== the root package without MuJoCo (capture-step-sim without its default feature)"
# A MuJoCo folder that does not exist: mujoco-rs's build script would fail if anything
# the root package builds depended on it.
MUJOCO_DYNAMIC_LINK_DIR=/nonexistent cargo check -p capture-step --all-targets
echo "== Cortex-M4F board-loop firmware (QEMU): BoardLoop + core against the emulated chain"
# Instructions per cycle, core tick and bus handling apart; exits non-zero if the
# firmware's fault checks fail. About 40 s from a clean build, 1 s to run.
bash scripts/mcu-board-loop.sh
echo "== OpenCR (STM32F746) firmware example: fmt, clippy, build for thumbv7em-none-eabihf"
(cd examples/opencr && cargo fmt -- --check && cargo clippy --release --locked -- -D warnings \
  && cargo build --release --locked)
echo "== all checks passed"
