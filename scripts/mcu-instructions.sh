#!/usr/bin/env bash
# Instructions per `Controller::tick` on an emulated Cortex-M4F (QEMU mps2-an386), over
# the golden walk-and-push trace (2400 ticks), counted exactly by a small TCG plugin.
#
# Installs what it needs on a fresh Debian machine (as root): qemu-system-arm, gcc, the
# thumbv7em-none-eabihf target. Builds the firmware in examples/mcu-qemu with each
# profile in MCU_PROFILES (default: "release release-s", i.e. opt-level 3 and "s"),
# builds the plugin, runs the firmware under QEMU with a timeout and prints, per
# profile: max and mean instructions per tick (marker overhead subtracted), where the
# max is, the first tick, per-mode figures, the budget check and the FNV-1a-64 hash of
# the outputs against tests/golden/tick_trace.fnv64.
#
# Exits non-zero if a firmware run fails, a hash differs from the golden one, or a max
# exceeds the budget (MCU_BUDGET, default 15000 instructions per tick).
#
# Options: --functions  also print a flat profile (instructions per tick by function;
#                       needs llvm-nm or arm-none-eabi-nm; slower run).
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
FW="$ROOT/examples/mcu-qemu"
BUDGET="${MCU_BUDGET:-15000}"
PROFILES="${MCU_PROFILES:-release release-s}"
QEMU_TIMEOUT="${MCU_QEMU_TIMEOUT:-120}"
FUNCTIONS=0
for arg in "$@"; do
  case "$arg" in
    --functions) FUNCTIONS=1 ;;
    *) echo "usage: $0 [--functions]" >&2; exit 2 ;;
  esac
done

# ---- set-up ------------------------------------------------------------------------
APT_UPDATED=0
apt_install() {
  if [ "$(id -u)" -ne 0 ]; then
    echo "mcu: '$*' is missing; run as root to install it (apt-get install -y $*)" >&2
    exit 1
  fi
  if [ "$APT_UPDATED" -eq 0 ]; then
    apt-get update
    APT_UPDATED=1
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y "$@"
}
command -v qemu-system-arm >/dev/null 2>&1 || apt_install qemu-system-arm
command -v gcc >/dev/null 2>&1 || apt_install gcc
command -v timeout >/dev/null 2>&1 || apt_install coreutils
if ! command -v cargo >/dev/null 2>&1; then
  echo "mcu: cargo not found; install Rust (rustup) first" >&2
  exit 1
fi
if ! rustup target list --installed 2>/dev/null | grep -qx thumbv7em-none-eabihf; then
  rustup target add thumbv7em-none-eabihf
fi
echo "mcu: $(qemu-system-arm --version | head -n 1)"

# ---- plugin ------------------------------------------------------------------------
# The firmware's target directory: CARGO_TARGET_DIR (absolute) if set, as cargo does.
TARGET_DIR="${CARGO_TARGET_DIR:-$FW/target}"
PLUGIN_DIR="$TARGET_DIR/plugin"
PLUGIN="$PLUGIN_DIR/libsevcount.so"
mkdir -p "$PLUGIN_DIR"
gcc -shared -fPIC -O2 -Wall -Wextra -fvisibility=hidden -o "$PLUGIN" "$FW/plugin/sevcount.c"

GOLDEN="$(tr -d '[:space:]' < "$ROOT/tests/golden/tick_trace.fnv64")"
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT

NM=""
if [ "$FUNCTIONS" -eq 1 ]; then
  for candidate in llvm-nm arm-none-eabi-nm \
    "$(rustc --print sysroot)/lib/rustlib/x86_64-unknown-linux-gnu/bin/llvm-nm"; do
    if command -v "$candidate" >/dev/null 2>&1 || [ -x "$candidate" ]; then
      NM="$candidate"
      break
    fi
  done
  if [ -z "$NM" ]; then
    echo "mcu: --functions needs llvm-nm (apt-get install llvm, or rustup component add" \
      "llvm-tools) or arm-none-eabi-nm (apt-get install binutils-arm-none-eabi)" >&2
    exit 1
  fi
fi

