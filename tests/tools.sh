#!/bin/bash
# Smoke tests of the programs as a user runs them: usage errors, one-line
# errors for bad inputs, a render to MP4 with both streams, and training from a
# video file. Arguments: BUILD_DIR. Prints "N passed, M failed".
set -u
B=$1
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
# A GStreamer registry of the test's own: no other process's rescans of the
# user's (a build's plugins on GST_PLUGIN_PATH in a parallel run) to wait on.
export GST_REGISTRY_1_0="$T/gst-registry.bin"
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
# Every command is bounded: a hang fails the one check that hung, by name
# (exit 124), instead of the whole test running into meson's timeout unnamed.
# The slowest command takes about 10 s on an idle machine.
expect() {  # expect NAME CODE PATTERN -- command...
  local name=$1 code=$2 pat=$3; shift 4
  local out rc
  out=$(timeout 120 "$@" 2>&1); rc=$?
  if [ "$rc" = "$code" ] && grep -q -- "$pat" <<<"$out"; then ok "$name"; else bad "$name (exit $rc): $(head -c 300 <<<"$out")"; fi
}
R=$B/tools/speechface-render
TR=$B/tools/speechface-train
C=$B/tools/speechface-corpus
M=$B/models/default.sfm

expect "render without arguments shows usage" 2 "usage: speechface-render" -- $R
expect "render with an unknown option" 2 "unknown argument '--bogus'" -- $R --bogus --audio x.wav -o x.mp4
expect "render with a bad --drive-low-hz" 2 "--drive-low-hz must be a number in \\[50, 2999\\], got '3000'" -- $R --drive-low-hz 3000 --audio x.wav -o x.mp4
expect "render with a bad --distance-weight" 2 "--distance-weight must be a number in \\[0, 1\\], got '2'" -- $R --distance-weight 2 --audio x.wav -o x.mp4
expect "render with a bad --quiet-rest" 2 "--quiet-rest must be a number in \\[0, 1\\], got '2'" -- $R --quiet-rest 2 --audio x.wav -o x.mp4
expect "train without -o says so" 2 "error: missing -o" -- $TR --video x.avi
expect "render refuses an even --smoothing" 2 "--smoothing must be odd .*got 4" -- $R --smoothing 4 --audio x.wav -o x.mp4
expect "train refuses an even --smoothing" 2 "--smoothing must be odd .*got 2" -- $TR --smoothing 2 --video x.avi -o m.sfm
for tool in speechface-render speechface-train speechface-corpus speechface-info; do
  expect "$tool --version" 0 "^$tool (speechface) [0-9]" -- $B/tools/$tool --version
done
# A bad argument gives its error and where the options are, not 40 lines of
# usage that scroll it away (issue 29).
out=$($R --bogus --audio x.wav -o x.mp4 2>&1)
[ "$(wc -l <<<"$out")" -le 2 ] && grep -q "see 'speechface-render --help' for the options" <<<"$out" \
  && ok "a bad argument's error stays in view ($(wc -l <<<"$out") lines)" || bad "a bad argument's error: $out"
expect "train from a missing video: no such file, as the other tools say" 1 "x.avi: no such file" -- $TR --video x.avi -o m.sfm
expect "train from a folder given as a video" 1 "is a folder, not a video" -- $TR --video "$T" -o m.sfm
expect "landmarks both given and saved" 2 "--save-landmarks writes" -- $TR --video x.avi --landmarks l.csv --save-landmarks s.csv -o m.sfm
expect "corpus without arguments shows usage" 2 "usage: speechface-corpus" -- $C
expect "corpus without -o says so" 2 "error: missing -o" -- $C --voice en-us
expect "missing audio file" 1 "no such file" -- $R --model $M --audio "$T/none.wav" -o "$T/x.mp4"
# speechface-info: the model's own settings, which many defaults name (issue 29 item 8).
expect "info: the default model's frame, smoothing and silence settings" 0 "smoothing    [0-9]* frames" -- $B/tools/speechface-info $M
expect "info: the silence gate the --gate-db default means" 0 "silence      gate [0-9.]* dB below the speech peak" -- $B/tools/speechface-info $M
expect "info of a missing model" 1 "none.sfm: cannot open model file" -- $B/tools/speechface-info "$T/none.sfm"
expect "missing model file" 1 "cannot open model file" -- $R --model "$T/none.sfm" --audio "$T/none.wav" -o "$T/x.mp4"
head -c 100000 $M > "$T/cut.sfm"
timeout 120 $C -o "$T/short" --sentences <(echo "Glue the sheet to the dark blue background.") >/dev/null 2>&1 || bad "corpus for the smoke tests"
expect "render of a file without audio: advice that fits render" 1 "no audio track found (--audio must be a file with speech in it)" \
  -- $R --audio "$T/short/video.avi" -o "$T/noaudio.mp4"
# A flite voice: real recorded speakers, with flite's CMU phones renamed to
# espeak-ng's (the visemes' names), the lips closing on each b.
# bobby_ok DIR: the corpus in DIR says "Bobby bought a big blue balloon." in
# espeak-ng's phone names (six b's and an A:) at 16 kHz.
bobby_ok() {
  [ "$(grep -c ',b,0$' "$1/phones.csv" 2>/dev/null)" = 6 ] && grep -q ',A:,0$' "$1/phones.csv" &&
    [ "$(od -An -tu4 -j24 -N4 "$1/audio.wav" 2>/dev/null | tr -d ' ')" = 16000 ]
}
timeout 120 $C -o "$T/flite" --voice flite:slt --sentences <(echo "Bobby bought a big blue balloon.") >/dev/null 2>&1 || bad "corpus with a flite voice"
if bobby_ok "$T/flite"; then
  ok "flite voice: six b's and espeak-ng names in phones.csv, 16 kHz audio"
else
  bad "flite voice phones: $(head -c 300 "$T/flite/phones.csv" 2>&1)"
