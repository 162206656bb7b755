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
# its own config.toml. The open loop walks the same gait on the same values (the fit,
# which holds the CPG layers it was logged on): it takes only its step time from the
# pendulum (A = V̌, T = Ť).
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
# Per robot that ships a fitted stack: the gait layers on its config.toml (the fit logs
# that gait; the fitted file holds them), the fitted variant of scripts/fit-robot.sh
# both loops walk on, footstep control's layers on top for the closed loop, and the
# demo's pushes.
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
      capture-step-sim/tuned/nimbro-op2-class-measured-landing.toml)
    # About three quarters of this stack's capture-step sweep thresholds (2.75, 8.75,
    # 4.25, 3.5 N·s; `sweep --phases 20 --seed 1`), rounded down to 0.5 N·s.
    DEFAULT_PUSHES="front:2 back:6.5 left:3 right:2.5"
    DEFAULT_PUSH_RANGE="0,10" ;;
  kid-size)
    VARIANT=one-c
    FOOTSTEP=(capture-step-sim/tuned/kid-size-one-c-footstep.toml)
    # About three quarters of its capture-step sweep thresholds (1.0, 0.75, 0.75, 1.0).
    DEFAULT_PUSHES="front:0.75 back:0.5 left:0.5 right:0.75"
    DEFAULT_PUSH_RANGE="0,3" ;;
  *) VARIANT= ; DEFAULT_PUSHES= ; DEFAULT_PUSH_RANGE= ;;
esac
# The pushes of the demo: DIRECTION:IMPULSE (N·s) ..., each while walking in place, at
# gait phase 0 after 5 s of walking, seed $SEED; none for a robot without defaults.
# PUSH_STATS random pushes (0: none) over PUSH_STATS_RANGE (N·s) draw the stability maps.
PUSHES="${PUSHES-$DEFAULT_PUSHES}"
PUSH_STATS="${PUSH_STATS:-16}"
PUSH_STATS_RANGE="${PUSH_STATS_RANGE:-$DEFAULT_PUSH_RANGE}"
gait=()
FIT_NAME="$NAME"
for file in "${GAIT_LAYERS[@]}"; do
  gait+=(--overrides "$file")
  FIT_NAME="$FIT_NAME-$(basename "$file" .toml)"
