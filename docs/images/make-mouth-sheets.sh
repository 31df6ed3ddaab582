#!/bin/bash
# Contact sheets of a lip re-sync on a real person's footage: the real mouth
# (top row) above the re-synced one with the paper's texture PCA and the
# speaker's own motion (second), with the mouth's texture from the person's
# own frames and the speaker's own motion (third), and with today's defaults:
# the frames, and the shared stage's motion for a voice not the speaker's
# (bottom), at eight frames of the held-out part.
#
# It trains a model on the first two thirds of FOOTAGE (speechface-train's
# defaults), then re-syncs the last third twice: with its own held-out speech
# (OUT_DIR/own.png) and, given FOREIGN, with another person's voice
# (OUT_DIR/foreign.png). The crop is the mouth's box in the first held-out
# frame, found by the tracker (speechface-resync --landmarks).
#
# usage: docs/images/make-mouth-sheets.sh BUILD_DIR FOOTAGE [FOREIGN_SPEECH] [OUT_DIR]
#        (needs ffmpeg and ffprobe: apt-get install ffmpeg). The figures of
#        docs/quality.md ("The mouth from the speaker's own frames") came from
#        the development set's anchor; its pictures are not in the repository,
#        since that footage may not be copied into it.
set -eu
B=$1
IN=$2
FOREIGN=${3:-}
OUT=${4:-.}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
mkdir -p "$OUT"
frames=$(ffprobe -v error -select_streams v:0 -count_frames -show_entries stream=nb_read_frames -of csv=p=0 "$IN")
fps=$(ffprobe -v error -select_streams v:0 -show_entries stream=r_frame_rate -of csv=p=0 "$IN")
train=$((frames * 2 / 3))
t0=$(python3 -c "from fractions import Fraction as F; print(float($train / F('$fps')))")
ffmpeg -v error -y -i "$IN" -frames:v "$train" -t "$t0" -c:v libx264 -crf 12 -c:a aac -b:a 192k "$T/train.mp4"
ffmpeg -v error -y -ss "$t0" -i "$IN" -c:v libx264 -crf 12 -c:a aac -b:a 192k "$T/test.mp4"
"$B/tools/speechface-train" --video "$T/train.mp4" -o "$T/model.sfm" --quiet
speech=("$T/test.mp4")
names=(own)
if [ -n "$FOREIGN" ]; then speech+=("$FOREIGN"); names+=(foreign); fi
for i in "${!speech[@]}"; do
  variants=("--texture pca --shared-motion 0" "--texture frames --shared-motion 0" "")
  for k in 0 1 2; do
    # shellcheck disable=SC2086  # the variants are lists of options
    "$B/tools/speechface-resync" --video "$T/test.mp4" --audio "${speech[$i]}" --model "$T/model.sfm" \
      ${variants[$k]} -o "$T/${names[$i]}-$k.mp4" --landmarks "$T/lm.csv" --quiet
  done
  # The mouth's box (points 48-67) in the first frame, grown by half its width.
  crop=$(awk -F, 'NR == 2 { x0 = 1e9; y0 = 1e9; x1 = -1e9; y1 = -1e9;
      for (p = 48; p < 68; ++p) { x = $(3 + 2 * p); y = $(4 + 2 * p);
        if (x < x0) x0 = x; if (x > x1) x1 = x; if (y < y0) y0 = y; if (y > y1) y1 = y }
      m = 0.5 * (x1 - x0); w = int(x1 - x0 + 2 * m); h = int(y1 - y0 + 2 * m);
      printf "%d:%d:%d:%d", w, h, int(x0 - m), int(y0 - m) }' "$T/lm.csv")
  n=$((frames - train))
  sel=""
  for k in 1 2 3 4 5 6 7 8; do sel="$sel+eq(n\\,$((n * k / 9)))"; done
  rows=()
  for v in "$T/test.mp4" "$T/${names[$i]}-0.mp4" "$T/${names[$i]}-1.mp4" "$T/${names[$i]}-2.mp4"; do
    r=$T/row${#rows[@]}.png
    ffmpeg -v error -y -i "$v" -vf "select='${sel#+}',crop=$crop,scale=iw*2:ih*2:flags=neighbor,tile=8x1" \
      -frames:v 1 -vsync 0 "$r"
    rows+=(-i "$r")
  done
  ffmpeg -v error -y "${rows[@]}" -filter_complex "vstack=inputs=4" "$OUT/${names[$i]}.png"
  echo "wrote $OUT/${names[$i]}.png"
done
