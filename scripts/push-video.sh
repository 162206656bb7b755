#!/usr/bin/env bash
# One push, two walkers, side by side (issue 11, item 4): the kid-size robot stepping in
# place takes the same push once with capture steps (left) and once on the open-loop
# gait (right). Into out/push-video/: capture-steps.mp4, open-loop.mp4, their JSON and
# Fig. 14-style plots (push_traces.svg), and side-by-side.mp4.
#
# The default push is push 43 of `push-stats --robot capture-step-sim/robots/kid-size
# --pushes 200 --impulse-range 0,3 --seed 1` (its seed is 1 + 43; the kid config with its
# ankle feedback, 2026-12-24): one of the 6 of 200 that capture steps survived and the
# open loop did not (10 went the other way).
# The gait is chaotic: the push before (1.73 N·s at 254°, seed 4) rounded to two decimals
# fell both; this one rounded (106.62°, 2.29 N·s, phase 2.14) still separates them.
# Environment: ROBOT, DIRECTION (deg), IMPULSE (N·s), PHASE (rad), SEED.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if ! command -v ffmpeg >/dev/null 2>&1; then
  if [ "$(id -u)" -eq 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get update >/dev/null && DEBIAN_FRONTEND=noninteractive apt-get install -y ffmpeg >/dev/null
  else
    echo "push-video: ffmpeg not found (apt-get install ffmpeg)" >&2
    exit 1
  fi
fi
ROBOT="${ROBOT:-capture-step-sim/robots/kid-size}"
DIRECTION="${DIRECTION:-106.62427296832222}"
IMPULSE="${IMPULSE:-2.2894336608432964}"
PHASE="${PHASE:-2.1407443195834226}"
SEED="${SEED:-44}"
OUT=out/push-video
mkdir -p "$OUT"
cargo build --release -q -p capture-step-sim --features video
for mode in capture-steps open-loop; do
  flag=()
  [ "$mode" = open-loop ] && flag=(--open-loop)
  target/release/capture-step-sim push --robot "$ROBOT" --direction "$DIRECTION" \
    --impulse "$IMPULSE" --phase "$PHASE" --seed "$SEED" "${flag[@]}" \
    --video "$OUT/$mode.mp4" --video-from 4.5 --json "$OUT/$mode.json" --plot "$OUT/$mode-plots" >/dev/null &
done
wait
outcome() {
  python3 -c "import json,sys; d=json.load(open(sys.argv[1])); r=d['recovered_after_s']; print('fell at %.2f s' % d['fell_at_s'] if d['fell'] else ('recovered after %.2f s' % r if r is not None else 'survived'))" "$1"
}
left="capture steps, $(outcome "$OUT/capture-steps.json")"
right="open loop, $(outcome "$OUT/open-loop.json")"
font=/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf
label() {
  if [ -f "$font" ]; then
    echo "drawtext=fontfile=$font:text='$1':x=10:y=10:fontsize=18:fontcolor=white:box=1:boxcolor=black@0.5"
  else
    echo "null"
  fi
}
# The shorter video (the fall ends its run) holds its last frame.
ffmpeg -loglevel error -y -i "$OUT/capture-steps.mp4" -i "$OUT/open-loop.mp4" -filter_complex \
  "[0:v]tpad=stop_mode=clone:stop_duration=10,$(label "$left")[a];[1:v]tpad=stop_mode=clone:stop_duration=10,$(label "$right")[b];[a][b]hstack=inputs=2:shortest=0,trim=duration=11[v]" \
  -map "[v]" -pix_fmt yuv420p "$OUT/side-by-side.mp4"
echo "$left; $right" >&2
echo "wrote $OUT/side-by-side.mp4" >&2
