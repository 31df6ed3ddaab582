#!/bin/bash
# speechface-batch as a user runs it (docs/batch.md): a 20-job manifest with
# bad jobs among good ones, on this machine and on a real one-node Slurm
# cluster started here (tests/slurm_cluster.sh); workers and tasks killed
# mid-job, then rerun; malformed manifests; an output folder that cannot be
# written. Every good output must be speechface-render's own, to the byte.
# Arguments: BUILD_DIR. Prints "N passed, M failed"; exit 77 (skipped) only
# when Slurm or munge is not installed, and then after the local checks.
set -u
B=$(cd "$1" && pwd)  # absolute: the manifests name the model by it
T=$(mktemp -d)
SB=$B/tools/speechface-batch
R=$B/tools/speechface-render
RS=$B/tools/speechface-resync
C=$B/tools/speechface-corpus
export SPEECHFACE_MODEL=$B/models/default.sfm
M=$SPEECHFACE_MODEL
source "$(dirname "$0")/slurm_cluster.sh"
cleanup() { slurm_stop; rm -rf "$T"; }
trap cleanup EXIT
# A GStreamer registry of the test's own: no other process's rescans of the
# user's (a build's plugins on GST_PLUGIN_PATH in a parallel run) to wait on.
export GST_REGISTRY_1_0="$T/gst-registry.bin"
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
check() { if eval "$2"; then ok "$1"; else bad "$1"; fi; }
expect() {  # expect NAME CODE PATTERN -- command...
  local name=$1 code=$2 pat=$3; shift 4
  local out rc
  out=$(timeout 300 "$@" 2>&1); rc=$?
  if [ "$rc" = "$code" ] && grep -q -- "$pat" <<<"$out"; then ok "$name"; else bad "$name (exit $rc): $(head -c 600 <<<"$out")"; fi
}
md5() { md5sum "$1" 2>/dev/null | cut -d' ' -f1; }

# --- inputs: two speech clips, a long one, and the bad ones ---
LIBRI=/usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0870.wav  # 7.1 s
mkdir -p "$T/in"
timeout 120 $C -o "$T/c" --sentences <(echo "Glue the sheet to the dark blue background.") >/dev/null 2>&1 ||
  bad "corpus speech for the jobs"
cp "$T/c/audio.wav" "$T/in/glue.wav"
cp "$LIBRI" "$T/in/libri.wav"
# About 57 s of speech: long enough to kill a job in the middle of it.
concat="concat name=c ! audioconvert ! wavenc ! filesink location=$T/in/long.wav"
for _ in 1 2 3 4 5 6 7 8; do concat+=" filesrc location=$LIBRI ! wavparse ! c."; done
timeout 120 gst-launch-1.0 -q $concat >/dev/null 2>&1 || bad "long speech for the kill checks"
echo "this is a text file, not speech" > "$T/in/notes.wav"
head -c 200000 "$M" > "$T/in/cut.sfm"
timeout 120 gst-launch-1.0 -q videotestsrc pattern=smpte num-buffers=40 ! video/x-raw,width=320,height=240,framerate=25/1 \
  ! jpegenc ! avimux ! filesink location="$T/in/noface.avi" >/dev/null 2>&1

# --- the 20-job manifest: 16 good (options, sizes, rates), 4 bad ---
# Each good job: its manifest line and the speechface-render arguments that
# must give the same bytes.
jobs=(); refs=()
good() { jobs+=("$1"); refs+=("$2"); }
for i in 1 2 3 4; do
  good "{\"audio\": \"in/glue.wav\", \"output\": \"g$i.mp4\", \"options\": {\"blink-seed\": $i}}" \
       "--audio $T/in/glue.wav --blink-seed $i"
  good "{\"audio\": \"in/libri.wav\", \"output\": \"sub/l$i.mp4\", \"size\": \"160x160\", \"options\": {\"blink-seed\": $i}}" \
       "--audio $T/in/libri.wav --size 160x160 --blink-seed $i"
done
good '{"audio": "in/glue.wav", "output": "fps30.mp4", "fps": 30}' "--audio $T/in/glue.wav --fps 30"
good '{"audio": "in/glue.wav", "output": "smooth.mp4", "options": {"smoothing": 5, "feather": false}}' \
     "--audio $T/in/glue.wav --smoothing 5 --feather=false"
