#!/usr/bin/env bash
# The paper's calibration step on a MuJoCo robot (issue 9): record the open-loop gait
# (in place, forward, left, right; LOG_DURATION s each, seed 3, CSV logs with the feet's
# poses), fit the pendulum to the logs and write the fitted configurations, then walk
# them closed loop. Everything lands in out/fit/<robot name>/:
#   logs/*.csv               the open-loop logs (`walk --open-loop --csv`)
#   one-c.toml, one-c.json    the paper's fit (one C), ω from the realised footstep
#   per-axis.toml/.json       the fit with one C per axis, ω from the realised footstep
#   lateral.toml              the per-axis fit's lateral values (C_y for both axes, α,
#                             δ, ω) with the one-C fit's σ (its sagittal C_x is not
#                             determined by these gaits: README, "Fitted parameters")
#   gait.toml, gait.json      the one-C fit with C from the gait's step time and ω, σ
#                             from its realised footstep (`--c-from-step-time
#                             --omega-from-footstep --sigma-from-footstep`)
#   gait-kinematic.toml       gait.toml with footstep control's divisors of Eqs. (32)–(33)
#                             from the gait's kinematics (`--kinematic-footstep-gains`,
#                             docs/paper-notes.md N16; derived, not fitted)
#   plots/                    Fig. 5-style plots of the one-C fit
#   survey-<variant>.json/.md the closed-loop survey of each variant and of the
#                             robot's own config.toml ("shipped")
# Environment: ROBOT (folder, default the kid-size robot; its config.toml is the fit's
# base), OVERRIDES (partial configs on top of it for the logs, the fit's base and the
# "shipped" survey, e.g. a tuned gait; several, space-separated, are layered in order;
# the output folder is then out/fit/<robot>-<each override's name, joined by ->), LOGS (the open-loop logs, "VX,VY,VYAW:name ...",
# default in place, 0.2 forward, 0.2 left and right), LOG_DURATION (s, default 30),
# SEEDS (survey, default 3..6), SURVEY_DURATION (s, default 60), COMMANDS (survey,
# default |V̌| = 0.2 in every direction), SURVEYS (1, or 0: logs and fits only, no
# closed-loop surveys), SIM (a capture-step-sim binary to use instead of building one:
# scripts/sim-demo.sh passes the one it built with its video feature).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

ROBOT="${ROBOT:-capture-step-sim/robots/kid-size}"
NAME="$(basename "$ROBOT")"
OVERRIDES="${OVERRIDES:-}"
LOGS="${LOGS:-0,0,0:in-place 0.2,0,0:forward 0,0.2,0:left 0,-0.2,0:right}"
overrides=()
base_overrides=()
for file in $OVERRIDES; do
  NAME="$NAME-$(basename "$file" .toml)"
  overrides+=(--overrides "$file")
  base_overrides+=(--base-overrides "$file")
