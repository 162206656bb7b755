#!/usr/bin/env bash
# The sim main job (issue 8, item 9): the MuJoCo robot starts, walks forward, sideways,
# turns and stops (one command schedule), then a survey of the issue's command set,
# closed loop and open loop. Everything lands in out/sim/:
#   mixed.json      the mixed sequence's summary with per-segment achieved velocities
#   mixed.csv       its per-tick log (telemetry + ground truth)
#   plots/          top_view.svg, time_traces.svg, com_lateral.svg (Fig. 5-style)
#   mixed.mp4       a video of it (only with ffmpeg on PATH; SIM_VIDEO=0 skips it)
#   survey-closed.json, survey-open.json, summary.md   every run and the summary tables
#   (via scripts/fit-robot.sh, into out/fit/<robot>[-<gait layer>...]/ next to out/sim/)
#                   the open-loop logs and the fitted pendulum the closed-loop runs walk on
# Prints where, and as its last line a one-line JSON summary.
# The paper's calibration step comes first (issue 9): the robot's open-loop gait is
# logged and the pendulum fitted (scripts/fit-robot.sh, no surveys), and every
# closed-loop run walks on the fitted values with footstep control's own parameters
# tuned on them (a capture-step-sim/tuned/<robot>-*-footstep.toml, which sets none of
# the fitted keys) — for the two robots that ship such a layer; any other robot walks on
# its own config.toml. The open loop walks the same gait (the robot's config.toml and,
# for the NimbRo-class robot, the CPG layers its fit was logged on); it does not use the
# pendulum.
# Environment: ROBOT (folder), SEED (of the mixed sequence, default 3), SEEDS (of the
# survey, default 1..4), SURVEY_DURATION (s, default 60), SIM_VIDEO (1/0), FITTED (1, or
# 0: the closed loop on the robot's own, hand-set config).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

ROBOT="${ROBOT:-capture-step-sim/robots/nimbro-op2-class}"
SEED="${SEED:-3}"
SEEDS="${SEEDS:-1..4}"
SURVEY_DURATION="${SURVEY_DURATION:-60}"
OUT=out/sim
# Start (stand 1 s, step in place), forward, sideways, turn, stop; 4 s standing after.
SCHEDULE="1:0,0,0;5:0.3,0,0;12:0,0.3,0;19:0,0,0.3;26:stop"
DURATION=30
COMMANDS="0,0,0;0.5,0,0;-0.5,0,0;0,0.5,0;0,-0.5,0;0,0,0.5;0,0,-0.5"

features=()
video=()
if [ "${SIM_VIDEO:-1}" = 1 ] && command -v ffmpeg >/dev/null 2>&1; then
  features=(--features video)
  video=(--video "$OUT/mixed.mp4")
fi
mkdir -p "$OUT"
cargo build --release -p capture-step-sim "${features[@]}"
sim() { cargo run --release -q -p capture-step-sim "${features[@]}" -- "$@"; }

start=$(date +%s)
NAME="$(basename "$ROBOT")"
# Per robot that ships a fitted stack: the gait layers its open loop walks on (the fit
# logs that gait, and the open-loop survey below walks it too), the fitted variant of
# scripts/fit-robot.sh the closed loop walks on, and footstep control's layer on top.
GAIT_LAYERS=()
case "$NAME" in
  nimbro-op2-class)
    # The omnidirectional stack (capture-step-sim/README.md, "An omnidirectional stack
    # without the forward falls"): the lift CPG with the damped ankle feedback, its fit
    # with the kinematic divisors of Eqs. (32)-(33), the deadbeat step and the sagittal
    # ZMP bounds +-0.045 m (omni-footstep), and the measured landing weighted 0.25.
    GAIT_LAYERS=(capture-step-sim/tuned/nimbro-op2-class-open-loop-lift.toml
      capture-step-sim/tuned/nimbro-op2-class-ankle-damped.toml)
    VARIANT=gait-kinematic
    FOOTSTEP=(capture-step-sim/tuned/nimbro-op2-class-omni-footstep.toml
      capture-step-sim/tuned/nimbro-op2-class-measured-landing.toml) ;;
  kid-size)
    VARIANT=one-c
    FOOTSTEP=(capture-step-sim/tuned/kid-size-one-c-footstep.toml) ;;
  *) VARIANT= ;;
esac
gait=()
FIT_NAME="$NAME"
for file in "${GAIT_LAYERS[@]}"; do
  gait+=(--overrides "$file")
  FIT_NAME="$FIT_NAME-$(basename "$file" .toml)"
