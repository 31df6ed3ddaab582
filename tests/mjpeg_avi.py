#!/usr/bin/env python3
# Writes a minimal MJPEG AVI from JPEG files of any sizes (its header gives
# the first one's): footage whose frame size changes mid-stream, which
# GStreamer's muxers refuse to write. Used by tests/tools.sh.
# usage: mjpeg_avi.py OUT.avi A.jpg B.jpg ...
import struct, sys
out, files = sys.argv[1], sys.argv[2:]
frames = [open(f, 'rb').read() for f in files]
def sof(d):  # width, height of a baseline JPEG
    i = 2
    while i < len(d):
        m, l = d[i + 1], struct.unpack('>H', d[i + 2:i + 4])[0]
        if m in (0xC0, 0xC1, 0xC2):
            h, w = struct.unpack('>HH', d[i + 5:i + 9]); return w, h
        i += 2 + l
w, h = sof(frames[0])
def chunk(t, d): return t + struct.pack('<I', len(d)) + d + (b'\0' if len(d) % 2 else b'')
def lst(t, d): return b'LIST' + struct.pack('<I', len(d) + 4) + t + d
avih = struct.pack('<14I', 40000, 0, 0, 0x10, len(frames), 0, 1, 0, w, h, 0, 0, 0, 0)
strh = b'vidsMJPG' + struct.pack('<IHHIIIIIIIIhhhh', 0, 0, 0, 0, 1, 25, 0, len(frames), 0, 0xFFFFFFFF, 0, 0, 0, w, h)
strf = struct.pack('<IiiHH4sIiiII', 40, w, h, 1, 24, b'MJPG', w * h * 3, 0, 0, 0, 0)
hdrl = lst(b'hdrl', chunk(b'avih', avih) + lst(b'strl', chunk(b'strh', strh) + chunk(b'strf', strf)))
movi, idx, off = b'', b'', 4
for f in frames:
    c = chunk(b'00dc', f); idx += b'00dc' + struct.pack('<III', 0x10, off, len(f)); movi += c; off += len(c)
body = b'AVI ' + hdrl + lst(b'movi', movi) + chunk(b'idx1', idx)
open(out, 'wb').write(b'RIFF' + struct.pack('<I', len(body)) + body)
