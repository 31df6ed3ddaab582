// speechface: lip-sync measures for real talking-head clips (speechface-eval,
// docs/quality.md "Real speech"). All series are per video frame.
#pragma once

#include <cstddef>
#include <vector>

#include "speechface/geometry/landmarks.h"

namespace speechface::lipsync {

// Pearson r of a[n] against b[n + lag] over the overlap, skipping frames where
// either is NaN; 0 when either is constant or fewer than 3 frames overlap.
double pearson(const std::vector<double> &a, const std::vector<double> &b, int lag = 0);

// Mouth openness of one 2N shape: the mean inner-lip gap (61-67, 62-66, 63-65
// for ibug68) over the outer eye-corner distance (36-45).
double openness(const float *shape, const LandmarkScheme &sch = ibug68());
double openness(const double *shape, const LandmarkScheme &sch = ibug68());

// x minus its centred moving average over `window` frames (odd; shrunk at the
// ends): what is left is the syllable-rate motion. NaN frames stay NaN and are
// left out of the averages.
std::vector<double> highpass(const std::vector<double> &x, int window = 9);

// The naive peer: RMS of the speech band-passed to 300-3000 Hz (two
// second-order sections) over a 40 ms window centred on each frame time
// t_n = n / fps.
std::vector<double> energy_envelope(const std::vector<float> &audio, int rate, double fps, size_t frames);

// Pauses from the audio. Levels are taken every 10 ms over 25 ms windows; a
// window is speech when it is above max(noise + 12 dB, peak - 30 dB), with
// noise the 10th and peak the 95th percentile of the clip's levels. A video
// frame is a pause when no speech window lies within `margin_s` of its time
// (the lips close after the voice stops and open before it starts). When the
// 95th percentile is less than 12 dB above the 10th the clip has no pause
// the audio can show, and no frame is a pause; when it is below -70 dBFS
// the clip is silent, and every frame is.
std::vector<bool> pause_frames(const std::vector<float> &audio, int rate, double fps, size_t frames,
                               double margin_s = 0.15);

// The lag in [-max_lag, max_lag] that maximises pearson(a, b, lag), and its r.
struct Lag { int lag = 0; double r = 0; };
Lag best_lag(const std::vector<double> &a, const std::vector<double> &b, int max_lag = 3);

// Standard deviation over the non-NaN values.
double stddev(const std::vector<double> &x);

// Bootstrap standard error of the mean of v (resampling its entries, a fixed
// seed so runs repeat).
double bootstrap_se(const std::vector<double> &v, int resamples = 2000);

}  // namespace speechface::lipsync
