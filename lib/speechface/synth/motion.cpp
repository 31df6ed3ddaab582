#include "speechface/synth/motion.h"

#include <algorithm>
#include <cmath>

#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/synth/synthesizer.h"

namespace speechface {

template <class T>
static void features_of(const T *s, const LandmarkScheme &sch, float f[SharedMotion::kFeatures]) {
  f[0] = float(lipsync::openness(s, sch));
  f[1] = NAN;
  if (sch.mouth_left < 0 || sch.mouth_right < 0) return;
  const double ex = double(s[2 * sch.eye_outer_left]) - double(s[2 * sch.eye_outer_right]);
  const double ey = double(s[2 * sch.eye_outer_left + 1]) - double(s[2 * sch.eye_outer_right + 1]);
  const double eye = std::hypot(ex, ey);
  const double mx = double(s[2 * sch.mouth_left]) - double(s[2 * sch.mouth_right]);
  const double my = double(s[2 * sch.mouth_left + 1]) - double(s[2 * sch.mouth_right + 1]);
  if (eye > 0) f[1] = float(std::hypot(mx, my) / eye);
}
void motion_features(const float *s, const LandmarkScheme &sch, float f[SharedMotion::kFeatures]) { features_of(s, sch, f); }
void motion_features(const double *s, const LandmarkScheme &sch, float f[SharedMotion::kFeatures]) { features_of(s, sch, f); }

Model motion_stage(const Model &full) {
  Model s;
  s.meta["role"] = "shared motion stage";
  for (const char *k : {"generator", "summary", "recipe"})
    if (full.meta.count(k)) s.meta[k] = full.meta.at(k);
  s.scheme_name = full.scheme_name;
  s.fps_n = full.fps_n;
  s.fps_d = full.fps_d;
  s.smoothing = full.smoothing;
  s.speech = full.speech;
  // A 64-pixel frame: the pose scaled with it (the features are ratios).
  const double k = 64.0 / std::max(full.frame_width, full.frame_height);
  s.frame_width = std::max(16, int(std::lround(full.frame_width * k)));
  s.frame_height = std::max(16, int(std::lround(full.frame_height * k)));
  s.pose = full.pose;
  s.pose.a *= k; s.pose.b *= k; s.pose.tx *= k; s.pose.ty *= k;
  s.plate.width = s.frame_width;
  s.plate.height = s.frame_height;
  s.plate.rgb.assign(size_t(s.frame_width) * s.frame_height * 3, 128);
  for (const NodeModel &n : full.nodes) {
    NodeModel c;
    c.name = n.name; c.parent = n.parent; c.points = n.points;
    c.px_per_unit = n.px_per_unit * 0.05;
    c.frame = make_texture_frame(n.shape.mean.cast<double>(), c.px_per_unit, 1, 0.0f);
    c.frame.prepare();
    c.photometric = n.photometric;
    std::copy_n(n.tex_mean, 3, c.tex_mean);
    std::copy_n(n.tex_sd, 3, c.tex_sd);
    c.shape = n.shape;
    const int S = c.frame.samples();
    c.texture.mean = VecF::Zero(3 * S);
    c.texture.P = MatF::Zero(3 * S, n.n_tex());
    c.texture.lambda = n.texture.lambda;
    c.texture.total_variance = n.texture.total_variance;
    c.ws = n.ws; c.combined = n.combined; c.wc = n.wc;
    c.clusters = n.clusters;
    c.rest_c = n.rest_c;
    s.nodes.push_back(std::move(c));
  }
  s.prepare();
  return s;
}

// The stage's options: the product's defaults, which the quantiles were
// measured with, and the caller's silence gate.
static SynthOptions stage_options(const SynthOptions *user) {
  SynthOptions o;
  o.texture = MouthTexture::Pca;
  o.eyes = Eyes::Open;
  o.reuse_frames = false;
  if (user) {
    o.gate_db = user->gate_db;
    o.noise_margin_db = user->noise_margin_db;
    o.speech_hold_s = user->speech_hold_s;
    o.vad = user->vad;
  }
  return o;
}

std::vector<float> stage_features(std::shared_ptr<const Model> stage, const std::vector<float> &audio, int rate,
                                  int fps_n, int fps_d, long frames) {
  const LandmarkScheme &sch = stage->scheme();
  Synthesizer syn(stage, stage_options(nullptr), rate, fps_n, fps_d);
  syn.push(audio.data(), audio.size());
  syn.finish();
  std::vector<float> out;
  out.reserve(size_t(frames) * SharedMotion::kFeatures);
  FrameInfo info;
  float f[SharedMotion::kFeatures];
  for (long n = 0; n < frames; ++n) {
    if (syn.frames_ready() > 0) {
      syn.skip(&info);
      motion_features(info.landmarks.data(), sch, f);
    } else {
      std::fill_n(f, SharedMotion::kFeatures, NAN);  // past the speech's end
    }
    out.insert(out.end(), f, f + SharedMotion::kFeatures);
  }
  return out;
}

std::vector<float> quantiles(std::vector<float> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](float x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) throw Error("shared motion: no frame with a mouth to measure");
  std::sort(v.begin(), v.end());
  std::vector<float> q(SharedMotion::kQuantiles);
  for (int i = 0; i < SharedMotion::kQuantiles; ++i) {
    const double at = double(i) / (SharedMotion::kQuantiles - 1) * double(v.size() - 1);
    const size_t lo = size_t(at);
    const size_t hi = std::min(lo + 1, v.size() - 1);
    q[size_t(i)] = float(v[lo] + (at - double(lo)) * (v[hi] - v[lo]));
  }
  return q;
}

