#!/bin/bash
# libspeechface as another C++ program uses it (docs/library.md): the build
# installed into a scratch DESTDIR, docs/examples/speak.cpp compiled from the
# installed headers and pkg-config file alone, linked against the installed
# shared library, and run on a WAV with the installed default model.
# Arguments: BUILD_DIR SOURCE_DIR. Prints "N passed, M failed".
set -u
B=$1 S=$2
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
pass=0; fail=0
ok() { pass=$((pass + 1)); echo "ok   $1"; }
bad() { fail=$((fail + 1)); echo "FAIL $1"; }
check() { if eval "$2"; then ok "$1"; else bad "$1"; fi; }
R=$T/root
if timeout 300 meson install -C "$B" --no-rebuild --destdir "$R" >"$T/install.log" 2>&1; then
  ok "meson install into a DESTDIR"
else
  bad "meson install into a DESTDIR: $(tail -5 "$T/install.log")"
  echo "$pass passed, $fail failed"; exit 1
fi
prefix=$(meson introspect "$B" --buildoptions | python3 -c '
import json, sys
o = {x["name"]: x["value"] for x in json.load(sys.stdin)}
print(o["prefix"], o["libdir"], o["includedir"], o["datadir"])')
read -r P LIBDIR INCDIR DATADIR <<<"$prefix"
case "$LIBDIR" in /*) ;; *) LIBDIR=$P/$LIBDIR ;; esac
case "$INCDIR" in /*) ;; *) INCDIR=$P/$INCDIR ;; esac
case "$DATADIR" in /*) ;; *) DATADIR=$P/$DATADIR ;; esac
lib=$R$LIBDIR
check "the shared library is installed with its soname" \
  "[ -f '$lib/libspeechface.so.0.1.0' ] && [ -L '$lib/libspeechface.so.0' ] && [ -L '$lib/libspeechface.so' ] &&
   readelf -d '$lib/libspeechface.so.0.1.0' | grep -q 'SONAME.*\[libspeechface.so.0\]'"
check "the public headers are under include/speechface/" \
  "[ -f '$R$INCDIR/speechface/synth/synthesizer.h' ] && [ -f '$R$INCDIR/speechface/model/model.h' ] &&
   [ -f '$R$INCDIR/speechface/synth/synth_options.h' ] && [ ! -e '$R$INCDIR/speechface/detect' ]"
check "a pkg-config file" "[ -f '$lib/pkgconfig/speechface.pc' ]"
# The installed .pc file with its prefix moved into the DESTDIR, as for any
# relocated install (--define-variable would move eigen3's too).
mkdir -p "$T/pc"
sed "s|^prefix=.*|prefix=$R$P|" "$lib/pkgconfig/speechface.pc" >"$T/pc/speechface.pc"
export PKG_CONFIG_PATH=$T/pc
flags=$(pkg-config --cflags --libs speechface 2>&1) && ok "pkg-config speechface: $flags" || bad "pkg-config speechface: $flags"
# Nothing of the source or build tree on the compiler's paths: the installed files alone.
if timeout 300 c++ -std=c++17 -O1 "$S/docs/examples/speak.cpp" -o "$T/speak" $flags >"$T/cc.log" 2>&1; then
  ok "docs/examples/speak.cpp builds from the installed files"
else
  bad "docs/examples/speak.cpp builds from the installed files: $(head -c 600 "$T/cc.log")"
  echo "$pass passed, $fail failed"; exit 1
fi
check "it links the installed shared library" "readelf -d '$T/speak' | grep -q 'NEEDED.*\[libspeechface.so.0\]'"
check "it finds that library, not one from the build tree" \
  "LD_LIBRARY_PATH='$lib' ldd '$T/speak' | grep 'libspeechface.so.0' | grep -q '$lib'"
# Three seconds of a real man reading (pocketsphinx's test data, one of the
# project's packages), 16-bit PCM at 16 kHz.
wav=/usr/share/pocketsphinx/test/data/librivox/sense_and_sensibility_01_austen_64kb-0880.wav
mkdir -p "$T/frames"
out=$(cd "$T" && LD_LIBRARY_PATH=$lib SPEECHFACE_MODEL= timeout 120 ./speak "$wav" frames "$R$DATADIR/speechface/default.sfm" 2>&1)
rc=$?
[ $rc = 0 ] && ok "speak renders: $out" || bad "speak renders (exit $rc): $out"
samples=$(python3 -c "import wave; print(wave.open('$wav').getnframes())")
want=$(( (samples * 25 + 15999) / 16000 ))  # a frame per started 40 ms of speech
got=$(ls "$T/frames" | grep -c '\.ppm$')
check "one frame per started frame period: $got of $want" "[ '$got' = '$want' ]"
# The default model's frame size, as the library says it (320x320 today).
size=$(grep -o '[0-9]*x[0-9]* at' <<<"$out" | cut -d' ' -f1); w=${size%x*}; h=${size#*x}
hdr="P6 $w $h 255 "
check "each frame is a ${w}x${h} RGB picture" \
  "[ -n '$size' ] && [ \"\$(head -c ${#hdr} '$T/frames/000000.ppm' | tr '\n' ' ')\" = '$hdr' ] &&
   [ \$(stat -c %s '$T/frames/000000.ppm') = \$(( ${#hdr} + w * h * 3 )) ]"
distinct=$(md5sum "$T"/frames/*.ppm | cut -d' ' -f1 | sort -u | wc -l)
check "the face moves with the speech: $distinct distinct frames of $got" "[ '$distinct' -ge \$(( got / 2 )) ]"
expect_err=$(cd "$T" && LD_LIBRARY_PATH=$lib timeout 60 ./speak /nonexistent.wav frames 2>&1); rc=$?
check "a missing WAV is one clear error (exit $rc: $expect_err)" "[ $rc = 1 ] && grep -q 'nonexistent.wav: cannot open' <<<\"\$expect_err\""
echo "$pass passed, $fail failed"
[ $fail = 0 ]
