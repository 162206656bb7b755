#!/usr/bin/env bash
# Installs what the project needs on a fresh Debian machine (run as root, or with a
# Rust toolchain that rustup manages). Idempotent: safe to run every time.
set -euo pipefail
if ! command -v cargo >/dev/null 2>&1; then
  echo "setup: cargo not found; install Rust (rustup) first" >&2
  exit 1
fi
# The Cortex-M4F target the core must build for.
if ! rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
  rustup target add thumbv7em-none-eabihf
fi
# rustfmt and clippy (present on most toolchains; add them if not).
for component in rustfmt clippy; do
  if ! rustup component list --installed 2>/dev/null | grep -q "^${component}"; then
    rustup component add "${component}"
  fi
done