float map_quantile(const float *from, const float *to, float x) {
  const int Q = SharedMotion::kQuantiles;
  if (!(x > from[0])) {  // at or below the lowest (or NaN): the lowest, or the mean of its tie
    int hi = 0;
    while (hi + 1 < Q && from[hi + 1] <= from[0]) ++hi;
    if (!(x >= from[0]) || hi == 0) return to[0];
    double s = 0;
    for (int i = 0; i <= hi; ++i) s += to[i];
    return float(s / (hi + 1));
  }
  if (x >= from[Q - 1]) {
    int lo = Q - 1;
    while (lo > 0 && from[lo - 1] >= from[Q - 1]) --lo;
    if (x > from[Q - 1] || lo == Q - 1) return to[Q - 1];
    double s = 0;
    for (int i = lo; i < Q; ++i) s += to[i];
    return float(s / (Q - lo));
  }
  const float *lo = std::lower_bound(from, from + Q, x);
  const float *hi = std::upper_bound(from, from + Q, x);
  if (hi - lo > 0) {  // x ties a run of quantiles: the middle of their span
    double s = 0;
    for (const float *p = lo; p < hi; ++p) s += to[p - from];
    return float(s / double(hi - lo));
  }
  const long i = long(lo - from);  // from[i - 1] < x < from[i]
  const float t = (x - from[i - 1]) / (from[i] - from[i - 1]);
  return to[i - 1] + t * (to[i] - to[i - 1]);
}

VoiceMatch::VoiceMatch(int dims, double fps) : m_(size_t(std::max(dims, 1)), 0.0) {
  decay_ = 6.0 / fps * std::log(10.0) / 10.0;  // the peak falls 6 dB a second, in c0's units (ln power)
}

bool VoiceMatch::add(const float *f, bool voiced, double f0_hz) {
  peak_ = std::max(peak_ - decay_, double(f[0]));
  if (!voiced || double(f[0]) < peak_ - kGateDb * std::log(10.0) / 10.0) return false;
  ++n_;
  const double a = 1.0 / double(std::min<long>(n_, kWindow));
  for (size_t i = 0; i < m_.size(); ++i) m_[i] += a * (double(f[i]) - m_[i]);
  if (f0_hz > 0) {
    ++np_;
    lp_ += (std::log2(f0_hz) - lp_) / double(std::min<long>(np_, kWindow));
  }
  return true;
}

double VoiceMatch::pitch_semitones(double own_hz) const {
  if (np_ < kPitchFrames || !(own_hz > 0)) return NAN;
  return std::abs(12.0 * (lp_ - std::log2(own_hz)));
}

double VoiceMatch::pitch_own_share(double st) {
  if (!(st > kPitchOwnBelow)) return 1.0;  // also NaN: too little heard to tell
  return st >= kPitchOtherAbove ? 0.0 : (kPitchOtherAbove - st) / (kPitchOtherAbove - kPitchOwnBelow);
}

