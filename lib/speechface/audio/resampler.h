// speechface: streaming band-limited resampling to the analysis rate.
//
// Kaiser-windowed sinc interpolation from a 2048-phase table: output sample m
// sits at input time m * in_rate / out_rate exactly (integer arithmetic, no
// drift), and needs `half_width()` input samples past that time. When
// downsampling, the cut-off is scaled to 0.94 of the output's Nyquist
// frequency, so nothing above it aliases into the mel bands.
#pragma once

#include <cstddef>
#include <vector>

namespace speechface {

class Resampler {
public:
  Resampler(int in_rate, int out_rate, int taps_per_side = 32);
  int in_rate() const { return in_; }
  int out_rate() const { return out_; }
  bool identity() const { return in_ == out_; }
  int half_width() const { return L_; }  // input samples of lookahead
  // Appends the output samples that the input seen so far determines.
  void push(const float *x, size_t n, std::vector<float> &out);
  // End of input: emits the rest (zeros past the end), up to
  // ceil(total_in * out_rate / in_rate) samples in all.
  void finish(std::vector<float> &out);
  void reset();

private:
  void emit(std::vector<float> &out, bool final_);
  int in_, out_, L_, phases_;
  std::vector<float> table_;   // phases_ x (2L) taps
  std::vector<float> buf_;     // input samples from index buf_start_
  long long buf_start_ = 0, total_in_ = 0, next_out_ = 0;
};

}  // namespace speechface
