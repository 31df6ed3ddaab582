// speechface tools: media input and output through GStreamer (the library
// itself never touches GStreamer).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "speechface/train/footage.h"

namespace media {

// The rate the tools analyse speech at: every input is resampled to it.
constexpr int kAnalysisRate = 16000;

// Decodes the audio track of any file GStreamer can read to mono float at
// `rate`. Throws speechface::Error naming the file when it cannot be read or
// has no audio track.
//
// When the file also has video, sample 0 is the time of its first frame (the
// frame OpenCV calls frame 0), whatever the container says about where each
// stream starts: speech that starts later than the picture is preceded by
// silence, speech before the first frame is cut. *start_s (if given) gets
// how far after the first frame the speech started (negative: before; 0
// without video).
std::vector<float> decode_audio(const std::string &path, int rate = kAnalysisRate, double *start_s = nullptr);

// What decode_audio's *start_s means to a user, or "" when the speech starts
// with the picture (within half a millisecond).
std::string speech_start_note(double start_s);

// Footage options for the tools: GStreamer decodes the speech at
// kAnalysisRate; what was found goes to stdout and a progress bar to stderr,
// unless quiet.
speechface::FootageOptions footage_options(bool quiet);

// Writes an MP4 (H.264 video, AAC audio) from RGB frames pushed one by one.
class Mp4Writer {
public:
  Mp4Writer(const std::string &path, int width, int height, int fps_n, int fps_d, const std::vector<float> &audio,
            int audio_rate);
  ~Mp4Writer();
  void push(const uint8_t *rgb);  // width * height * 3, the next frame at the nominal rate
  void push(const uint8_t *rgb, double t_s);  // ... at time t_s (variable frame rate)
  void finish();                  // waits until the file is complete; throws Error on failure

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

void init();  // gst_init once

}  // namespace media
