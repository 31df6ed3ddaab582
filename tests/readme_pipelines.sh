#!/bin/bash
# Runs the README's gst-launch-1.0 pipelines (the blocks after
# <!-- pipeline: NAME -->) as a user would, in a scratch directory with the
# files they name: speech.wav (a LibriVox reading), speaker.mp4 (footage of
# the speaker: the offline pipeline's output, the default model's face),
# new-speech.wav (another reading) and speaker.sfm (the default model). The live pipeline runs for 4 s once PLAYING and is stopped with
# Ctrl-C (SIGINT, -e turns it into EOS); with no display, autovideosink becomes fakesink.
# They run as the README tells a user to: in the shell that
# `meson devenv -C build -w "$PWD"` opens in the folder with the files (its
# environment, from `meson devenv --dump`, and nothing else: no plugin path of
# the test's own).
# Usage: readme_pipelines.sh README.md MODEL BUILD_DIR
set -euo pipefail
readme=$(realpath "$1"); model=$(realpath "$2"); build=$(realpath "$3")
grep -q 'meson devenv -C build -w "$PWD"' "$readme" || { echo "FAIL: the README no longer says meson devenv -C build -w \"\$PWD\""; exit 1; }
dir=$(mktemp -d); trap 'rm -rf "$dir"' EXIT; cd "$dir"
unset GST_PLUGIN_PATH SPEECHFACE_MODEL LD_LIBRARY_PATH  # the plugin finds its tree's default model
set +u; eval "$(meson devenv -C "$build" -w "$dir" --dump)"; set -u
cp /usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0880.wav speech.wav
cp /usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0920.wav new-speech.wav
cp "$model" speaker.sfm
block() {  # the pipeline after <!-- pipeline: $1 -->, continuation lines joined
  awk -v n="$1" '$0 ~ "<!-- pipeline: " n " -->" {f=1; next} f && /^```sh/ {g=1; next} g && /^```/ {exit} g {print}' "$readme" |
    sed -e 's/\\$//' | tr '\n' ' '
}
pass=0; fail=0
check() { if "$@"; then pass=$((pass+1)); else fail=$((fail+1)); echo "FAIL: $*"; fi; }
for name in offline live pair resync; do
  cmd=$(block "$name")
  if [ -z "$cmd" ]; then echo "README has no pipeline '$name'"; fail=$((fail+1)); continue; fi
  [ -n "${DISPLAY:-}${WAYLAND_DISPLAY:-}" ] || cmd=${cmd//autovideosink/fakesink}
  echo "+ $cmd"
  if [ "$name" = live ] || [ "$name" = pair ]; then
    # Wait for the pipeline to be PLAYING (gst-launch says so) before the 4 s
    # start: on a loaded machine, or with a fresh registry of many plugins,
    # gst_init alone can take seconds, and a SIGINT before gst-launch has its
    # handler kills it (exit 130) instead of becoming EOS.
    bash -c "exec $cmd" > "$name.log" 2>&1 &
    pid=$!
    for _ in $(seq 600); do
      grep -q "Setting pipeline to PLAYING" "$name.log" && break
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.1
    done
    check grep -q "Setting pipeline to PLAYING" "$name.log"
    start=$(date +%s.%N)
    sleep 4
    kill -INT "$pid" 2>/dev/null
    # -e: the SIGINT becomes EOS, and gst-launch exits 0 once it has drained
    for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -0 "$pid" 2>/dev/null && { echo "FAIL: gst-launch still running 30 s after SIGINT"; kill -KILL "$pid"; }
    set +e; wait "$pid"; rc=$?; set -e
    end=$(date +%s.%N)
    check [ "$rc" = 0 ]
    # it ran for the 4 s until stopped (a live source does not end by itself)
    check awk -v a="$start" -v b="$end" 'BEGIN { exit !(b - a >= 3.5) }'
    check grep -q "EOS" "$name.log"
  else
    # Bounded (each takes a few seconds): a hang fails this pipeline by name.
    set +e; timeout 120 bash -c "$cmd" > "$name.log" 2>&1; rc=$?; set -e
    [ "$rc" = 124 ] && echo "FAIL: the $name pipeline was still running after 120 s"
    check [ "$rc" = 0 ]
  fi
  if grep -q "ERROR" "$name.log"; then cat "$name.log"; fail=$((fail+1)); fi
  [ "$name" = offline ] && { check [ -s face.mp4 ]; cp face.mp4 speaker.mp4; }
  if [ "$name" = resync ]; then
    check [ -s resynced.mp4 ]
    # frame for frame: the re-synced video has the footage's frames
    frames() {  # video frames in an MP4: buffers out of the demuxer's video pad
      gst-launch-1.0 -v filesrc location="$1" ! qtdemux name=d d.video_0 ! fakesink sync=false silent=false 2>&1 |
        grep -c "last-message = chain"
    }
    echo "frames: speaker.mp4 $(frames speaker.mp4), resynced.mp4 $(frames resynced.mp4)"
    check [ "$(frames speaker.mp4)" = "$(frames resynced.mp4)" ]
  fi
done
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
