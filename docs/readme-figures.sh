#!/bin/bash
# Writes the virtual speaker's figures into README.md and docs/quality.md
# from a build's default model, so that they are never copied by hand:
# speechface-quality's table (the eight held-out sentences, each voice) goes
# into quality.md, and the README's sentence quotes two of its rows.
#
# usage: docs/readme-figures.sh [BUILD_DIR] [--check | --real DEV_DIR]
#   --check: change nothing; exit 1, with what differs, when the figures in
#   the two files are not this build's (the test readme-figures).
#   --real DEV_DIR: also the default model's figures on real voices, from
#   speechface-eval on the development set's held-out part (docs/quality.md,
#   "The development set and its split"; the set is not shipped, so no test
#   can run this; about 5 minutes).
set -eu
B=${1:-build}
MODE=${2:-write}
S=$(cd "$(dirname "$0")/.." && pwd)
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
"$B/tests/speechface-quality" --model "$B/models/default.sfm" > "$T/quality.txt"
REAL_ALL=""; REAL_GRID=""
if [ "$MODE" = "--real" ]; then
  DEV=${3:?--real needs the development set folder}
  for c in grid-brbk7n.mpg@brbk7n grid-lwbsza.mpg@lwbsza grid-sbia1a.mpg@sbia1a; do
    echo "$DEV/${c%@*} ${c#*@}" >> "$T/grid.txt"
  done
  cp "$T/grid.txt" "$T/all.txt"
  for c in mead-M024_surprised_010.mp4@M024 mead-W023_surprised_010.mp4@W023 vox-aud_681100216.mp4@v681100216 \
           vox-aud_741400104.mp4@v741400104 vox-input_00010.mp4@vi00010 vox-input_00098.mp4@vi00098 \
           address-en-5s.mp4@address presenter-en-7s.mp4@presenter-en; do
    echo "$DEV/${c%@*} ${c#*@}" >> "$T/all.txt"
  done
  "$B/tools/speechface-eval" --model "$B/models/default.sfm" --clips "$T/all.txt" --json "$T/all.json" --quiet >/dev/null
  "$B/tools/speechface-eval" --model "$B/models/default.sfm" --clips "$T/grid.txt" --json "$T/grid.json" --quiet >/dev/null
  REAL_ALL=$T/all.json; REAL_GRID=$T/grid.json
fi
python3 - "$S" "$MODE" "$REAL_ALL" "$REAL_GRID" "$T/quality.txt" <<'PY'
import re, sys
src, mode = sys.argv[1], sys.argv[2]
out = open(sys.argv[5]).read()
rows = {}
for line in out.splitlines():
    f = line.split()
    if len(f) >= 9 and f[0] in ("en-us", "en-us+f3", "en", "en+f4", "en-us+m3"):
        rows[f[0]] = f[2:9]  # r_open r_energy mouth_err psnr closed lag jitter
if len(rows) != 5:
    sys.exit("speechface-quality gave %d of the 5 voices' rows:\n%s" % (len(rows), out))
table = ["| voice | r_open | r_energy | mouth_err | psnr | closed | lag | jitter |",
         "| --- | --- | --- | --- | --- | --- | --- | --- |"]
for v in ("en-us", "en-us+f3", "en", "en+f4", "en-us+m3"):
    table.append("| %s | %s |" % (v + " (trained)" if v == "en-us" else v, " | ".join(rows[v])))
blocks = {
    src + "/docs/quality.md": ("<!-- figures: speechface-quality -->", "<!-- /figures -->", "\n" + "\n".join(table) + "\n"),
    src + "/README.md": ("<!-- figures: r_open -->", "<!-- /figures -->",
                         "r = %s for this voice, %s for the\ntraining voice" % (rows["en-us+f3"][0], rows["en-us"][0])),
}
if sys.argv[3]:
    import json
    def means(f):
        return {k: v for k, v in json.load(open(f))["speaker_means"].items()}
    a, g = means(sys.argv[3]), means(sys.argv[4])
    m = lambda d, k: d[k]["mean"]
    f2 = lambda x: "%.2f" % x
    f3 = lambda x: "%.3f" % x
    pc = lambda x: "%d %%" % round(100 * x)
    readme_real = ("On held-out GRID speakers (silence, a command, silence) the default\n"
                   "model's rendered mouth correlates with the real mouths at r %s (the target\n"
                   "is 0.75), and at %s at syllable rate, where the naive audio-energy envelope\n"
                   "reaches %s. On continuous speech it is near chance, as every system\n"
                   "measured is. The mouth is closed in %s of GRID's pauses and %s of all;\n"
                   "the target is 95 %%." % (f2(m(g, "pixels r0")), f2(m(g, "pixels r0_hp")),
                                           f2(m(g, "energy peer r0_hp")), pc(m(g, "pixels closed-in-silence")),
                                           pc(m(a, "pixels closed-in-silence"))))
    q_real = ("\n| | r0 | r0_hp | closed | s.d. ratio |\n| --- | --- | --- | --- | --- |\n"
              "| **default model, all 11 speakers** | **%s** ± %s | %s ± %s | %s ± %s | %s |\n"
              "| energy peer | %s | %s | | |\n| chance | %s | %s | | |\n"
              "| **default model, the 3 GRID speakers** | **%s** | **%s** | %s | %s |\n") % (
        f3(m(a, "pixels r0")), f3(a["pixels r0"]["se"]), f3(m(a, "pixels r0_hp")), f3(a["pixels r0_hp"]["se"]),
        f3(m(a, "pixels closed-in-silence")), f3(a["pixels closed-in-silence"]["se"]), f2(m(a, "pixels sd ratio")),
        f3(m(a, "energy peer r0")), f3(m(a, "energy peer r0_hp")),
        f3(m(a, "chance r0 (other clips' mouths)")), f3(m(a, "chance r0_hp")),
        f3(m(g, "pixels r0")), f3(m(g, "pixels r0_hp")), f3(m(g, "pixels closed-in-silence")), f2(m(g, "pixels sd ratio")))
    real_blocks = [(src + "/README.md", "<!-- figures: real voices -->", "<!-- /figures -->", readme_real),
                   (src + "/docs/quality.md", "<!-- figures: real voices -->", "<!-- /figures -->", q_real)]
else:
    real_blocks = []
stale = []
for path, start, end, text in [(p, a, b, t) for p, (a, b, t) in blocks.items()] + real_blocks:
    s = open(path).read()
    a = s.find(start)
    b = s.find(end, a + 1)
    if a < 0 or b < 0:
        sys.exit("%s: no %s ... %s block for the figures" % (path, start, end))
    have = s[a + len(start):b]
    if have == text:
        continue
    stale.append("%s has\n%s\nthis build gives\n%s" % (path, have.strip(), text.strip()))
    if mode != "--check":
        open(path, "w").write(s[:a + len(start)] + text + s[b:])
if stale and mode == "--check":
    sys.exit("the figures are stale (docs/readme-figures.sh BUILD_DIR writes them):\n" + "\n\n".join(stale))
print("figures %s" % ("current" if not stale else "written"))
PY
