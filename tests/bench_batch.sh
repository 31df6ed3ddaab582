#!/bin/bash
# Benchmark of speechface-batch (docs/batch.md): jobs/hour and audio-hours/hour
# with 1 and 2 workers on the same manifest in one run, and where a job's time
# goes (decoding the speech, synthesis, encoding the MP4). Prints figures;
# asserts nothing (the machines are shared: compare the ratios, quote medians).
# Arguments: BUILD_DIR [JOBS (default 8)] [REPEATS (default 3)].
set -eu
B=$(cd "$1" && pwd)
N=${2:-8}
REPEATS=${3:-3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
export SPEECHFACE_MODEL=$B/models/default.sfm
SB=$B/tools/speechface-batch
R=$B/tools/speechface-render
LIBRI=/usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0870.wav
# 28 s of speech a job: 4 x the 7.1 s LibriVox reading.
concat="concat name=c ! audioconvert ! wavenc ! filesink location=$T/speech.wav"
for _ in 1 2 3 4; do concat+=" filesrc location=$LIBRI ! wavparse ! c."; done
gst-launch-1.0 -q $concat >/dev/null
: > "$T/jobs.jsonl"
for i in $(seq 1 "$N"); do echo "{\"audio\": \"speech.wav\", \"output\": \"out/$i.mp4\", \"options\": {\"blink-seed\": $i}}" >> "$T/jobs.jsonl"; done
audio_s=$(stat -c %s "$T/speech.wav" | awk '{printf "%.2f", ($1 - 44) / 2 / 16000}')  # 16-bit mono 16 kHz
now() { date +%s.%N; }
median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
echo "speechface-batch benchmark: $N jobs of $audio_s s of speech each, model $(basename "$SPEECHFACE_MODEL"), $(nproc) cores, $REPEATS repeats"
declare -A runs cores
TIMEFORMAT='%R %U %S'
for r in $(seq 1 "$REPEATS"); do
  for w in 1 2; do  # interleaved, so that a slow spell of the machine hits both
    rm -rf "$T/out"
    t=$( { time "$SB" run "$T/jobs.jsonl" --workers "$w" --quiet --summary "$T/summary.json" >/dev/null; } 2>&1 )
    runs[$w]+="$(awk '{print $1}' <<<"$t") "
    cores[$w]+="$(awk '{print ($2 + $3) / $1}' <<<"$t") "  # CPU seconds (all processes) over wall seconds
  done
done
for w in 1 2; do
  m=$(tr ' ' '\n' <<<"${runs[$w]}" | grep . | median)
  c=$(tr ' ' '\n' <<<"${cores[$w]}" | grep . | median)
  awk -v m="$m" -v n="$N" -v a="$audio_s" -v w="$w" -v c="$c" 'BEGIN {
    printf "workers %d: %.1f s median; %.0f jobs/hour, %.1f audio-hours/hour (%.1fx real time); %.2f cores busy, %.2f CPU-s a job\n",
      w, m, n * 3600 / m, n * a / m, n * a / m, c, c * m / n }'
done
m1=$(tr ' ' '\n' <<<"${runs[1]}" | grep . | median)
m2=$(tr ' ' '\n' <<<"${runs[2]}" | grep . | median)
awk -v a="$m1" -v b="$m2" 'BEGIN {printf "speed-up with 2 workers: %.2fx (target >= 1.8x)\n", a / b}'

# Where one job's time goes, by what each stage adds (medians of REPEATS):
# decoding alone; + synthesis and drawing (speechface-render --landmarks
# draws every frame too, without encoding); + encoding and muxing (-o).
dec=(); syn=(); full=(); start=()
for r in $(seq 1 "$REPEATS"); do
  t0=$(now); gst-launch-1.0 -q filesrc location="$T/speech.wav" ! decodebin ! audioconvert ! audioresample \
    ! audio/x-raw,rate=16000,channels=1,format=F32LE ! fakesink >/dev/null; t1=$(now)
  dec+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')")
  t0=$(now); "$R" --quiet --audio "$T/speech.wav" --landmarks "$T/l.csv"; t1=$(now)
  syn+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')")
  t0=$(now); "$R" --quiet --audio "$T/speech.wav" -o "$T/one.mp4"; t1=$(now)
  full+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')")
  t0=$(now); "$R" --quiet --audio "$LIBRI" --landmarks "$T/l.csv" 2>/dev/null; t1=$(now)
  start+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}')")
done
md=$(printf '%s\n' "${dec[@]}" | median); ms=$(printf '%s\n' "${syn[@]}" | median); mf=$(printf '%s\n' "${full[@]}" | median)
mst=$(printf '%s\n' "${start[@]}" | median)
awk -v d="$md" -v s="$ms" -v f="$mf" -v st="$mst" -v a="$audio_s" 'BEGIN {
  fixed = (st * a / 7.1 - s) / (a / 7.1 - 1)   # the part of a job that does not grow with its length
  printf "one job of %.1f s, one worker: %.2f s in all (%.1fx real time)\n", a, f, a / f
  printf "  decode (gst-launch, process start included) %.2f s  %4.1f%%\n", d, 100 * d / f
  printf "  synthesis and drawing (render --landmarks, less decode) %.2f s  %4.1f%%\n", s - d, 100 * (s - d) / f
  printf "  encode and mux (H.264 + AAC, -o, less --landmarks) %.2f s  %4.1f%%\n", f - s, 100 * (f - s) / f
  printf "  fixed cost of a job (process start, model load), from a 7.1 s job against this one: %.2f s\n", fixed
}'
