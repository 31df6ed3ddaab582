#include "speechface/synth/shaping.h"

#include <algorithm>
#include <cmath>

#include "speechface/synth/synthesizer.h"

namespace speechface {

double Shaping::BandLevel::level(size_t slot, double decay, bool silent) {
  const double amp = ring[slot];
  peak = std::max(amp, peak * decay);
  return silent || !(peak > 0) ? 0.0 : amp / peak;
}

Shaping::Shaping(const Model &m, const SynthOptions &opt, double fps)
    : m_(m), rest_pose_(opt.rest_pose), energy_drive_(opt.energy_drive), quiet_rest_(opt.quiet_rest) {
  quiet_hold_ = std::min(kQuietRestRing - 1, int(std::lround(kQuietRestHoldS * fps)));
  // Frames wait at most 2 context + 1 in the speech pipeline.
  voice_band_.ring.assign(size_t(4 * m.speech.features.context + 8), 0.0f);
  drive_band_.ring.assign(voice_band_.ring.size(), 0.0f);
  band_decay_ = std::pow(10.0, -m.speech.features.level_decay_db_s / 20.0 / fps);
}

void Shaping::record(double band_rms, double drive_rms) {
  const size_t slot = size_t(band_frames_++ % long(voice_band_.ring.size()));
  voice_band_.ring[slot] = float(band_rms);
  drive_band_.ring[slot] = float(drive_rms);
}

void Shaping::begin(long frame, bool silent) {
  frame_ = frame;
  silent_ = silent;
  // quiet_rest: this frame's voice-band amplitude over its running peak;
  // energy_drive: the drive band's, likewise.
  level_ = drive_ = 0;
  if (energy_drive_ > 0 || quiet_rest_ > 0) {
    const size_t slot = size_t(frame % long(voice_band_.ring.size()));
    level_ = voice_band_.level(slot, band_decay_, silent);
    drive_ = drive_band_.level(slot, band_decay_, silent);
  }
  // quiet_rest: the share of its departure from the rest pose this frame
  // keeps, from the loudest level of the frame and the hold before it.
  keep_ = 1;
  if (!silent && quiet_rest_ > 0 && rest_pose_ && level_ < quiet_rest_) {
    double held = level_;
    for (long k = 1; k <= quiet_hold_ && k <= frame; ++k)
      held = std::max(held, double(level_hist_[size_t((frame - k) % kQuietRestRing)]));
    keep_ = float(std::min(1.0, held / quiet_rest_));
  }
}

void Shaping::apply(size_t node, float *cp) const {
  const VecF &rest = m_.nodes[node].rest_c;
  const int nc = m_.nodes[node].n_c();
  if (rests(node))  // the rest pose; smoothing eases in and out
    std::copy_n(rest.data(), nc, cp);
  const VecF &open = m_.derived[node].open_dir;
  if (!silent_ && drive_ > 0 && energy_drive_ > 0 && open.size() == nc)
    Eigen::Map<VecF>(cp, nc) += float(energy_drive_ * drive_) * open;
  if (keep_ < 1 && rest.size() == nc) {
    Eigen::Map<VecF> c(cp, nc);
    c = rest + keep_ * (c - rest);
  }
}

bool Shaping::rests(size_t node) const {
  return silent_ && rest_pose_ && m_.nodes[node].rest_c.size() == m_.nodes[node].n_c();
}

void Shaping::end() { level_hist_[size_t(frame_ % kQuietRestRing)] = float(silent_ ? 0.0 : level_); }

void Shaping::reset() {
  band_frames_ = 0;
  voice_band_.peak = drive_band_.peak = 0;
  std::fill(std::begin(level_hist_), std::end(level_hist_), 0.0f);
}

}  // namespace speechface
