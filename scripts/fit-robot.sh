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
#   plots/                    Fig. 5-style plots of the one-C fit
#   survey-<variant>.json/.md the closed-loop survey of each variant and of the
#                             robot's own config.toml ("shipped")
# Environment: ROBOT (folder, default the kid-size robot; its config.toml is the fit's
# base), LOG_DURATION (s, default 30), SEEDS (survey, default 3..6), SURVEY_DURATION (s,
# default 60), COMMANDS (survey, default |V̌| = 0.2 in every direction).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh

ROBOT="${ROBOT:-capture-step-sim/robots/kid-size}"
NAME="$(basename "$ROBOT")"
LOG_DURATION="${LOG_DURATION:-30}"
SEEDS="${SEEDS:-3..6}"
SURVEY_DURATION="${SURVEY_DURATION:-60}"
COMMANDS="${COMMANDS:-0,0,0;0.2,0,0;-0.2,0,0;0,0.2,0;0,-0.2,0;0,0,0.2;0,0,-0.2}"
OUT="out/fit/$NAME"
mkdir -p "$OUT/logs"
cargo build --release -q -p capture-step-sim
sim=target/release/capture-step-sim

echo "== open-loop logs: $NAME, $LOG_DURATION s each" >&2
for spec in "0,0,0 in-place" "0.2,0,0 forward" "0,0.2,0 left" "0,-0.2,0 right"; do
  set -- $spec
  "$sim" walk --robot "$ROBOT" --command "$1" --duration "$LOG_DURATION" --seed 3 \
    --open-loop --csv "$OUT/logs/$2.csv" --json "$OUT/logs/$2.json" >/dev/null &
done
wait

echo "== fit (one C, the paper's)" >&2
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" --velocity-delay 0.02 \
  --omega-from-footstep --out "$OUT/one-c.toml" --json "$OUT/one-c.json" \
  --plot "$OUT/plots" | tee "$OUT/one-c.txt"
echo "== fit (one C per axis)" >&2
# May not validate (a sagittal C_x outside the controller's range): written anyway.
"$sim" fit "$OUT"/logs/*.csv --base "$ROBOT/config.toml" --velocity-delay 0.02 \
  --omega-from-footstep --per-axis-pendulum --out "$OUT/per-axis.toml" \
  --json "$OUT/per-axis.json" | tee "$OUT/per-axis.txt" || true

# The lateral variant: the per-axis fit's lateral parameters for both axes, the one-C
# fit's σ and CoM offset (a partial config on top of the robot's).
python3 - "$OUT" <<'EOF'
import json, sys
out = sys.argv[1]
per_axis = json.load(open(f"{out}/per-axis.json"))
one_c = json.load(open(f"{out}/one-c.json"))
v = lambda d, k: d[k]["value"]
with open(f"{out}/lateral.toml", "w") as f:
    f.write("# The per-axis fit's lateral C_y (both axes), alpha, delta, omega; the one-C\n")
    f.write("# fit's sigma (scripts/fit-robot.sh).\n[footstep]\n")
    f.write(f"pendulum_constant = {v(per_axis, 'C')}\n")
    f.write("sagittal_pendulum_constant = 0.0\n")
    f.write(f"lateral_apex_distance = {v(per_axis, 'alpha')}\n")
    f.write(f"min_lateral_exchange = {v(per_axis, 'delta')}\n")
    f.write(f"max_lateral_exchange = {v(per_axis, 'omega')}\n")
    f.write(f"sagittal_exchange = {v(one_c, 'sigma')}\n")
EOF

survey() {
  local variant="$1"
  shift
  echo "== closed-loop survey: $variant (seeds $SEEDS, $SURVEY_DURATION s)" >&2
  "$sim" survey --robot "$ROBOT" --commands "$COMMANDS" --seeds "$SEEDS" \
    --duration "$SURVEY_DURATION" --quiet --json "$OUT/survey-$variant.json" "$@" \
    >"$OUT/survey-$variant.md"
  cat "$OUT/survey-$variant.md"
}
survey shipped
survey one-c --overrides "$OUT/one-c.toml"
survey lateral --overrides "$OUT/lateral.toml"
echo "wrote $OUT" >&2