done
GAIT="the robot's own config.toml"
[ ${#GAIT_LAYERS[@]} -gt 0 ] && GAIT="$GAIT + ${GAIT_LAYERS[*]}"
closed=("${gait[@]}")
PARAMETERS="the robot's own config.toml (hand-set)${GAIT_LAYERS:+ + ${GAIT_LAYERS[*]}}"
if [ "${FITTED:-1}" = 1 ] && [ -n "$VARIANT" ]; then
  echo "== the paper's calibration step: open-loop logs and the fit (out/fit/$FIT_NAME/)" >&2
  # Its output (including the variants that do not validate on this robot) goes to
  # out/fit/<robot>/fit.log; shown only if the script fails.
  mkdir -p "out/fit/$FIT_NAME"
  if ! ROBOT="$ROBOT" OVERRIDES="${GAIT_LAYERS[*]}" SURVEYS=0 SIM=target/release/capture-step-sim \
    bash scripts/fit-robot.sh > "out/fit/$FIT_NAME/fit.log" 2>&1; then
    cat "out/fit/$FIT_NAME/fit.log" >&2
    exit 1
  fi
  # The fitted file holds the whole configuration, the gait layers included.
  closed=(--overrides "out/fit/$FIT_NAME/$VARIANT.toml")
  PARAMETERS="fitted: out/fit/$FIT_NAME/$VARIANT.toml"
  for file in "${FOOTSTEP[@]}"; do
    closed+=(--overrides "$file")
    PARAMETERS="$PARAMETERS + $file"
  done
fi
echo "== closed loop on $PARAMETERS" >&2
echo "== mixed sequence: $SCHEDULE (seed $SEED, $DURATION s)" >&2
sim walk --robot "$ROBOT" "${closed[@]}" --schedule "$SCHEDULE" --duration "$DURATION" \
  --seed "$SEED" --json "$OUT/mixed.json" --csv "$OUT/mixed.csv" --plot "$OUT/plots" \
  "${video[@]}" >/dev/null
echo "== survey: seeds $SEEDS x $COMMANDS, $SURVEY_DURATION s, closed loop" >&2
sim survey --robot "$ROBOT" "${closed[@]}" --commands "$COMMANDS" --seeds "$SEEDS" \
  --duration "$SURVEY_DURATION" --json "$OUT/survey-closed.json" > "$OUT/summary-closed.md"
echo "== survey: the same, open loop" >&2
sim survey --robot "$ROBOT" "${gait[@]}" --commands "$COMMANDS" --seeds "$SEEDS" \
  --duration "$SURVEY_DURATION" --open-loop --json "$OUT/survey-open.json" > "$OUT/summary-open.md"
{
  echo "# Sim demo ($(date -u +%Y-%m-%dT%H:%MZ))"
  echo
  echo "Mixed sequence \`$SCHEDULE\`, seed $SEED: \`$OUT/mixed.json\`, plots in \`$OUT/plots/\`."
  echo
  echo "Closed loop (the mixed sequence and the first table) on $PARAMETERS."
  echo "Open loop (the second table) on the same gait: $GAIT."
  echo
  echo "## Closed loop"
  echo
  cat "$OUT/summary-closed.md"
  echo
  echo "## Open loop"
  echo
  cat "$OUT/summary-open.md"
} > "$OUT/summary.md"
rm -f "$OUT/summary-closed.md" "$OUT/summary-open.md"
cat "$OUT/summary.md"
echo
echo "wrote $OUT/: summary.md, mixed.json, mixed.csv, plots/*.svg, survey-*.json$([ ${#video[@]} -gt 0 ] && echo ', mixed.mp4')"
python3 - "$OUT" "$(( $(date +%s) - start ))" <<'PY'
import json, sys
out, seconds = sys.argv[1], int(sys.argv[2])
mixed = json.load(open(f"{out}/mixed.json"))
def survey(name):
    s = json.load(open(f"{out}/survey-{name}.json"))
    return {" ".join(f"{c:g}" for c in r["command"]): f'{r["survived"]}/{r["runs"]}' for r in s["summary"]}
print(json.dumps({
    "out": out,
    "mixed": {
        "fell_at_s": mixed["fell_at_s"],
        "segments": [
            {"command": "stop" if s["stop"] else s["command"],
             "reached": s["reached"], "fell": s["fell"],
             "achieved": [round(s["vx"], 3), round(s["vy"], 3), round(s["vyaw"], 3)]}
            for s in mixed.get("segments", [])
        ],
        "footstep_error_m": round(mixed["footstep_error"]["mean_m"], 3),
    },
    "closed_loop_parameters": mixed["parameters"],
    "survived_closed": survey("closed"),
    "survived_open": survey("open"),
    "wall_s_after_build": seconds,
}, separators=(",", ":")))
PY