good '{"audio": "in/glue.wav", "output": "paper.mp4", "options": {"paper": true, "clamp-sd": 2.5}}' \
     "--audio $T/in/glue.wav --paper --clamp-sd 2.5"
good '{"audio": "in/libri.wav", "output": "eyes.mp4", "options": {"eyes": "open", "energy-drive": 0}}' \
     "--audio $T/in/libri.wav --eyes open --energy-drive 0"
good "{\"audio\": \"$T/in/glue.wav\", \"output\": \"abs.mp4\", \"model\": \"$M\"}" "--audio $T/in/glue.wav --model $M"
good '{"audio": "in/libri.wav", "output": "small.mp4", "size": "96x128"}' "--audio $T/in/libri.wav --size 96x128"
good '{"audio": "in/glue.wav", "output": "sel.mp4", "options": {"selection": "hard", "mapping": "paper"}}' \
     "--audio $T/in/glue.wav --selection hard --mapping paper"
good '{"audio": "in/libri.wav", "output": "rest.mp4", "options": {"rest-pose": false, "vad": 0}}' \
     "--audio $T/in/libri.wav --rest-pose=false --vad 0"
n_good=${#jobs[@]}
cat > "$T/jobs.jsonl" <<EOF
# speechface-batch test manifest: 16 good jobs and 4 bad ones
${jobs[0]}
${jobs[1]}
${jobs[2]}
{"audio": "in/missing.wav", "output": "missing.mp4"}
${jobs[3]}
${jobs[4]}
${jobs[5]}
{"audio": "in/notes.wav", "output": "text.mp4"}
${jobs[6]}
${jobs[7]}

${jobs[8]}
${jobs[9]}
{"audio": "in/glue.wav", "output": "corrupt.mp4", "model": "in/cut.sfm"}
${jobs[10]}
${jobs[11]}
${jobs[12]}
{"video": "in/noface.avi", "audio": "in/glue.wav", "output": "noface.mp4", "model": "$M"}
${jobs[13]}
${jobs[14]}
${jobs[15]}
EOF
[ "$n_good" = 16 ] && [ "$(grep -c '^{' "$T/jobs.jsonl")" = 20 ] && ok "the manifest has 20 jobs, 16 good" ||
  bad "the manifest: $n_good good of $(grep -c '^{' "$T/jobs.jsonl")"
# The outputs each good job must give: speechface-render run alone.
mkdir -p "$T/ref"
for k in "${!jobs[@]}"; do
  timeout 120 $R --quiet ${refs[$k]} -o "$T/ref/$k.mp4" >/dev/null 2>&1 || bad "reference render $k: ${refs[$k]}"
done
output_of() { sed 's/.*"output": "\([^"]*\)".*/\1/' <<<"$1"; }
# same_as_reference DIR: every good job's output in DIR is the reference's, to the byte.
same_as_reference() {
  local k n=0
  for k in "${!jobs[@]}"; do
    [ -n "$(md5 "$T/ref/$k.mp4")" ] && [ "$(md5 "$1/$(output_of "${jobs[$k]}")")" = "$(md5 "$T/ref/$k.mp4")" ] && n=$((n + 1))
  done
  [ "$n" = "$n_good" ] || { echo "  $n of $n_good outputs are speechface-render's"; return 1; }
}
errors_named() {  # the run's or status's text names each bad job's problem
  grep -q "line 5 (missing.wav).*missing.wav.*no such file" <<<"$1" &&
    grep -q "line 9 (notes.wav).*notes.wav: cannot decode audio" <<<"$1" &&
    grep -q "line 15 (glue.wav).*cut.sfm" <<<"$1" &&
    grep -q -i "line 19 (glue.wav).*no face" <<<"$1"
}

# --- local mode ---
out=$(timeout 600 $SB run "$T/jobs.jsonl" --out-dir "$T/local" --workers 2 2>&1); rc=$?
[ "$rc" = 1 ] && grep -q "20 jobs: 16 done, 0 already done, 4 failed" <<<"$out" && ok "local run: 16 done, 4 failed, exit 1" ||
  bad "local run (exit $rc): $out"
errors_named "$out" && ok "local run: each bad job's error, by line" || bad "local run's errors: $(grep -A6 '^failed' <<<"$out")"
same_as_reference "$T/local" && ok "local run: every good output is speechface-render's, to the byte" ||
  bad "local run: outputs differ from speechface-render's"
check "local run: the summary JSON lists every job's outcome" \
  "[ \$(grep -c '\"status\" : \"done\"' '$T/jobs.summary.json') = 16 ] && [ \$(grep -c '\"status\" : \"failed\"' '$T/jobs.summary.json') = 4 ]"
check "local run: no partial files left" "[ -z \"\$(find '$T/local' -name '.*partial*')\" ]"
check "local run: no output for a bad job" "[ ! -e '$T/local/missing.mp4' ] && [ ! -e '$T/local/text.mp4' ] && [ ! -e '$T/local/corrupt.mp4' ] && [ ! -e '$T/local/noface.mp4' ]"
expect "status: 16 done, 4 failed, with the errors" 1 "20 jobs: 16 done (.* h of audio), 4 failed, 0 stale, 0 missing" -- \
  $SB status "$T/jobs.jsonl" --out-dir "$T/local"
errors_named "$($SB status "$T/jobs.jsonl" --out-dir "$T/local" 2>&1)" && ok "status names each failure from the records" ||
  bad "status's errors"
touch -r "$T/local/g1.mp4" "$T/g1.time"
out=$(timeout 600 $SB run "$T/jobs.jsonl" --out-dir "$T/local" --workers 2 2>&1); rc=$?
[ "$rc" = 1 ] && grep -q "20 jobs: 0 done, 16 already done, 4 failed" <<<"$out" && [ ! "$T/local/g1.mp4" -nt "$T/g1.time" ] &&
  ok "rerun: the done jobs are skipped, the failed ones retried" || bad "rerun (exit $rc): $out"
# A done output changed behind the batch's back, its size and time kept: the checksum finds it.
touch -r "$T/local/g2.mp4" "$T/g2.time"
printf 'X' | dd of="$T/local/g2.mp4" bs=1 seek=5000 conv=notrunc 2>/dev/null
touch -r "$T/g2.time" "$T/local/g2.mp4"
ref_g2=$(md5 "$T/ref/2.mp4")
out=$(timeout 600 $SB run "$T/jobs.jsonl" --out-dir "$T/local" --workers 2 2>&1)
grep -q "20 jobs: 1 done, 15 already done, 4 failed" <<<"$out" && [ "$(md5 "$T/local/g2.mp4")" = "$ref_g2" ] &&
  ok "a done output changed in place is found by its checksum and redone" || bad "changed output: $out"
# Fixing a bad job's input: the next run does it.
cp "$T/in/glue.wav" "$T/in/missing.wav"
out=$(timeout 600 $SB run "$T/jobs.jsonl" --out-dir "$T/local" --workers 2 2>&1)
grep -q "20 jobs: 1 done, 16 already done, 3 failed" <<<"$out" && [ -s "$T/local/missing.mp4" ] &&
  ok "a failed job whose input is fixed is done by the next run" || bad "fixed input: $out"
rm -f "$T/in/missing.wav"

# A worker killed mid-job (kill -9, no chance to clean up), then a rerun.
printf '{"audio": "in/long.wav", "output": "k1.mp4"}\n{"audio": "in/long.wav", "output": "k2.mp4", "size": "256x256"}\n' > "$T/kill.jsonl"
timeout 300 $R --quiet --audio "$T/in/long.wav" -o "$T/ref/k1.mp4" >/dev/null 2>&1
timeout 300 $R --quiet --audio "$T/in/long.wav" --size 256x256 -o "$T/ref/k2.mp4" >/dev/null 2>&1
$SB run "$T/kill.jsonl" --out-dir "$T/kill" --workers 2 --quiet > "$T/kill.out" 2>&1 &
batch_pid=$!
victim=""
for _ in $(seq 1 600); do
  for c in $(pgrep -P "$batch_pid"); do grep -q "k1.mp4" "/proc/$c/cmdline" 2>/dev/null && victim=$c; done
  [ -n "$victim" ] && [ -n "$(find "$T/kill" -name '.k1.mp4.partial-*' -size +10k 2>/dev/null)" ] && break
  sleep 0.05
done
[ -n "$victim" ] && kill -KILL "$victim"
wait "$batch_pid"; rc=$?
[ -n "$victim" ] && [ "$rc" = 1 ] && grep -q "k1.mp4\|line 1 (long.wav): killed by signal 9" "$T/kill.out" && [ ! -e "$T/kill/k1.mp4" ] &&
  ok "a worker killed mid-job: that job fails (signal 9), nothing under its name" ||
  bad "killed worker (victim '$victim', exit $rc): $(cat "$T/kill.out")"
check "the killed worker left its partial file, which does not look done; its record says failed" \
  "[ -n \"\$(find '$T/kill' -name '.k1.mp4.partial-*')\" ] && grep -q '\"status\" : \"failed\"' '$T/kill/k1.mp4.job.json'"
out=$(timeout 600 $SB run "$T/kill.jsonl" --out-dir "$T/kill" --workers 2 2>&1); rc=$?
[ "$rc" = 0 ] && [ "$(md5 "$T/kill/k1.mp4")" = "$(md5 "$T/ref/k1.mp4")" ] && [ "$(md5 "$T/kill/k2.mp4")" = "$(md5 "$T/ref/k2.mp4")" ] &&
  [ -z "$(find "$T/kill" -name '.*partial*')" ] &&
  ok "the rerun completes: both outputs whole and speechface-render's, the partial file gone" || bad "rerun after the kill (exit $rc): $out"
# The batch itself stopped (SIGTERM): its jobs stop too and leave nothing.
$SB run "$T/kill.jsonl" --out-dir "$T/term" --workers 2 --quiet > "$T/term.out" 2>&1 &
batch_pid=$!
for _ in $(seq 1 600); do [ -n "$(find "$T/term" -name '.*partial*' -size +10k 2>/dev/null)" ] && break; sleep 0.05; done
kill -TERM "$batch_pid"; wait "$batch_pid"; rc=$?
sleep 0.5
[ "$rc" = 143 ] && grep -q "2 interrupted" "$T/term.out" && [ -z "$(ls -A "$T/term")" ] &&
  ok "a batch stopped by SIGTERM stops its jobs: nothing left in the output folder, exit 143" ||
  bad "SIGTERM (exit $rc): $(cat "$T/term.out"); left: $(ls -A "$T/term")"

# Malformed manifests: refused whole, the line named, nothing run.
mal() {  # mal NAME PATTERN LINE...
  local name=$1 pat=$2; shift 2
  printf '%s\n' "$@" > "$T/bad.jsonl"
  expect "malformed manifest: $name" 2 "$pat" -- $SB run "$T/bad.jsonl" --out-dir "$T/never"
}
mal "not JSON" "bad.jsonl:2: not a JSON object" '{"audio": "in/glue.wav", "output": "a.mp4"}' '{"audio": "in/glue.wav", "output": '
mal "a list, not an object" "bad.jsonl:1: not a JSON object but a list" '["in/glue.wav", "a.mp4"]'
mal "no output" "bad.jsonl:1: no \"output\"" '{"audio": "in/glue.wav"}'
mal "an unknown key" "bad.jsonl:1: unknown key \"audoi\"" '{"audoi": "in/glue.wav", "output": "a.mp4"}'
mal "an unknown option" "bad.jsonl:1: unknown synthesis option \"smoothness\"" '{"audio": "x.wav", "output": "a.mp4", "options": {"smoothness": 3}}'
mal "a switch given a number" "bad.jsonl:1: option \"paper\" is a switch" '{"audio": "x.wav", "output": "a.mp4", "options": {"paper": 1}}'
mal "a true/false option given a number" "bad.jsonl:1: option \"feather\" is true or false" '{"audio": "x.wav", "output": "a.mp4", "options": {"feather": 0}}'
mal "an option by its old name" "bad.jsonl:1: option \"no-feather\" is now \"feather\": false" '{"audio": "x.wav", "output": "a.mp4", "options": {"no-feather": true}}'
mal "fps as text" "bad.jsonl:1: \"fps\" must be a whole number" '{"audio": "x.wav", "output": "a.mp4", "fps": "25"}'
mal "a bad size" "bad.jsonl:1: \"size\" must be WxH" '{"audio": "x.wav", "output": "a.mp4", "size": "big"}'
mal "two jobs, one output" "bad.jsonl:3: the output .*a.mp4 is also line 1's" '{"audio": "x.wav", "output": "a.mp4"}' '' '{"audio": "y.wav", "output": "a.mp4"}'
mal "not an MP4" "bad.jsonl:1: the output must be an .mp4 file" '{"audio": "x.wav", "output": "a.avi"}'
mal "a re-sync with eyes" "bad.jsonl:1: a re-sync keeps the footage's own eyes" '{"video": "v.avi", "audio": "x.wav", "output": "a.mp4", "options": {"eyes": "open"}}'
check "a malformed manifest runs nothing" "[ ! -e '$T/never' ] || [ -z \"\$(ls -A '$T/never')\" ]"
expect "a missing manifest" 2 "nothing.jsonl: cannot open the manifest" -- $SB run "$T/nothing.jsonl"
expect "run without a manifest" 2 "give the manifest" -- $SB run --workers 2
expect "an unknown command" 2 "unknown command 'go'" -- $SB go
expect "speechface-batch --version" 0 "^speechface-batch (speechface) [0-9]" -- $SB --version
expect "run --help" 0 "usage: speechface-batch run MANIFEST" -- $SB run --help
expect "a folder without --out-dir" 2 "is a folder: give the videos' folder with --out-dir" -- $SB run "$T/in"
# An output folder that cannot be written: refused before any job, named.
mkdir -p "$T/ro"; chmod 555 "$T/ro"
printf '{"audio": "%s", "output": "a.mp4"}\n' "$T/in/glue.wav" > "$T/ro.jsonl"; chmod 644 "$T/ro.jsonl"
as_user=()
# Root writes anywhere: check as root without the capability that lets it.
[ "$(id -u)" = 0 ] && as_user=(setpriv --bounding-set=-dac_override,-dac_read_search --)
expect "an output folder that is not writable" 2 "ro: the output folder is not writable" -- \
  "${as_user[@]}" $SB run "$T/ro.jsonl" --out-dir "$T/ro" --summary /dev/null
check "  ... and nothing was written in it" "[ -z \"\$(ls -A '$T/ro')\" ]"
: > "$T/afile"
expect "an output folder that is a file" 2 "afile/sub: cannot make the output folder" -- \
  $SB run "$T/ro.jsonl" --out-dir "$T/afile/sub"
# A folder of speech in one command.
mkdir -p "$T/folder"; cp "$T/in/glue.wav" "$T/folder/one.wav"; cp "$T/in/libri.wav" "$T/folder/two.wav"
cp "$T/in/notes.wav" "$T/folder/README.txt"
expect "a folder of speech files in one command" 0 "2 jobs: 2 done, 0 already done, 0 failed" -- \
  $SB run "$T/folder" --out-dir "$T/folder-out"
check "  ... each is speechface-render's video" \
  "[ \"\$(md5 '$T/folder-out/one.mp4')\" = \"\$(md5 '$T/ref/0.mp4')\" ] && [ -s '$T/folder-out/two.mp4' ]"
expect "manifest: a folder's jobs as a manifest" 0 "\"output\":\"$T/folder-out/two.mp4\"" -- \
  $SB manifest "$T/folder" --out-dir "$T/folder-out"
expect "submit --dry-run: the array's script" 0 "#SBATCH --array=0-1%1" -- \
  $SB submit --slurm "$T/folder" --out-dir "$T/folder-dry" --max-running 1 --dry-run --time 10:00

# --- a real one-node Slurm cluster ---
missing=$(slurm_have) || {
  echo "$pass passed, $fail failed (Slurm checks skipped: $missing is not installed; debian-packages.txt lists slurm-wlm and munge)"
  [ "$fail" = 0 ] && exit 77 || exit 1
}
[ "$(id -u)" = 0 ] || { echo "$pass passed, $fail failed (Slurm checks skipped: slurmd must run as root)"; [ "$fail" = 0 ] && exit 77 || exit 1; }
if slurm_start "$T/slurm"; then
  ok "a one-node Slurm cluster is up ($(sinfo -h -o '%P %D %t'))"
  out=$(timeout 900 $SB submit --slurm "$T/jobs.jsonl" --out-dir "$T/cluster" --tasks 5 --wait 2>&1); rc=$?
  [ "$rc" = 1 ] && grep -q "submitting 20 pending jobs of 20 as 5 array tasks" <<<"$out" &&
    ok "submit --slurm --wait: 5 tasks ran; a task with a bad job fails, so the array does (exit 1)" || bad "submit (exit $rc): $out"
  out=$($SB status "$T/jobs.jsonl" --out-dir "$T/cluster" --verify 2>&1)
  grep -q "20 jobs: 16 done (.* h of audio), 4 failed, 0 stale, 0 missing" <<<"$out" && errors_named "$out" &&
    ok "status after the cluster: 16 done, 4 failed, each error named" || bad "status after the cluster: $out"
  same_as_reference "$T/cluster" && ok "cluster: every good output is speechface-render's and the local run's, to the byte" ||
    bad "cluster outputs differ"
  check "cluster: every task wrote its summary" "[ \$(ls '$T'/.jobs.jsonl.batch/summary-*.json | wc -l) = 5 ]"
  expect "submit again: only the 4 failed jobs are pending" 0 "4 pending jobs of '$T/jobs.jsonl' in 4 tasks" -- \
    $SB submit --slurm "$T/jobs.jsonl" --out-dir "$T/cluster" --dry-run
  # The tasks run a snapshot of the pending jobs: read back, it is the same
  # 20 jobs (paths, models, options), so the records made from the manifest
  # prove its jobs done.
  $SB submit --slurm "$T/jobs.jsonl" --out-dir "$T/cluster" --force --dry-run >/dev/null 2>&1
  snap=$(ls -t "$T"/.jobs.jsonl.batch/pending-*.jsonl | head -1)
  expect "the submit's snapshot is the manifest's jobs: the records prove 16 done" 1 \
    "20 jobs: 16 done (.* h of audio), 4 failed, 0 stale, 0 missing" -- $SB status "$snap" --verify
  # A task cancelled mid-job: nothing half-written, and a resubmit completes.
  out=$($SB submit --slurm "$T/kill.jsonl" --out-dir "$T/ckill" --tasks 2 2>&1)
  jobid=$(grep -o '^[0-9][0-9]*$' <<<"$out" | head -1)
  for _ in $(seq 1 600); do [ -n "$(find "$T/ckill" -name '.*partial*' -size +10k 2>/dev/null)" ] && break; sleep 0.05; done
  partial_seen=$(find "$T/ckill" -name '.*partial*' | wc -l)
  [ -n "$jobid" ] && scancel "$jobid"
  for _ in $(seq 1 300); do [ -z "$(squeue -h -j "$jobid" 2>/dev/null)" ] && break; sleep 0.1; done
  sleep 1
  whole=1
  for f in "$T"/ckill/*.mp4; do
    [ -e "$f" ] || continue
    base=$(basename "$f" .mp4)
    [ "$(md5 "$f")" = "$(md5 "$T/ref/$base.mp4")" ] || whole=0
  done
  [ -n "$jobid" ] && [ "$partial_seen" -ge 1 ] && [ "$whole" = 1 ] && [ -z "$(find "$T/ckill" -name '.*partial*')" ] &&
    ok "scancel mid-job (array $jobid): no partial file left, no output that is not whole" ||
    bad "scancel (job '$jobid', partials seen $partial_seen, whole $whole): $out; $(ls -A "$T/ckill")"
  expect "status after the cancel: not all done" 1 "2 jobs: " -- $SB status "$T/kill.jsonl" --out-dir "$T/ckill"
  out=$(timeout 600 $SB submit --slurm "$T/kill.jsonl" --out-dir "$T/ckill" --wait 2>&1); rc=$?
  [ "$rc" = 0 ] && [ "$(md5 "$T/ckill/k1.mp4")" = "$(md5 "$T/ref/k1.mp4")" ] && [ "$(md5 "$T/ckill/k2.mp4")" = "$(md5 "$T/ref/k2.mp4")" ] &&
    ok "the resubmit completes: every output whole and speechface-render's" || bad "resubmit (exit $rc): $out"
  expect "status: all done" 0 "2 jobs: 2 done" -- $SB status "$T/kill.jsonl" --out-dir "$T/ckill" --verify
  expect "submit when all is done submits nothing" 0 "all 2 jobs are done: nothing to submit" -- \
    $SB submit --slurm "$T/kill.jsonl" --out-dir "$T/ckill"
else
  bad "the one-node Slurm cluster did not start"
fi
slurm_stop
check "the cluster's daemons are stopped" "[ \${#SLURM_PIDS[@]} = 0 ]"
echo "$pass passed, $fail failed"
[ "$fail" = 0 ]