# ---- per profile -------------------------------------------------------------------
STATUS=0
for profile in $PROFILES; do
  case "$profile" in
    release) label="release, opt-level 3" ;;
    release-s) label="release-s, opt-level \"s\"" ;;
    *) label="$profile" ;;
  esac
  echo "== [$label] build"
  (cd "$FW" && cargo build --locked --profile "$profile")
  ELF="$TARGET_DIR/thumbv7em-none-eabihf/$profile/capture-step-mcu-qemu"
  COUNTS="$WORK/counts-$profile.txt"
  OUT="$WORK/firmware-$profile.txt"
  PLUGIN_ARGS="$PLUGIN,out=$COUNTS"
  if [ "$FUNCTIONS" -eq 1 ]; then
    PLUGIN_ARGS="$PLUGIN_ARGS,hist=$WORK/hist-$profile.txt"
  fi
  echo "== [$label] run under QEMU"
  set +e
  timeout "$QEMU_TIMEOUT" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -nographic \
    -semihosting-config enable=on,target=native -plugin "$PLUGIN_ARGS" \
    -kernel "$ELF" < /dev/null > "$OUT"
  rc=$?
  set -e
  if [ "$rc" -ne 0 ]; then
    cat "$OUT"
    echo "mcu: [$label] FIRMWARE FAILED (exit status $rc; 124 = timeout)" >&2
    STATUS=1
    continue
  fi

  # Summary. Firmware output gives the number of calibration pairs and the mode changes;
  # the plugin's file has one count per marker pair: calibration pairs first, then ticks.
  if ! awk -v label="$label" -v budget="$BUDGET" -v golden="$GOLDEN" '
    FNR == NR {
      if ($1 == "MARKERS") {
        split($2, a, "="); cal = a[2] + 0
        split($3, b, "="); ticks = b[2] + 0
      } else if ($1 == "MODE") {
        nchg++; chg_tick[nchg] = $2 + 0; chg_mode[nchg] = $3
      } else if ($1 == "HASH") {
        hash = $2
      } else if ($1 == "RESULT") {
        result = $2
      }
      next
    }
    {
      line++
      if (line <= cal) {
        if (line == 1 || $1 < overhead) overhead = $1
        if (line == 1 || $1 > overhead_max) overhead_max = $1
        next
      }
      v[line - cal - 1] = $1
    }
    END {
      n = line - cal
      if (cal < 1 || n != ticks) {
        printf "mcu: [%s] expected %d calibration + %d tick intervals, got %d\n", label, cal, ticks, line
        exit 1
      }
      c = 1; mode = chg_mode[1]
      for (t = 0; t < n; t++) {
        while (c < nchg && chg_tick[c + 1] <= t) { c++; mode = chg_mode[c] }
        x = v[t] - overhead
        sum += x
        if (t == 0 || x > max) { max = x; max_t = t; max_mode = mode }
        if (t == 0 || x < min) min = x
        if (!(mode in mcount)) { order[++nmodes] = mode; mmax[mode] = x; mmin[mode] = x }
        mcount[mode]++; msum[mode] += x
        if (x > mmax[mode]) mmax[mode] = x
        if (x < mmin[mode]) mmin[mode] = x
      }
      printf "[%s] marker overhead %d instruction(s) (empty interval; subtracted)%s\n", label, overhead, (overhead_max != overhead ? " NOT CONSTANT" : "")
      printf "[%s] instructions per tick over %d ticks: max %d (tick %d, %s), mean %.1f, min %d, first tick %d\n", label, n, max, max_t, max_mode, sum / n, min, v[0] - overhead
      for (i = 1; i <= nmodes; i++) {
        m = order[i]
        printf "[%s]   %-8s %4d ticks: mean %7.1f  min %5d  max %5d\n", label, m, mcount[m], msum[m] / mcount[m], mmin[m], mmax[m]
      }
      ok_budget = (max <= budget)
      printf "[%s] budget %d per tick (max): %s (max is %.1f%% of budget)\n", label, budget, (ok_budget ? "OK" : "EXCEEDED"), 100 * max / budget
      ok_hash = (hash == golden)
      printf "[%s] hash %s, golden %s: %s\n", label, hash, golden, (ok_hash ? "MATCH (bit-identical to the host)" : "MISMATCH")
      if (result != "ok") { printf "[%s] firmware checks: %s\n", label, result; exit 1 }
      exit !(ok_budget && ok_hash)
    }' "$OUT" "$COUNTS"; then
    STATUS=1
  fi

  if [ "$FUNCTIONS" -eq 1 ]; then
    echo "[$label] flat profile inside ticks (instructions per tick by function):"
    "$NM" -n -S -C -t d --defined-only "$ELF" | awk '$3 ~ /^[tTwW]$/' > "$WORK/syms-$profile.txt"
    awk -v ticks=2400 '
      FNR == NR {
        a = $1 + 0; a -= a % 2; sz = $2 + 0
        name = $0; sub(/^[^ ]+ [^ ]+ [^ ]+ /, "", name); sub(/::h[0-9a-f]+$/, "", name)
        ns++; sa[ns] = a; se[ns] = a + sz; sn[ns] = name
        next
      }
      {
        addr = $1 + 0; cnt = $2 + 0; total += cnt
        lo = 1; hi = ns; f = 0
        while (lo <= hi) { mid = int((lo + hi) / 2); if (sa[mid] <= addr) { f = mid; lo = mid + 1 } else hi = mid - 1 }
        name = (f && addr < se[f]) ? sn[f] : "?"
        per[name] += cnt
      }
      END { for (k in per) printf "%9.1f %5.1f%%  %s\n", per[k] / ticks, 100 * per[k] / total, k }
    ' "$WORK/syms-$profile.txt" "$WORK/hist-$profile.txt" | sort -rn | head -n 20
  fi
done

if [ "$STATUS" -ne 0 ]; then
  echo "mcu: FAILED (see above)" >&2
else
  echo "mcu: all profiles within budget and bit-identical to the golden trace"
fi
exit "$STATUS"