done
GAIT="the robot's own config.toml"
[ ${#GAIT_LAYERS[@]} -gt 0 ] && GAIT="$GAIT + ${GAIT_LAYERS[*]}"
closed=("${gait[@]}")
# The open loop walks the same gait with the same pendulum: it takes its step time Ť
# from the pendulum (Eq. 23), A = V̌; footstep control's own layers do not act on it.
open=("${gait[@]}")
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
  open=(--overrides "out/fit/$FIT_NAME/$VARIANT.toml")
  GAIT="fitted: out/fit/$FIT_NAME/$VARIANT.toml"
  PARAMETERS="fitted: out/fit/$FIT_NAME/$VARIANT.toml"
  for file in "${FOOTSTEP[@]}"; do
    closed+=(--overrides "$file")
    PARAMETERS="$PARAMETERS + $file"
  done
fi
echo "== closed loop on $PARAMETERS" >&2
echo "== mixed sequence: $SCHEDULE (seed $SEED, $DURATION s)" >&2
# In the background: one thread (rendering most of it) beside the surveys' two.
sim walk --robot "$ROBOT" "${closed[@]}" --schedule "$SCHEDULE" --duration "$DURATION" \
  --seed "$SEED" --json "$OUT/mixed.json" --csv "$OUT/mixed.csv" --plot "$OUT/plots" \
  "${video[@]}" >/dev/null 2>"$OUT/mixed.log" &
mixed_pid=$!
echo "== survey: seeds $SEEDS x $COMMANDS, $SURVEY_DURATION s, closed loop" >&2
sim survey --robot "$ROBOT" "${closed[@]}" --commands "$COMMANDS" --seeds "$SEEDS" \
  --duration "$SURVEY_DURATION" --json "$OUT/survey-closed.json" > "$OUT/summary-closed.md"
echo "== survey: the same, open loop" >&2
sim survey --robot "$ROBOT" "${open[@]}" --commands "$COMMANDS" --seeds "$SEEDS" \
  --duration "$SURVEY_DURATION" --open-loop --json "$OUT/survey-open.json" > "$OUT/summary-open.md"
if ! wait "$mixed_pid"; then
  cat "$OUT/mixed.log" >&2
  exit 1
fi
cat "$OUT/mixed.log" >&2
rm -f "$OUT/mixed.log"
PUSH_TABLE=""
if [ -n "$PUSHES" ]; then
  echo "== pushes while walking in place (capture steps, with the open loop on the same push): $PUSHES" >&2
  rm -rf "$OUT/pushes"
  mkdir -p "$OUT/pushes"
  push_video=()
  pids=()
  # All at once: the four rendering runs share the two cores.
  for spec in $PUSHES; do
    dir="${spec%%:*}"
    impulse="${spec#*:}"
    [ ${#video[@]} -gt 0 ] && push_video=(--video "$OUT/pushes/$dir.mp4" --video-from 5)
    sim push --robot "$ROBOT" "${closed[@]}" --direction "$dir" --impulse "$impulse" \
      --phase 0 --after 5 --observe 3 --seed "$SEED" --json "$OUT/pushes/$dir.json" \
      --plot "$OUT/pushes/$dir-plots" "${push_video[@]}" >/dev/null 2>"$OUT/pushes/$dir.log" &
    pids+=($!)
    sim push --robot "$ROBOT" "${open[@]}" --open-loop --direction "$dir" --impulse "$impulse" \
      --phase 0 --after 5 --observe 3 --seed "$SEED" --json "$OUT/pushes/$dir-open-loop.json" \
      >/dev/null 2>"$OUT/pushes/$dir-open-loop.log" &
    pids+=($!)
  done
  for pid in "${pids[@]}"; do wait "$pid" || { cat "$OUT/pushes/"*.log >&2; exit 1; }; done
  rm -f "$OUT/pushes/"*.log
  if [ "$PUSH_STATS" -gt 0 ]; then
    range=()
    [ -n "$PUSH_STATS_RANGE" ] && range=(--impulse-range "$PUSH_STATS_RANGE")
    echo "== $PUSH_STATS random pushes, open loop and capture steps (stability maps)" >&2
    sim push-stats --robot "$ROBOT" "${closed[@]}" --pushes "$PUSH_STATS" "${range[@]}" \
      --seed 1 --quiet --json "$OUT/pushes/push-stats.json" --plot "$OUT/pushes" \
      > "$OUT/pushes/push-stats.txt" 2>&1
  fi
  # One row per push, and the captioned clips one after the other.
  PUSH_TABLE="$(python3 - "$OUT/pushes" "$PUSHES" <<'PY'
import json, sys
out, pushes = sys.argv[1], sys.argv[2].split()
def outcome(d):
    if d["fell"]:
        return "fell %.2f s after the push" % d["fall_after_s"] if d["fall_after_s"] is not None else "fell"
    if d["recovered_after_s"] is not None:
        return "recovered after %.2f s" % d["recovered_after_s"]
    return "survived, not recovered within 3 s"
print("| pushed towards | impulse (N·s) | at (s), phase, support | capture steps | open loop |")
print("|---|---|---|---|---|")
for spec in pushes:
    name = spec.split(":")[0]
    c = json.load(open(f"{out}/{name}.json"))
    o = json.load(open(f"{out}/{name}-open-loop.json"))
    a = c["applied"]
    where = "%.2f, %.2f, %s" % (a["time_s"], a["phase"], "right" if a["support"] > 0 else "left") if a else "not applied"
    print(f"| {name} | {c['push']['impulse']:g} | {where} | {outcome(c)} | {outcome(o)} |")
PY
)"
  if [ ${#video[@]} -gt 0 ]; then
    inputs=()
    filters=""
    k=0
    font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
    for spec in $PUSHES; do
      dir="${spec%%:*}"
      caption="$(python3 -c "import json,sys; d=json.load(open(sys.argv[1])); r=d['recovered_after_s']; print('capture steps, $dir ' + sys.argv[2] + ' N·s - ' + ('fell' if d['fell'] else ('recovered after %.2f s' % r if r is not None else 'survived')))" "$OUT/pushes/$dir.json" "${spec#*:}")"
      inputs+=(-i "$OUT/pushes/$dir.mp4")
      if [ -f "$font" ]; then
        filters="$filters[$k:v]drawtext=fontfile=$font:text='$caption':x=10:y=10:fontsize=16:fontcolor=white:box=1:boxcolor=black@0.5[v$k];"
      else
        filters="$filters[$k:v]null[v$k];"
      fi
      k=$((k + 1))
    done
    for ((i = 0; i < k; i++)); do filters="$filters[v$i]"; done
    ffmpeg -loglevel error -y "${inputs[@]}" -filter_complex "${filters}concat=n=$k:v=1:a=0[v]" \
      -map "[v]" -pix_fmt yuv420p "$OUT/pushes.mp4"
  fi
fi
{
  echo "# Sim demo ($(date -u +%Y-%m-%dT%H:%MZ))"
  echo
  echo "Mixed sequence \`$SCHEDULE\`, seed $SEED: \`$OUT/mixed.json\`, plots in \`$OUT/plots/\`."
  echo
  echo "Closed loop (the mixed sequence and the first table) on $PARAMETERS."
  echo "Open loop (the second table) on the same gait and pendulum (its step time): $GAIT."
  echo
  echo "## Closed loop"
  echo
  cat "$OUT/summary-closed.md"
  echo
  echo "## Open loop"
  echo
  cat "$OUT/summary-open.md"
  if [ -n "$PUSH_TABLE" ]; then
    echo
    echo "## Pushes"
    echo
    echo "Walking in place, a 0.1 s pulse at the trunk's centre of mass at gait phase 0 after 5 s"
    echo "of walking, seed $SEED; capture steps on the closed-loop parameters above, the open loop"
    echo "on the same gait. Fig. 14-style traces in \`$OUT/pushes/<direction>-plots/push_traces.svg\`$([ ${#video[@]} -gt 0 ] && echo ", the four clips in \`$OUT/pushes.mp4\`")."
    echo
    echo "$PUSH_TABLE"
    if [ -f "$OUT/pushes/push-stats.txt" ]; then
      echo
      echo "$PUSH_STATS random pushes (\`push-stats --seed 1\`; stability maps in \`$OUT/pushes/stability_map.svg\`):"
      echo
      grep -E "falls in" "$OUT/pushes/push-stats.txt" | sed 's/^/- /'
    fi
  fi
} > "$OUT/summary.md"
rm -f "$OUT/summary-closed.md" "$OUT/summary-open.md"
cat "$OUT/summary.md"
echo
echo "wrote $OUT/: summary.md, mixed.json, mixed.csv, plots/*.svg, survey-*.json$([ ${#video[@]} -gt 0 ] && echo ', mixed.mp4')$([ -n "$PUSHES" ] && echo ', pushes/ (JSON, traces, stability maps)')$([ -n "$PUSHES" ] && [ ${#video[@]} -gt 0 ] && echo ', pushes.mp4')"
python3 - "$OUT" "$(( $(date +%s) - start ))" "$PUSHES" <<'PY'
import json, os, sys
out, seconds, pushes = sys.argv[1], int(sys.argv[2]), sys.argv[3].split()
def push(name):
    c = json.load(open(f"{out}/pushes/{name}.json"))
    o = json.load(open(f"{out}/pushes/{name}-open-loop.json"))
    brief = lambda d: {"fell": d["fell"], "recovered_after_s": None if d["recovered_after_s"] is None else round(d["recovered_after_s"], 2)}
    return {"impulse_ns": c["push"]["impulse"], "capture_steps": brief(c), "open_loop": brief(o)}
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
    "pushes": {p.split(":")[0]: push(p.split(":")[0]) for p in pushes},
    "wall_s_after_build": seconds,
}, separators=(",", ":")))
PY