double VoiceMatch::distance(const VecF &mean, const VecF &sd) const {
  if (n_ == 0 || m_.size() < 2) return INFINITY;
  double d = 0;
  for (size_t i = 1; i < m_.size(); ++i) {
    const double z = (m_[i] - double(mean(Eigen::Index(i)))) / double(sd(Eigen::Index(i)));
    d += z * z;
  }
  return d / double(m_.size() - 1);
}

double VoiceMatch::own_share(double d, double ref) {
  const double lo = kOwnBelow * ref, hi = kOtherAbove * ref;
  if (!(d < hi)) return 0.0;
  return d <= lo ? 1.0 : (hi - d) / (hi - lo);
}

void VoiceMatch::reset() {
  std::fill(m_.begin(), m_.end(), 0.0);
  n_ = 0;
  lp_ = 0;
  np_ = 0;
  peak_ = -1e30;
}

// The output's frame rate: the caller's, or the model's where it gives none.
static double output_fps(const Model &m, int fps_n, int fps_d) {
  return double(fps_n > 0 ? fps_n : m.fps_n) / (fps_d > 0 ? fps_d : m.fps_d);
}

MotionStage::MotionStage(const Model &m, const SynthOptions &opt, int rate, int fps_n, int fps_d)
    : m_(m), voice_range_(opt.motion_range == MotionRange::Voice),
      pitch_(m.shared.voice_pitch_hz > 0 && opt.shared_motion < 0),
      voice_(m.speech.frame_dim(), output_fps(m, fps_n, fps_d)),
      step_(1.0 / (kShareRampS * output_fps(m, fps_n, fps_d))) {
  if (m.shared.empty()) throw Error("the model has no shared motion stage");
  syn_ = std::make_unique<Synthesizer>(m.shared.stage, stage_options(&opt), rate, fps_n, fps_d);
  info_ = std::make_unique<FrameInfo>();
  info_->landmarks.reserve(size_t(2 * m.scheme().n_points));
  info_->cluster.reserve(m.shared.stage->nodes.size());
}

MotionStage::~MotionStage() = default;

void MotionStage::push(const float *samples, size_t n) { syn_->push(samples, n); }
void MotionStage::finish() { syn_->finish(); }
void MotionStage::reset() {
  syn_->reset();
  voice_.reset();
  own_ = 1.0;
}

double MotionStage::next_own_share() {
  own_ = std::clamp(own_share(), own_ - step_, own_ + step_);
  return own_;
}

double MotionStage::own_share() const {
  const long n = std::min<long>(voice_.frames(), VoiceMatch::kWindow);
  if (n == 0) return 1.0;  // nothing heard yet: nothing to tell
  const double spectrum =
      VoiceMatch::own_share(voice_.distance(m_.shared.voice_mean, m_.shared.voice_sd), m_.shared.voice_ref(n - 1));
  if (!pitch_) return spectrum;
  return std::min(spectrum, VoiceMatch::pitch_own_share(voice_.pitch_semitones(m_.shared.voice_pitch_hz)));
}
long MotionStage::frames_available() { return syn_->next_frame() + syn_->frames_ready(); }
long long MotionStage::latency_samples() const { return syn_->latency_samples(); }

void MotionStage::next(float target[SharedMotion::kFeatures]) {
  syn_->skip(info_.get());
  float f[SharedMotion::kFeatures];
  motion_features(info_->landmarks.data(), m_.shared.stage->scheme(), f);
  for (int k = 0; k < SharedMotion::kFeatures; ++k) {
    const size_t at = size_t(k) * SharedMotion::kQuantiles;
    if (voice_range_) {  // the closed mouth's openness (the 5th percentile), the median width
      const size_t ref = at + (k == 0 ? 3 : SharedMotion::kQuantiles / 2);
      target[k] = std::isfinite(f[k]) ? f[k] - m_.shared.q_stage[ref] + m_.shared.q_own[ref] : m_.shared.q_own[ref];
    } else {
      target[k] = map_quantile(&m_.shared.q_stage[at], &m_.shared.q_own[at], f[k]);
    }
  }
}

}  // namespace speechface