done
LOG_DURATION="${LOG_DURATION:-30}"
SEEDS="${SEEDS:-3..6}"
SURVEY_DURATION="${SURVEY_DURATION:-60}"
COMMANDS="${COMMANDS:-0,0,0;0.2,0,0;-0.2,0,0;0,0.2,0;0,-0.2,0;0,0,0.2;0,0,-0.2}"
OUT="out/fit/$NAME"
mkdir -p "$OUT/logs"
# Nothing from an earlier run with other LOGS or options is fitted or walked again.
rm -f "$OUT"/logs/*.csv "$OUT"/logs/*.json "$OUT"/{one-c,per-axis,gait,gait-kinematic,lateral}.{toml,json,txt} \
  "$OUT"/survey-*.md "$OUT"/survey-*.json
if [ -n "${SIM:-}" ]; then
  sim="$SIM"
else
  cargo build --release -q -p capture-step-sim
  sim=target/release/capture-step-sim
fi

echo "== open-loop logs: $NAME, $LOG_DURATION s each" >&2
pids=()
for spec in $LOGS; do
  "$sim" walk --robot "$ROBOT" "${overrides[@]}" --command "${spec%%:*}" \
    --duration "$LOG_DURATION" --seed 3 --open-loop --csv "$OUT/logs/${spec#*:}.csv" \
    --json "$OUT/logs/${spec#*:}.json" >/dev/null &
  pids+=($!)
done
for pid in "${pids[@]}"; do
  wait "$pid"
done

echo "== fit (one C, the paper's)" >&2
# May not validate (σ ≤ 0 where the CoM lags the feet): written anyway.
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" "${base_overrides[@]}" \
  --velocity-delay 0.02 --omega-from-footstep --out "$OUT/one-c.toml" \
  --json "$OUT/one-c.json" --plot "$OUT/plots" | tee "$OUT/one-c.txt" || true
echo "== fit (one C per axis)" >&2
# May not validate (a sagittal C_x outside the controller's range): written anyway.
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" "${base_overrides[@]}" \
  --velocity-delay 0.02 --omega-from-footstep --per-axis-pendulum \
  --out "$OUT/per-axis.toml" --json "$OUT/per-axis.json" | tee "$OUT/per-axis.txt" || true
echo "== fit (one C from the step time, ω and σ from the realised footstep)" >&2
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" "${base_overrides[@]}" \
  --velocity-delay 0.02 --c-from-step-time --omega-from-footstep --sigma-from-footstep \
  --out "$OUT/gait.toml" --json "$OUT/gait.json" | tee "$OUT/gait.txt" || true
echo "== the same fit with the divisors of Eqs. (32)-(33) from the gait's kinematics" >&2
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" "${base_overrides[@]}" \
  --velocity-delay 0.02 --c-from-step-time --omega-from-footstep --sigma-from-footstep \
  --kinematic-footstep-gains --out "$OUT/gait-kinematic.toml" | tee "$OUT/gait-kinematic.txt" || true

# The lateral variant: the per-axis fit's lateral parameters for both axes, with the
# one-C fit's σ, CoM offset and everything else (its whole configuration, which holds
# the base and OVERRIDES, with those five values replaced).
python3 - "$OUT" <<'EOF'
import json, re, sys
out = sys.argv[1]
per_axis = json.load(open(f"{out}/per-axis.json"))
v = lambda k: per_axis[k]["value"]
text = open(f"{out}/one-c.toml").read()
for key, value in [("pendulum_constant", v("C")), ("sagittal_pendulum_constant", 0.0),
                   ("lateral_apex_distance", v("alpha")), ("min_lateral_exchange", v("delta")),
                   ("max_lateral_exchange", v("omega"))]:
    text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
    assert n == 1, key
# The fit's first line (which logs) stays first; its "# C = …" lines, which would now be
# wrong, are replaced by what this file is.
lines = text.splitlines(keepends=True)
body = [l for l in lines[1:] if not l.startswith("# ")]
with open(f"{out}/lateral.toml", "w") as f:
    f.write(lines[0])
    f.write("# scripts/fit-robot.sh: the per-axis fit's lateral C_y (both axes), alpha, delta,\n")
    f.write(f"# omega = {v('C'):.5f}, {v('alpha'):.5f}, {v('delta'):.5f}, {v('omega'):.5f} on the\n")
    f.write("# one-C fit's configuration (its sigma and CoM offset).\n")
    f.writelines(body)
EOF

survey() {
  local variant="$1"
  shift
  echo "== closed-loop survey: $variant (seeds $SEEDS, $SURVEY_DURATION s)" >&2
  # A survey that fails (a fitted configuration that does not validate does not load)
  # is said, and the script goes on.
  if "$sim" survey --robot "$ROBOT" --commands "$COMMANDS" --seeds "$SEEDS" \
    --duration "$SURVEY_DURATION" --quiet --json "$OUT/survey-$variant.json" "$@" \
    >"$OUT/survey-$variant.md"; then
    cat "$OUT/survey-$variant.md"
  else
    echo "(no survey: it failed — a fitted configuration that does not validate does not load; see above)" \
      | tee "$OUT/survey-$variant.md"
  fi
}
if [ "${SURVEYS:-1}" = 0 ]; then
  echo "wrote $OUT (no surveys: SURVEYS=0)" >&2
  exit 0
fi
survey shipped "${overrides[@]}"
survey one-c --overrides "$OUT/one-c.toml"
survey lateral --overrides "$OUT/lateral.toml"
survey gait --overrides "$OUT/gait.toml"
survey gait-kinematic --overrides "$OUT/gait-kinematic.toml"
echo "wrote $OUT" >&2
