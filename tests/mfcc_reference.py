#!/usr/bin/env python3
"""Independent reference MFCCs for test_mfcc.cpp.

A plain-Python implementation (double precision, a naive DFT, no FFT library)
of the conventions documented in lib/speechface/audio/mfcc.h: frames centred
on t_n = n / fps with zeros before the start, pre-emphasis inside the window,
Hamming window, |X|^2 / N power, HTK mel triangles with unit peak, natural log
floored at 1e-10, orthonormal DCT-II, sinusoidal lifter 22, c0 replaced by the
log mean-square energy. Run it to regenerate tests/data/mfcc_reference.txt:

    python3 tests/mfcc_reference.py > tests/data/mfcc_reference.txt
"""
import math

RATE, FPS, FRAMES = 16000, 25, 8
WIN_S, PRE, NMELS, FMIN, FMAX, NCEPS, LIFTER, FLOOR = 0.025, 0.97, 26, 20.0, 7600.0, 13, 22.0, 1e-10


def signal(n):
    """The test signal: two tones, a chirp and LCG noise; identical in test_mfcc.cpp."""
    out, state = [], 12345
    for i in range(n):
        t = i / RATE
        state = (1103515245 * state + 12345) % 2147483648
        noise = (state / 2147483648.0 - 0.5) * 0.05
        x = 0.3 * math.sin(2 * math.pi * 220 * t) + 0.2 * math.sin(2 * math.pi * 1375 * t)
        x += 0.1 * math.sin(2 * math.pi * (300 * t + 2000 * t * t)) + noise
        out.append(x * (0.2 + 0.8 * min(1.0, t / 0.15)))
    return out


def hz_to_mel(f):
    return 2595.0 * math.log10(1.0 + f / 700.0)


def mfcc_frame(window):
    n = len(window)
    frame = [window[i] - PRE * window[i - 1 if i > 0 else 0] for i in range(n)]
    energy = sum(v * v for v in frame) / n
    ham = [0.54 - 0.46 * math.cos(2 * math.pi * i / (n - 1)) for i in range(n)]
    x = [frame[i] * ham[i] for i in range(n)]
    nfft = 1
    while nfft < n:
        nfft *= 2
    power = []
    for k in range(nfft // 2 + 1):
        re = sum(x[i] * math.cos(2 * math.pi * k * i / nfft) for i in range(n))
        im = -sum(x[i] * math.sin(2 * math.pi * k * i / nfft) for i in range(n))
        power.append((re * re + im * im) / n)
    mlo, mhi = hz_to_mel(FMIN), hz_to_mel(FMAX)
    dm = (mhi - mlo) / (NMELS + 1)
    logmel = []
    for b in range(NMELS):
        left, centre, right = mlo + b * dm, mlo + (b + 1) * dm, mlo + (b + 2) * dm
        e = 0.0
        for k in range(nfft // 2 + 1):
            mel = hz_to_mel(k * RATE / nfft)
            if left < mel < right:
                e += power[k] * ((mel - left) / dm if mel <= centre else (right - mel) / dm)
        logmel.append(math.log(max(e, FLOOR)))
    ceps = []
    for c in range(NCEPS):
        scale = math.sqrt((1.0 if c == 0 else 2.0) / NMELS)
        v = scale * sum(logmel[b] * math.cos(math.pi * c * (b + 0.5) / NMELS) for b in range(NMELS))
        ceps.append(v * (1 + 0.5 * LIFTER * math.sin(math.pi * c / LIFTER)))
    ceps[0] = math.log(max(energy, FLOOR))
    return ceps


def main():
    win = round(WIN_S * RATE)
    half = win // 2
    total = int(RATE * (FRAMES + 1) / FPS)
    x = signal(total)
    print("# frame c0 .. c12  (rate %d, fps %d, window %d samples)" % (RATE, FPS, win))
    for f in range(FRAMES):
        centre = (f * RATE + FPS // 2) // FPS
        start = centre - half
        w = [x[start + i] if 0 <= start + i < total else 0.0 for i in range(win)]
        print(f, " ".join("%.6f" % v for v in mfcc_frame(w)))


if __name__ == "__main__":
    main()
