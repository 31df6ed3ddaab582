#!/bin/bash
# Writes the virtual speaker's figures into README.md and docs/quality.md
# from a build's default model, so that they are never copied by hand:
# speechface-quality's table (the eight held-out sentences, each voice) goes
# into quality.md, and the README's sentence quotes two of its rows.
#
# usage: docs/readme-figures.sh [BUILD_DIR] [--check]
#   --check: change nothing; exit 1, with what differs, when the figures in
#   the two files are not this build's (the test readme-figures).
set -eu
B=${1:-build}
MODE=${2:-write}
S=$(cd "$(dirname "$0")/.." && pwd)
out=$("$B/tests/speechface-quality" --model "$B/models/default.sfm")
python3 - "$S" "$MODE" <<PY
import re, sys
src, mode = sys.argv[1], sys.argv[2]
out = """$out"""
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
stale = []
for path, (start, end, text) in blocks.items():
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
