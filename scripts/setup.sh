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
# MuJoCo for capture-step-sim: the shared library and headers from the official PyPI
# wheel, unpacked into third_party/mujoco (idempotent; about 10 s the first time).
if ! python3 -m pip --version >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update && DEBIAN_FRONTEND=noninteractive apt-get install -y python3-pip
  fi
fi
bash "$(dirname "$0")/../capture-step-sim/setup-mujoco.sh" >/dev/null
