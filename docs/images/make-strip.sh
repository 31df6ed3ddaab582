#!/bin/bash
# Makes docs/images/strip.png, the README's picture: the virtual speaker
# (top, the exact truth) and speechface's default model (bottom) at six
# moments of a held-out sentence, spoken by a voice the model never heard
# (en-us+f3; the default model was trained on en-us and en+f2).
#
# usage: docs/images/make-strip.sh [BUILD_DIR] [OUT.png]
#        (defaults: build, docs/images/strip.png; needs espeak-ng and gst-launch-1.0)
set -eu
B=${1:-build}
OUT=${2:-docs/images/strip.png}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
echo "The birch canoe slid on the smooth planks." > "$T/sentence.txt"
"$B/tools/speechface-corpus" -o "$T/truth" --voice en-us+f3 --sentences "$T/sentence.txt" --png-frames >/dev/null
"$B/tools/speechface-render" --model "$B/models/default.sfm" --audio "$T/truth/audio.wav" --frames "$T/synth" \
  --quiet >/dev/null
n=$(ls "$T/truth/frames" | wc -l)
m=$(ls "$T/synth" | wc -l)
[ "$m" -lt "$n" ] && n=$m
# Six frames spread over the speech, leaving out the pauses at either end.
frames=()
for k in 0 1 2 3 4 5; do frames+=("$(printf '%06d' $((n * (2 + k) / 9)))"); done
W=320 H=320
pipe="compositor name=c background=black"
inputs=""
i=0
for row in truth synth; do
  dir=$T/truth/frames
  [ "$row" = synth ] && dir=$T/synth
  for k in 0 1 2 3 4 5; do
    x=$((k * W)) y=0
    [ "$row" = synth ] && y=$H
    pipe="$pipe sink_$i::xpos=$x sink_$i::ypos=$y"
    inputs="$inputs filesrc location=$dir/${frames[$k]}.png ! pngdec ! videoconvert ! videoscale"
    inputs="$inputs ! video/x-raw,format=AYUV,width=$W,height=$H ! imagefreeze num-buffers=1 ! c.sink_$i"
    i=$((i + 1))
  done
done
# shellcheck disable=SC2086
timeout 60 gst-launch-1.0 -q $pipe ! video/x-raw,width=$((6 * W)),height=$((2 * H)) ! videoconvert \
  ! pngenc ! filesink location="$OUT" $inputs
echo "wrote $OUT (frames ${frames[*]} of $n)"