fi
expect "corpus with an unknown flite voice" 1 "flite: unknown voice 'flite:nobody'" -- $C -o "$T/fl2" --voice flite:nobody --sentences <(echo "Hi.")
# A festival voice (a real man's diphones, one of the default model's voices):
# the same phone names, six b's, 16 kHz, and no temporary files left behind.
fest_tmp=$(mktemp -d)
TMPDIR=$fest_tmp timeout 120 $C -o "$T/fest" --voice festival:ked_diphone --sentences <(echo "Bobby bought a big blue balloon.") >/dev/null 2>&1 || bad "corpus with a festival voice"
if bobby_ok "$T/fest" && [ -z "$(ls -A "$fest_tmp")" ]; then
  ok "festival voice: six b's and espeak-ng names in phones.csv, 16 kHz audio, nothing left in TMPDIR"
else
  bad "festival voice phones: $(head -c 300 "$T/fest/phones.csv" 2>&1); TMPDIR holds: $(ls -A "$fest_tmp")"
fi
rm -rf "$fest_tmp"
expect "corpus with an unknown festival voice" 1 "festival: unknown voice 'festival:nobody' (installed: [^)]*festival:ked_diphone" -- $C -o "$T/fe2" --voice festival:nobody --sentences <(echo "Hi.")
expect "corpus with a festival voice name that is not a name" 1 "festival: unknown voice 'festival:a\"b'" -- $C -o "$T/fe3" --voice 'festival:a"b' --sentences <(echo "Hi.")
expect "truncated model" 1 "truncated" -- $R --model "$T/cut.sfm" --audio "$T/short/audio.wav" -o "$T/x.mp4"
printf 'garbage' > "$T/garbage.wav"
expect "undecodable audio" 1 "garbage.wav" -- $R --model $M --audio "$T/garbage.wav" -o "$T/x.mp4"
expect "video without an audio track" 1 "no audio track found (give the speech with --audio FILE)" -- $TR --video "$T/short/video.avi" --landmarks "$T/short/landmarks.csv" -o "$T/m.sfm"
# The trainer's cluster warning says what it built against what was asked
# for, or against the default when nothing was (issue 29 item 7), and the
# time in all is given beside the training's own.
expect "few frames, default clusters: the warning names the default" 0 "node 'mouth': .* frames made [0-9]* clusters, fewer than the default 60" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/mc.sfm"
expect "few frames, --clusters 30: the warning names what was asked for" 0 "frames made [0-9]* clusters, fewer than the 30 asked for" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/mc.sfm" --clusters 30
expect "train says the time in all, reading the footage included" 0 "^in all [0-9.]* s, with reading the footage" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/mc.sfm"
expect "train -o in a missing folder fails before the footage is read" 1 "nowhere/m.sfm: no such folder" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/nowhere/m.sfm"
# Footage in an MPEG program stream (.mpg: camcorders, the GRID corpus), its
# speech an MP2 track of its own; without the stream's demuxer (its rank set to
# none, as when its plugin package is not installed) the error names it.
timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! jpegdec ! videoconvert ! x264enc \
  ! h264parse ! queue ! mpegpsmux name=m ! filesink location="$T/ps.mpg" filesrc location="$T/short/audio.wav" \
  ! wavparse ! audioconvert ! audioresample ! avenc_mp2 ! queue ! m. >/dev/null 2>&1 || bad "mux an MPEG program stream"
expect "train from an MPEG program stream with its own audio" 0 "wrote" -- $TR --video "$T/ps.mpg" \
  --landmarks "$T/short/landmarks.csv" -o "$T/ps.sfm" --clusters 8
# Speech that starts later than the picture in its container (the audio's
# first buffer at 0.4 s): placed at its time, and said so; footage whose
# streams both start at presentation time 0 (an MP4 of H.264 and AAC, whose
# edit lists start the video at 80 ms and the AAC at 64 ms) is not moved.
timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! queue ! mux. audiotestsrc \
  timestamp-offset=400000000 num-buffers=50 samplesperbuffer=1600 ! audio/x-raw,rate=16000,channels=1 ! audioconvert \
  ! queue ! mux. matroskamux name=mux ! filesink location="$T/late.mkv" >/dev/null 2>&1 || bad "mux footage with late speech"
expect "speech that starts after the first frame is placed there" 0 \
  "late.mkv: the speech starts 0.400 s after the first frame" -- $TR --video "$T/late.mkv" \
  --landmarks "$T/short/landmarks.csv" -o "$T/late.sfm" --clusters 8
# Audio with a hole in its timestamps: 1 s of speech, 1 s missing, 1 s more.
# Against a 3 s picture the hole is lost audio, filled with silence so that
# what follows stays in step (75 frames, 3 s); against a 2 s picture the same
# stamps would run the speech past the picture's end, so they are false (as
# in the GRID corpus's program streams) and the samples play in order (50).
for n in 75 50; do
  timeout 120 gst-launch-1.0 -q videotestsrc num-buffers=$n ! video/x-raw,width=160,height=120,framerate=25/1 ! jpegenc \
    ! queue ! mux. concat name=c adjust-base=false ! audioconvert ! queue ! mux. audiotestsrc num-buffers=10 \
    samplesperbuffer=1600 ! audio/x-raw,rate=16000,channels=1 ! c. audiotestsrc num-buffers=10 samplesperbuffer=1600 \
    timestamp-offset=2000000000 ! audio/x-raw,rate=16000,channels=1 ! c. matroskamux name=mux \
    ! filesink location="$T/gap$n.mkv" >/dev/null 2>&1 || bad "mux audio with a gap against $n frames"
done
out=$(timeout 120 $R --model $M --audio "$T/gap75.mkv" -o "$T/gap75.mp4" 2>&1)
if grep -q "gap75.mkv: the audio has 1 gap in its timestamps, 1.000 s in all" <<<"$out" && grep -q "^75 frames (3.00 s" <<<"$out"
then ok "a gap in the audio is filled with silence when the picture spans it"
else bad "a gap in the audio is filled: $(grep -v '^ *$' <<<"$out" | head -c 300)"; fi
out=$(timeout 120 $R --model $M --audio "$T/gap50.mkv" -o "$T/gap50.mp4" 2>&1)
if grep -q "gap50.mkv: the audio's timestamps jump 1 time, 1.000 s in all, which would run the speech past the picture's 2.000 s" <<<"$out" &&
   grep -q "^50 frames (2.00 s" <<<"$out"
