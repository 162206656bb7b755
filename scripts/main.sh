#!/usr/bin/env bash
# The main job, from a fresh clone (as root on Debian): the MuJoCo robot starts, walks
# forward, sideways, turns and stops, then every command of issue 8 closed and open
# loop (scripts/sim-demo.sh, into out/sim/: summary, plots, video, logs), one push
# taken by capture steps and by the open loop side by side (scripts/push-video.sh, into
# out/push-video/), and the pendulum-world push experiment (scripts/pendulum.sh, into
# out/pendulum/). Prints where
# everything is, and as its last line the simulator's one-line JSON summary.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
# The video needs ffmpeg (MuJoCo renders offscreen through EGL; Mesa comes with it).
if ! command -v ffmpeg >/dev/null 2>&1 && command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
  echo "== installing ffmpeg for the video" >&2
  apt-get install -y --no-install-recommends ffmpeg libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null 2>&1 \
    || (apt-get update >/dev/null 2>&1 && apt-get install -y --no-install-recommends ffmpeg libegl1 libegl-mesa0 libgl1-mesa-dri >/dev/null 2>&1) \
    || echo "   (ffmpeg could not be installed: no video)" >&2
fi
echo "== pendulum world: push experiment (out/pendulum/)" >&2
mkdir -p out/pendulum
# What scripts/pendulum.sh runs, built first, then run beside the push video (one
# thread each; the video's open-loop run ends early and leaves a core idle).
cargo build --release -q --example lipm_push_recovery
target/release/examples/lipm_push_recovery > out/pendulum/summary.txt 2> out/pendulum/stderr.txt &
pendulum_pid=$!
if command -v ffmpeg >/dev/null 2>&1; then
  echo "== MuJoCo kid-size robot: one push, capture steps vs open loop (out/push-video/)" >&2
  bash scripts/push-video.sh >&2
else
  echo "== (no ffmpeg: the push video is skipped)" >&2
fi
if ! wait "$pendulum_pid"; then
  cat out/pendulum/stderr.txt >&2
  exit 1
fi
cat out/pendulum/stderr.txt >&2
rm -f out/pendulum/stderr.txt
tail -n 1 out/pendulum/summary.txt >&2
echo "== MuJoCo robot (out/sim/)" >&2
bash scripts/sim-demo.sh
