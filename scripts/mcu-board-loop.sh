#!/usr/bin/env bash
# The whole board loop (capture-step-hal BoardLoop + capture-step-core) on an emulated
# Cortex-M4F (QEMU mps2-an386) against the HAL's in-memory emulated servo chain and IMU:
# the firmware examples/mcu-qemu/src/bin/board-loop.rs, instructions counted exactly by
# the TCG plugin of examples/mcu-qemu/plugin (the same one scripts/mcu-instructions.sh
# uses).
#
# Per run (Sync Read, then Fast Sync Read; 500 cycles each, 20 XM430 at 1 Mbit/s, faults
# injected at cycles 200-219, 300, 350-369) it prints instructions per cycle for:
#   tick   Controller::tick
#   read   the cycle up to the tick: present-position read, retries, IMU, Sensors
#   write  the cycle after the tick: goal conversion, Sync Write, report
#   bus    read + write (the board's side of the bus handling)
#   servos the emulated servos' own work (not the board's; excluded from the above)
# as max / mean over all cycles and the mean over cycles 100-199 (walking, no fault).
#
# Set-up as scripts/mcu-instructions.sh (qemu-system-arm, gcc, the thumbv7em target;
# installed if missing, as root). Exits non-zero if the firmware's checks fail (exit
# status, RESULT line) or the marker count is off. MCU_QEMU_TIMEOUT (default 120 s).
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
FW="$ROOT/examples/mcu-qemu"
QEMU_TIMEOUT="${MCU_QEMU_TIMEOUT:-120}"

if [ "$(id -u)" -eq 0 ]; then
  missing=""
  command -v qemu-system-arm >/dev/null 2>&1 || missing="$missing qemu-system-arm"
  command -v gcc >/dev/null 2>&1 || missing="$missing gcc"
  if [ -n "$missing" ]; then
    apt-get update
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive apt-get install -y $missing
  fi
fi
for tool in qemu-system-arm gcc timeout cargo; do
  command -v "$tool" >/dev/null 2>&1 || { echo "mcu-board-loop: $tool is missing" >&2; exit 1; }
done
if ! rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
  rustup target add thumbv7em-none-eabihf
fi

# The firmware's target directory: CARGO_TARGET_DIR (absolute) if set, as cargo does.
TARGET_DIR="${CARGO_TARGET_DIR:-$FW/target}"
PLUGIN_DIR="$TARGET_DIR/plugin"
PLUGIN="$PLUGIN_DIR/libsevcount.so"
mkdir -p "$PLUGIN_DIR"
gcc -shared -fPIC -O2 -Wall -Wextra -fvisibility=hidden -o "$PLUGIN" "$FW/plugin/sevcount.c"

echo "== board-loop firmware: build (release, opt-level 3)"
(cd "$FW" && cargo build --locked --release --bin board-loop)
ELF="$TARGET_DIR/thumbv7em-none-eabihf/release/board-loop"

WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
echo "== board-loop firmware: run under QEMU"
set +e
timeout "$QEMU_TIMEOUT" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
  -semihosting-config enable=on,target=native -plugin "$PLUGIN,out=$WORK/counts.txt" \
  -kernel "$ELF" < /dev/null > "$WORK/out.txt"
rc=$?
set -e
cat "$WORK/out.txt"
if [ "$rc" -ne 0 ]; then
  echo "mcu-board-loop: FIRMWARE FAILED (exit status $rc; 124 = timeout)" >&2
  exit 1
fi

awk '
  FNR == NR {
    if ($1 == "MARKERS") { split($2, a, "="); cal = a[2] + 0 }
    else if ($1 == "RUN") { nruns++; name[nruns] = $2; split($3, b, "="); cyc[nruns] = b[2] + 0 }
    else if ($1 == "RESULT") { result = $2 }
    next
  }
  { line++; cnt[line] = $1 + 0; paused[line] = $2 + 0 }
  END {
    want = cal
    for (r = 1; r <= nruns; r++) want += 3 * cyc[r]
    if (line != want) { printf "mcu-board-loop: expected %d intervals, got %d\n", want, line; exit 1 }
    over = cnt[1]
    for (i = 2; i <= cal; i++) if (cnt[i] < over) over = cnt[i]
    printf "marker overhead %d instruction(s) per interval (subtracted)\n", over
    base = cal
    for (r = 1; r <= nruns; r++) {
      split("", mx); split("", sm); split("", cl)
      for (k = 0; k < cyc[r]; k++) {
        i = base + 3 * k
        v["read"] = cnt[i + 1] - over; v["tick"] = cnt[i + 2] - over; v["write"] = cnt[i + 3] - over
        v["bus"] = v["read"] + v["write"]; v["servos"] = paused[i + 1] + paused[i + 3]
        for (p in v) {
          if (k == 0 || v[p] > mx[p]) mx[p] = v[p]
          sm[p] += v[p]
          if (k >= 100 && k < 200) cl[p] += v[p]
        }
      }
      printf "[%s] instructions per cycle over %d cycles (20 servos, 1 Mbit/s):\n", name[r], cyc[r]
      n = split("tick read write bus servos", order, " ")
      for (j = 1; j <= n; j++) {
        p = order[j]
        printf "[%s]   %-6s max %7d  mean %9.1f  clean mean %9.1f\n", name[r], p, mx[p], sm[p] / cyc[r], cl[p] / 100
      }
      base += 3 * cyc[r]
    }
    if (result != "ok") { print "mcu-board-loop: firmware checks failed"; exit 1 }
  }' "$WORK/out.txt" "$WORK/counts.txt"
echo "mcu-board-loop: ok"