then ok "a timestamp jump the picture cannot hold is taken as false"
else bad "a false timestamp jump: $(grep -v '^ *$' <<<"$out" | head -c 300)"; fi
# Both streams jump 1 s at 1 s while the picture's 75 frames run on (the GRID
# corpus's .mpg files): the samples in order stay in step with the frames.
timeout 120 gst-launch-1.0 -q concat name=v adjust-base=false ! jpegenc ! queue ! mux. videotestsrc num-buffers=25 \
  ! video/x-raw,width=160,height=120,framerate=25/1 ! v. videotestsrc num-buffers=50 timestamp-offset=2000000000 \
  ! video/x-raw,width=160,height=120,framerate=25/1 ! v. concat name=c adjust-base=false ! audioconvert ! queue ! mux. \
  audiotestsrc num-buffers=10 samplesperbuffer=1600 ! audio/x-raw,rate=16000,channels=1 ! c. audiotestsrc num-buffers=10 \
  samplesperbuffer=1600 timestamp-offset=2000000000 ! audio/x-raw,rate=16000,channels=1 ! c. matroskamux name=mux \
  ! filesink location="$T/jump.mkv" >/dev/null 2>&1 || bad "mux a jump in both streams"
out=$(timeout 120 $R --model $M --audio "$T/jump.mkv" -o "$T/jump.mp4" 2>&1)
if grep -q "jump.mkv: the audio's timestamps jump 1 time, 1.000 s in all, and the picture's jump too" <<<"$out" &&
   grep -q "^50 frames (2.00 s" <<<"$out"
then ok "a jump in both streams' timestamps keeps the samples in order"
else bad "a jump in both streams: $(grep -v '^ *$' <<<"$out" | head -c 300)"; fi
expect "a missing demuxer is named" 1 "ps.mpg: cannot decode audio: GStreamer has no MPEG-2 System Stream demuxer" -- \
  env GST_PLUGIN_FEATURE_RANK=mpegpsdemux:NONE $TR --video "$T/ps.mpg" --landmarks "$T/short/landmarks.csv" -o "$T/ps2.sfm"
# Frames that change size mid-stream: OpenCV's reader keeps handing back the
# last frame of the first size, a picture repeated exactly, which no camera
# gives. The first half of the clip at 320x320, the rest at 480x480 (MJPEG AVI
# written by tests/mjpeg_avi.py: GStreamer's muxers refuse such a stream).
mkdir -p "$T/jpg"
timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! multifilesink location="$T/jpg/a%03d.jpg" \
  >/dev/null 2>&1
timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! jpegdec ! videoscale \
  ! video/x-raw,width=480,height=480 ! jpegenc ! multifilesink location="$T/jpg/b%03d.jpg" >/dev/null 2>&1
nf=$(ls "$T"/jpg/a*.jpg | wc -l)
python3 "$(dirname "$0")/mjpeg_avi.py" "$T/sizes.avi" $(ls "$T"/jpg/a*.jpg | head -n $((nf / 2))) \
  $(ls "$T"/jpg/b*.jpg | tail -n $((nf - nf / 2)))
expect "frames that change size mid-stream, landmarks given" 1 "are one picture repeated: the video froze there, or its frame size changes" -- \
  $TR --video "$T/sizes.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/m.sfm"

# A render to MP4: H.264 video and AAC audio, both decodable.
expect "render to MP4" 0 "frames" -- $R --model $M --audio "$T/short/audio.wav" -o "$T/out.mp4" --landmarks "$T/out.csv"
if gst-launch-1.0 -q filesrc location="$T/out.mp4" ! qtdemux name=d d.video_0 ! queue ! avdec_h264 ! fakesink \
     d.audio_0 ! queue ! avdec_aac ! fakesink >/dev/null 2>&1; then ok "MP4 has decodable H.264 video and AAC audio"
else bad "MP4 has decodable H.264 video and AAC audio"; fi
out=$(timeout 120 $TR --video "$T/out.mp4" --landmarks "$T/short/landmarks.csv" -o "$T/mp4.sfm" --clusters 8 2>&1)
if grep -q "wrote" <<<"$out" && ! grep -q "the speech starts" <<<"$out"; then ok "an MP4's speech and picture both start at 0"
else bad "an MP4's speech and picture both start at 0: $(grep -m1 'starts\|error' <<<"$out")"; fi
frames=$(($(wc -l < "$T/out.csv") - 1))
dur=$(python3 -c "import wave;w=wave.open('$T/short/audio.wav');print(w.getnframes()/w.getframerate())" 2>/dev/null || echo 0)
want=$(python3 -c "import math;print(math.ceil($dur*25-1e-9))" 2>/dev/null || echo -1)
[ "$frames" = "$want" ] && ok "one frame per 40 ms of audio ($frames)" || bad "frame count $frames, expected $want"

# Odd audio: silence, clipping, 8 kHz and 44.1 kHz stereo.
python3 - "$T" <<'PY'
import math, struct, sys, wave
d = sys.argv[1]
def w(name, rate, ch, samples):
    f = wave.open(f"{d}/{name}", "wb"); f.setnchannels(ch); f.setsampwidth(2); f.setframerate(rate)
    f.writeframes(b"".join(struct.pack("<h", max(-32768, min(32767, int(s)))) for s in samples)); f.close()
w("silence.wav", 16000, 1, [0] * 32000)
w("clipped.wav", 16000, 1, [40000 * math.sin(i * 0.05) for i in range(32000)])
w("rate8k.wav", 8000, 1, [8000 * math.sin(i * 0.3) for i in range(16000)])
w("stereo44k.wav", 44100, 2, [8000 * math.sin(i * 0.01) for i in range(2 * 88200)])
PY
for f in silence clipped rate8k stereo44k; do
  expect "odd audio: $f" 0 "frames" -- $R --model $M --audio "$T/$f.wav" --landmarks "$T/$f.csv"
done

# Training from a video file plus a WAV, then rendering with the new model.
expect "train from video" 0 "wrote" -- $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" \
  --landmarks "$T/short/landmarks.csv" -o "$T/m.sfm" --clusters 8
# Motion from any voice: the trainer keeps the default model's stage where
# the footage has speech enough to know the speaker's voice by (unit test
# motion); this 4 s clip has not, and the trainer says so.
expect "short footage keeps no shared motion and says why" 0 "no shared motion: [0-9]* frames of voice" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" \
  -o "$T/m-sm.sfm" --clusters 8
# Where the speech sits against the picture (train/speech_offset.h; the
# measure itself is tested in speech and model_io): 4 s is too short to
# measure, and says so; a given offset is taken out and said.
expect "short footage's sync is not measured, and says why" 0 \
  "speech against the picture: not measured (fewer than 300 frames with a face, 12 s)" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" \
  -o "$T/m-so.sfm" --clusters 8 --no-shared-motion
expect "--speech-offset S takes S out of the speech" 0 "speech against the picture: +40 ms (--speech-offset) taken out" -- \
  $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" \
  -o "$T/m-so.sfm" --clusters 8 --no-shared-motion --speech-offset 0.04
expect "info shows the offset training took out" 0 "speech sync  0.040 s taken out of the training speech" -- \
  $B/tools/speechface-info "$T/m-so.sfm"
expect "--speech-offset takes auto or seconds" 2 "--speech-offset must be auto or seconds in \\[-2, 2\\], got 'soon'" -- \
  $TR --video x.avi -o m.sfm --speech-offset soon
out=$($TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" \
  -o "$T/m-nosm.sfm" --clusters 8 --no-shared-motion 2>&1)
if echo "$out" | grep -q "shared motion"; then bad "--no-shared-motion does not try"; else ok "--no-shared-motion does not try"; fi
# Outputs: checked before the work, written under a temporary name, moved
# into place when all are done; a killed render leaves nothing under the name.
expect "render into a missing folder says so" 1 "nofolder/l.csv: no such folder" -- $R --model $M \
  --audio "$T/short/audio.wav" -o "$T/ok.mp4" --landmarks "$T/nofolder/l.csv"
[ -e "$T/ok.mp4" ] && bad "... and leaves no video" || ok "... and leaves no video"
mkdir -p "$T/adir.mp4"
expect "render onto a folder says so" 1 "adir.mp4: is a folder" -- $R --model $M --audio "$T/short/audio.wav" -o "$T/adir.mp4"
python3 - "$T/long.wav" <<'PY'
import math, struct, sys, wave
w = wave.open(sys.argv[1], "wb"); w.setnchannels(1); w.setsampwidth(2); w.setframerate(16000)
w.writeframes(b"".join(struct.pack("<h", int(8000 * math.sin(i * 0.05) * (1 + math.sin(i * 0.0004)) / 2)) for i in range(16000 * 120)))
PY
$R --model $M --audio "$T/long.wav" -o "$T/killed.mp4" --quiet & rpid=$!
sleep 3; kill -INT $rpid; wait $rpid; rc=$?
left=$(ls -A "$T" | grep -c "killed.mp4")
[ "$rc" != 0 ] && [ "$left" = 0 ] && ok "a render killed by SIGINT leaves no file (exit $rc)" \
  || bad "a render killed by SIGINT leaves no file (exit $rc, $left left: $(ls -A "$T" | grep killed))"
expect "render with a bad --shared-motion" 2 "--shared-motion must be a number in \\[-1, 1\\] or auto, got '2'" -- $R --shared-motion 2 --audio x.wav -o x.mp4
expect "render with --shared-motion auto" 0 "frames" -- $R --model "$T/m-sm.sfm" --audio "$T/short/audio.wav" \
  --shared-motion auto -o "$T/sm-auto.mp4"
expect "render with a bad --motion-range" 2 "motion-range" -- $R --motion-range far --audio x.wav -o x.mp4
expect "short footage is flagged" 0 "unstable below about 400 frames" -- $TR --video "$T/short/video.avi" \
  --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/m2.sfm" --clusters 8
expect "training report and plain-words verdict" 0 "Verdict: the footage is not good enough" -- $TR --video "$T/short/video.avi" \
  --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/m7.sfm" --clusters 8 --report "$T/report"
n=0; for f in index.html modes.png variance.png clusters.png reconstructions.png landmarks.png; do [ -s "$T/report/$f" ] && n=$((n+1)); done
[ "$n" = 6 ] && ok "report has its page and five plots" || bad "report has its page and five plots ($n of 6)"
grep -q "Too short" "$T/report/index.html" && ok "report says the footage is too short" || bad "report says the footage is too short"
# The rest pose: the mouth is closed in silence whatever the footage. From
# frames with the lips together when there are some; from the shape model when
# the footage has none (here the lower inner lip moved 6 px down in every frame).
openness_max() {  # the largest inner-lip openness of a landmark CSV
  python3 - "$1" <<'PY'
import csv, math, sys
rows = list(csv.reader(open(sys.argv[1])))[1:]
worst = 0
for r in rows:
    v = list(map(float, r[2:]))
    g = sum(abs(v[2*b+1] - v[2*a+1]) for a, b in [(61, 67), (62, 66), (63, 65)]) / 3
    worst = max(worst, g / math.hypot(v[72] - v[90], v[73] - v[91]))
print("%.4f" % worst)
PY
}
expect "rest pose from frames with the lips together" 0 "rest pose: the mean of" -- $TR --video "$T/short/video.avi" \
  --audio "$T/short/audio.wav" --landmarks "$T/short/landmarks.csv" -o "$T/rest1.sfm" --clusters 8
python3 - "$T/short/landmarks.csv" "$T/apart.csv" <<'PY'
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
out = [rows[0]]
for r in rows[1:]:
    for i in (65, 66, 67):
        r[2 + 2 * i + 1] = "%.3f" % (float(r[2 + 2 * i + 1]) + 6.0)
    out.append(r)
csv.writer(open(sys.argv[2], "w", newline="")).writerows(out)
PY
expect "rest pose from the shape model when the lips never touch" 0 "rest pose: made from the shape model" -- $TR \
  --video "$T/short/video.avi" --audio "$T/short/audio.wav" --landmarks "$T/apart.csv" -o "$T/rest2.sfm" --clusters 8
for k in 1 2; do
  timeout 120 $R --model "$T/rest$k.sfm" --audio "$T/silence.wav" --landmarks "$T/rest$k.csv" >/dev/null 2>&1
  o=$(openness_max "$T/rest$k.csv")
  awk -v o="$o" 'BEGIN { exit !(o < 0.03) }' && ok "rest pose $k: silence shows the lips together (openness <= $o)" \
    || bad "rest pose $k: silence shows an open mouth (openness up to $o)"
done
timeout 120 $R --model "$T/rest2.sfm" --audio "$T/silence.wav" --landmarks "$T/rest2-paper.csv" --rest-pose=false >/dev/null 2>&1
o=$(openness_max "$T/rest2-paper.csv")
awk -v o="$o" 'BEGIN { exit !(o >= 0.03) }' && ok "without the rest pose that model's silent mouth is open ($o)" \
  || bad "without the rest pose that model's silent mouth is open (only $o)"
# -o onto something that is not a regular file: a FIFO (as /dev/null, a device)
# is written to, never replaced by a regular file; a directory is refused.
mkfifo "$T/fifo"
timeout 120 cat "$T/fifo" > "$T/from-fifo.sfm" &  # bounded: a replaced FIFO would get no writer
reader=$!
expect "model written into a FIFO" 0 "wrote" -- $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" \
  --landmarks "$T/short/landmarks.csv" -o "$T/fifo" --clusters 8
wait $reader
[ -p "$T/fifo" ] && cmp -s <(head -c 8 "$T/from-fifo.sfm") <(printf 'SPEECHFM') && ok "the FIFO is still a FIFO and carried the model" \
  || bad "the FIFO is still a FIFO and carried the model"
mkdir "$T/adir"
expect "model onto a directory: refused before training" 1 "adir: is a folder, not a file to write" -- $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" \
  --landmarks "$T/short/landmarks.csv" -o "$T/adir" --clusters 8
expect "render with the new model" 0 "frames" -- $R --model "$T/m.sfm" --audio "$T/silence.wav" --frames "$T/png"
[ -f "$T/png/000000.png" ] && ok "PNG frames written" || bad "PNG frames written"
# Automatic landmarks (dlib), written for inspection; a video with no face fails clearly.
skipped=""
[ -f /usr/share/dlib/shape_predictor_68_face_landmarks.dat ] ||
  skipped="the automatic-landmark, eval and re-sync checks (no /usr/share/dlib/shape_predictor_68_face_landmarks.dat: install libdlib-data)"
if [ -z "$skipped" ]; then
  expect "train with automatic landmarks" 0 "frames landmarked" -- $TR --video "$T/short/video.avi" \
    --audio "$T/short/audio.wav" --save-landmarks "$T/auto.csv" -o "$T/m4.sfm" --clusters 8
  head -1 "$T/auto.csv" | grep -q "^frame,time_s,x0,y0,.*,x67,y67$" && ok "saved landmarks have the CSV header" \
    || bad "saved landmarks have the CSV header"
  [ "$(($(wc -l < "$T/auto.csv") - 1))" = "$(($(wc -l < "$T/short/landmarks.csv") - 1))" ] && ok "one saved row per frame" \
    || bad "one saved row per frame"
  expect "train with no landmark fits" 2 "--landmark-fits must be an integer in \\[1, 5\\], got '0'" -- \
    $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" -o "$T/m4b.sfm" --landmark-fits 0
  # The same footage landmarked automatically: the repeated pictures are left out, and said so.
  expect "frames that change size mid-stream, landmarks found" 0 "$((nf - nf / 2)) frames (.* s) were one picture repeated and were left out" -- \
    $TR --video "$T/sizes.avi" --audio "$T/short/audio.wav" -o "$T/m8.sfm" --clusters 8
  expect "frames that change size mid-stream, re-synced" 0 "$((nf - nf / 2)) frames, the first from frame $((nf / 2)), were one picture repeated" -- \
    $B/tools/speechface-resync --video "$T/sizes.avi" --audio "$T/short/audio.wav" --model $M -o "$T/sizes.mp4"
  timeout 120 gst-launch-1.0 -q videotestsrc pattern=smpte num-buffers=40 ! video/x-raw,width=320,height=240,framerate=25/1 \
    ! jpegenc ! avimux ! filesink location="$T/noface.avi" >/dev/null 2>&1
  # Variable frame rate (a phone dropping frames): timing kept on the nominal 25 fps timeline.
  timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! jpegdec ! identity drop-probability=0.25 \
    ! videoconvert ! x264enc ! mp4mux ! filesink location="$T/vfr.mp4" >/dev/null 2>&1
  expect "variable frame rate footage" 0 "frame times with no frame (variable frame rate)" -- $TR --video "$T/vfr.mp4" \
    --audio "$T/short/audio.wav" -o "$T/m6.sfm" --clusters 8
  expect "variable frame rate: the model keeps 25 fps" 0 "at 25/1 fps" -- $R --model "$T/m6.sfm" --audio "$T/short/audio.wav" \
    --landmarks "$T/m6.csv"
  # Rotation metadata (phones record sideways and tag the track): the picture
  # is stored turned 90 degrees and the MP4's track matrix turns it back.
  timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! jpegdec ! videoconvert ! videoflip video-direction=90r \
    ! x264enc ! mp4mux ! filesink location="$T/sideways.mp4" >/dev/null 2>&1
  python3 - "$T/sideways.mp4" "$T/rotated.mp4" <<'PY'
import struct, sys
d = bytearray(open(sys.argv[1], "rb").read())
i = d.find(b"tkhd")  # version 0: the 3x3 matrix starts 40 bytes after the box type
struct.pack_into(">9i", d, i + 44, 0, 0x10000, 0, -0x10000, 0, 0, 0, 0, 0x40000000)
open(sys.argv[2], "wb").write(d)
PY
  expect "sideways picture without rotation metadata: no face" 1 "No face was found" -- $TR --video "$T/sideways.mp4" \
    --audio "$T/short/audio.wav" -o "$T/m8.sfm"
  expect "rotation metadata is applied" 0 "frames landmarked" -- $TR --video "$T/rotated.mp4" \
    --audio "$T/short/audio.wav" -o "$T/m8.sfm" --clusters 8
  # speechface-eval on the virtual speaker: two held-out sentences, each in a
  # voice the default model never heard, muxed with their audio as a user's
  # clips would be. The true mouth is the tracker's reading of the real frames.
  E=$B/tools/speechface-eval
  expect "eval of a clip without audio: advice that fits eval" 1 \
    "no audio track found (a clip must carry its speaker's own speech)" -- $E --clip "$T/short/video.avi" --no-pixels
  expect "eval without clips" 2 "no clips" -- $E --model $M
  expect "eval of a missing clip" 1 "none.mp4: no such file" -- $E --model $M --clip "$T/none.mp4"
  printf '# clips\n%s  spk-a\n%s spk-b extra\n' "$T/a.mkv" "$T/b.mkv" > "$T/bad.list"
  expect "eval clip list with a bad line" 1 "bad.list:3: expected 'VIDEO \\[SPEAKER\\]'" -- $E --model $M --clips "$T/bad.list"
  # Different held-out sentences per clip, so that one clip's mouth is chance for the other's.
  printf '%s\n' "Glue the sheet to the dark blue background." "The birch canoe slid on the smooth planks." \
    "Rice is often served in round bowls." "Four hours of steady work faced us." > "$T/ev1.txt"
  printf '%s\n' "The boy was there when the sun rose." "A pot of tea helps to pass the evening." \
    "Smoky fires lack flame and heat." "The soft cushion broke the man's fall." > "$T/ev2.txt"
  i=0
  for v in en-us+f3 en-us+m3; do
    i=$((i + 1))
    timeout 120 $C -o "$T/ev$i" --voice $v --sentences "$T/ev$i.txt" >/dev/null 2>&1 || bad "corpus for eval ($v)"
    timeout 120 gst-launch-1.0 -q filesrc location="$T/ev$i/video.avi" ! avidemux ! queue ! mux. \
      filesrc location="$T/ev$i/audio.wav" ! wavparse ! audioconvert ! queue ! mux. \
      matroskamux name=mux ! filesink location="$T/ev$i.mkv" >/dev/null 2>&1 || bad "mux eval clip $i"
  done
  expect "eval of two clips" 0 "means over 2 speakers" -- $E --model $M --clip "$T/ev1.mkv@f3" --clip "$T/ev2.mkv@m3" \
    --json "$T/ev.json" --report "$T/evrep" --cache "$T/evcache" --reads 1
  # json-glib's 17 digits (0.59650000000000003) are written as the shortest
  # decimal that reads back the same (0.5965).
  grep -q '[0-9]\.[0-9]\{12,\}' "$T/ev.json" && bad "eval's JSON writes its numbers at full length" \
    || ok "eval's JSON writes each number as short as reads back the same"
  python3 - "$T/ev.json" <<'PY' && ok "eval: the mouth follows the speech, on pixels and landmarks, above chance" || bad "eval figures (see above)"
import json, sys
j = json.load(open(sys.argv[1]))
m = j["speaker_means"]
for c in j["clips"]:
    print("  %s: pixels r0 %.2f r0_hp %.2f, landmarks r0 %.2f, energy r0 %.2f, chance %.2f / %.2f, closed %.2f" % (
        c["speaker"], c["pixels"]["r0"], c["pixels"]["r0_hp"], c["landmarks"]["r0"], c["energy"]["r0"],
        c["chance_r0"], c["chance_r0_hp"], c["pixels"]["closed_in_silence"]))
ok = len(j["clips"]) == 2 and all(c["frames"] > 100 and c["pause_frames"] > 10 for c in j["clips"])
ok &= m["landmarks r0"]["mean"] > 0.6 and m["pixels r0"]["mean"] > 0.5
# Chance: both clips go silence, speech, pause, ..., silence, so another clip's
# mouth shares the speech/silence pattern (r0 about 0.3, as on GRID) but not the
# syllables (r0_hp about 0).
ok &= m["pixels r0"]["mean"] > m["chance r0 (other clips' mouths)"]["mean"] + 0.2
ok &= abs(m["chance r0_hp"]["mean"]) < 0.15
ok &= m["pixels closed-in-silence"]["mean"] > 0.8
sys.exit(0 if ok else 1)
PY
  # A clip in which the tracker never finds a face: its figures are undefined
  # ("-"), not 0, and it stays out of the means; with no other clip there is
  # nothing to measure, which is an error.
  timeout 120 gst-launch-1.0 -q videotestsrc pattern=smpte num-buffers=100 ! video/x-raw,width=320,height=240,framerate=25/1 \
    ! jpegenc ! queue ! mux. filesrc location="$T/ev1/audio.wav" ! wavparse ! audioconvert ! queue ! mux. \
    matroskamux name=mux ! filesink location="$T/evnoface.mkv" >/dev/null 2>&1 || bad "mux a clip with no face"
  expect "eval of a clip with no face" 1 "error: no clip can be measured" -- $E --model $M --clip "$T/evnoface.mkv" --no-pixels
  expect "eval: a clip with no face is left out of the means" 0 "left out of the r means" -- $E --model $M \
    --clip "$T/evnoface.mkv@none" --clip "$T/ev2.mkv@m3" --no-pixels --json "$T/evnf.json"
  python3 - "$T/evnf.json" <<'PY' && ok "eval: no face gives undefined figures (null), the means are the other clip's" || bad "eval with a face-less clip (see above)"
import json, sys
j = json.load(open(sys.argv[1]))
nf, good = j["clips"]
print("  no face: landmarks", nf["landmarks"], "; means:", j["speaker_means"]["landmarks r0"])
ok = nf["landmarks"]["r0"] is None and nf["landmarks"]["best_lag"] is None and nf["energy"]["r0"] is None
ok &= good["landmarks"]["r0"] is not None and j["speaker_means"]["landmarks r0"]["speakers"] == 1
ok &= abs(j["speaker_means"]["landmarks r0"]["mean"] - good["landmarks"]["r0"]) < 1e-3
sys.exit(0 if ok else 1)
PY
  # One range of frame sides for everything that synthesises (issue 29 item 8).
  expect "eval's --size range is render's" 2 "--size must be WxH with sides in \\[16, 8192\\]" -- $E --model $M --clip "$T/ev1.mkv" --size 10x10
  expect "render's --size range" 2 "--size must be WxH with sides in \\[16, 8192\\]" -- $R --audio x.wav -o x.mp4 --size 10x10
  expect "corpus's --size range says why it differs" 2 "sides in \\[64, 4096\\] (the virtual speaker's camera" -- $C -o "$T/tiny" --size 32x32
  expect "eval with no reads" 2 "--reads must be an integer in \\[1, 16\\], got '0'" -- $E --model $M --clip "$T/ev1.mkv" --reads 0
  expect "eval says where a clip's speech starts against its picture" 0 \
    "note: the speech starts 0.400 s after the first frame" -- $E --model $M --clip "$T/late.mkv" --reads 1 --fits 1
  expect "eval with too many fits" 2 "--fits must be an integer in \\[1, 5\\], got '6'" -- $E --model $M --clip "$T/ev1.mkv" --fits 6
  # Several reads of the rendered mouth: each read but the first on a dithered
  # frame, and the pixel figure is their mean.
  timeout 120 $E --model $M --clip "$T/ev1.mkv@f3" --cache "$T/evcache" --reads 3 --json "$T/ev3.json" --quiet >/dev/null 2>&1 \
    || bad "eval with three reads"
  python3 - "$T/ev3.json" <<'PY' && ok "eval: three reads, their mean is the pixel figure, the dither changes the reading" || bad "eval reads (see above)"
import json, math, sys
j = json.load(open(sys.argv[1]))
c = j["clips"][0]["series"]
reads, px = c["pixel_reads"], c["pixels"]
ok = j["reads"] == 3 and len(reads) == 3 and all(len(r) == len(px) for r in reads)
worst = 0.0
for n, p in enumerate(px):
    v = [r[n] for r in reads if r[n] is not None]
    if v: worst = max(worst, abs(sum(v) / len(v) - p))
# openness differences between the plain read and the dithered ones
diff = [abs(a - b) for a, b in zip(reads[0], reads[1]) if a is not None and b is not None]
print("  3 reads: mean-vs-pixels max error %.5f, read 0 vs 1 mean |diff| %.4f, max %.4f" % (
    worst, sum(diff) / len(diff), max(diff)))
ok &= worst < 2e-4 and max(diff) > 0.001
sys.exit(0 if ok else 1)
PY
  grep -q "<svg" "$T/evrep/index.html" && ok "eval report has its plots" || bad "eval report has its plots"
  [ "$(ls "$T/evcache" | wc -l)" = 2 ] && ok "eval cached both true mouths" || bad "eval cached both true mouths"
  # Bad footage: audio only; an MP4 cut in half (its index is at the end: it cannot be opened).
  expect "audio-only file as footage" 1 "audio.wav: cannot open video" -- $TR --video "$T/short/audio.wav" -o "$T/m9.sfm"
  timeout 120 gst-launch-1.0 -q filesrc location="$T/short/video.avi" ! avidemux ! jpegdec ! videoconvert ! x264enc \
    ! mp4mux ! filesink location="$T/full.mp4" >/dev/null 2>&1
  python3 - "$T/full.mp4" "$T/half.mp4" <<'PY'
import sys
d = open(sys.argv[1], "rb").read()
open(sys.argv[2], "wb").write(d[: len(d) // 2])
PY
  expect "footage cut in half" 1 "half.mp4: cannot open video" -- $TR --video "$T/half.mp4" \
    --audio "$T/short/audio.wav" -o "$T/m10.sfm"
  expect "video with no face" 1 "No face was found" -- $TR --video "$T/noface.avi" --audio "$T/short/audio.wav" -o "$T/m5.sfm"
  # Two videos of different frame sizes: refused before the first is
  # landmarked (its lack of a face would be found first otherwise).
  expect "two videos of different sizes, refused before any landmarking" 1 \
    "short/video.avi: its frames are .*noface.avi's 320x240: one model's footage must have one frame size" -- \
    $TR --video "$T/noface.avi" --audio "$T/short/audio.wav" --video "$T/short/video.avi" --audio "$T/short/audio.wav" -o "$T/m9.sfm"
  # speechface-resync: the virtual speaker's footage (the default model's face)
  # re-synced to other speech, frame for frame; trained on the footage itself
  # when no model is given; faceless frames pass through.
  RS=$B/tools/speechface-resync
  vframes() {  # video frames of an AVI or MP4: buffers out of its demuxer's video pad (no parser needed)
    local demux=qtdemux
    case "$1" in *.avi) demux=avidemux ;; esac
    timeout 120 gst-launch-1.0 -v filesrc location="$1" ! $demux name=d d.video_0 ! fakesink sync=false silent=false 2>&1 |
      grep -c "last-message = chain"
  }
  expect "resync without arguments shows usage" 2 "usage: speechface-resync" -- $RS
  expect "resync with a model and --save-model" 2 "save-model keeps a model" -- $RS --video a --audio b --model $M \
    --save-model x.sfm -o x.mp4
  expect "resync of a missing video: no such file" 1 "none.mp4: no such file" -- $RS --video "$T/none.mp4" --audio "$T/short/audio.wav" \
    --model $M -o "$T/x.mp4"
  expect "resync of undecodable speech" 1 "garbage.wav" -- $RS --video "$T/ev1.mkv" --audio "$T/garbage.wav" --model $M -o "$T/x.mp4"
  expect "resync refuses --eyes: the eyes are the footage's" 2 "--eyes is not for a re-sync" -- $RS --video "$T/ev1.mkv" \
    --audio "$T/ev2/audio.wav" --model $M -o "$T/x.mp4" --eyes open
  expect "resync refuses --blink-seed" 2 "--blink-seed is not for a re-sync" -- $RS --video "$T/ev1.mkv" \
    --audio "$T/ev2/audio.wav" --model $M -o "$T/x.mp4" --blink-seed 3
  $RS --help | grep -q -- "--eyes\|--blink-seed\|eyes driven" && bad "resync's help offers the eyes" \
    || ok "resync's help offers no eye options"
  expect "resync with no fits" 2 "--fits must be an integer in \\[1, 5\\], got '0'" -- $RS --video "$T/ev1.mkv" \
    --audio "$T/ev2/audio.wav" --model $M -o "$T/x.mp4" --fits 0
  expect "resync with the default model" 0 "the mouth re-synced in" -- $RS --video "$T/ev1.mkv" --audio "$T/ev2/audio.wav" \
    --model $M -o "$T/rs.mp4" --landmarks "$T/rs.csv"
  # --stats gives every figure its help names: the openness against IN's
  # without --truth too (issue 29 item 7).
  expect "resync --stats: openness against IN's, without --truth" 0 "openness vs IN's            r0 [-0-9.]*, r0_hp" -- \
    $RS --video "$T/ev1.mkv" --audio "$T/ev2/audio.wav" --model $M -o "$T/rs-stats.mp4" --stats
  expect "resync --stats: the mouth's contrast and colour against IN's" 0 \
    "contrast over the mouth     R [0-9.]*, G [0-9.]*, B [0-9.]* (s.d. in the mouth box, output over IN)" -- \
    $RS --video "$T/ev1.mkv" --audio "$T/ev2/audio.wav" --model $M -o "$T/rs-stats.mp4" --stats
  expect "resync --stats: the sharpness apart where the mouth speaks and where it rests" 0 \
    "while the mouth speaks [0-9.]* ([0-9]* frames), while it rests [0-9.]* ([0-9]*)" -- \
    $RS --video "$T/ev1.mkv" --audio "$T/ev2/audio.wav" --model $M -o "$T/rs-stats.mp4" --stats
  expect "eval's help explains its columns" 0 "r0_hp              the same after removing each series' 9-frame moving average" -- $E --help
  fin=$(vframes "$T/ev1/video.avi"); fout=$(vframes "$T/rs.mp4")
  [ "$fin" -gt 100 ] && [ "$fin" = "$fout" ] && ok "resync keeps every frame ($fin in, $fout out)" \
    || bad "resync keeps every frame ($fin in, $fout out)"
  expect "resync trains on the footage when no model is given" 0 "no --model: training one" -- $RS --video "$T/ev1.mkv" \
    --audio "$T/ev2/audio.wav" -o "$T/rs2.mp4" --save-model "$T/rs2.sfm"
  [ -s "$T/rs2.sfm" ] && ok "resync kept the model it trained" || bad "resync kept the model it trained"
  # Variable frame rate: every frame kept, each at its own time (the speech follows the timestamps).
  expect "resync of variable-frame-rate footage" 0 "the mouth re-synced in" -- $RS --video "$T/vfr.mp4" \
    --audio "$T/short/audio.wav" --model $M -o "$T/rs-vfr.mp4" --landmarks "$T/rs-vfr.csv"
  fin=$(vframes "$T/vfr.mp4"); fout=$(vframes "$T/rs-vfr.mp4")
  gap=$(awk -F, 'NR > 2 { d = $2 - p; if (d > m) m = d } NR > 1 { p = $2 } END { print m + 0 }' "$T/rs-vfr.csv")
  [ "$fin" = "$fout" ] && awk -v g="$gap" 'BEGIN { exit !(g > 0.06) }' \
    && ok "variable frame rate: $fout of $fin frames, their own times kept (largest gap $gap s)" \
    || bad "variable frame rate: $fout of $fin frames, largest gap $gap s"
  expect "resync of faceless footage fails and says nothing was re-synced" 1 \
    "no face in any of its 40 frames: nothing was re-synced" -- $RS \
    --video "$T/noface.avi" --audio "$T/short/audio.wav" --model $M -o "$T/rs3.mp4"
  [ -e "$T/rs3.mp4" ] && bad "a faceless re-sync leaves no output" || ok "a faceless re-sync leaves no output"
  expect "resync checks --save-model's folder before training" 1 "nofolder/m.sfm: no such folder" -- $RS \
    --video "$T/ev1.mkv" --audio "$T/ev2/audio.wav" -o "$T/rs4.mp4" --save-model "$T/nofolder/m.sfm"
  [ -e "$T/rs4.mp4" ] && bad "... and writes no video" || ok "... and writes no video"
fi
expect "bad landmark file" 1 "garbage.wav: line 1: expected header" -- $TR --video "$T/short/video.avi" --audio "$T/short/audio.wav" \
  --landmarks "$T/garbage.wav" -o "$T/m3.sfm"

echo "$pass passed, $fail failed"
# Checks that could not run make the test skipped (meson's exit 77), never
# passed: a build without dlib's data would otherwise pass without them.
[ "$fail" = 0 ] || exit 1
[ -z "$skipped" ] || { echo "SKIPPED: $skipped"; exit 77; }
