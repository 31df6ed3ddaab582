#include "speechface/synth/synthesizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>


#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/options.h"

namespace speechface {

struct Synthesizer::NodeState {
  std::unique_ptr<NodeEstimator> est;  // eqs. (8)-(11)
  int nc = 0;
  // Ring of raw (unsmoothed) estimates by frame index.
  std::vector<float> ring;
  std::vector<int> ring_cluster;
  std::vector<float> ring_own;  // the motion's own share (1 - shared_motion's w) by frame, shared_motion = -1
  std::vector<char> ring_rest;  // whether the frame shows the rest pose (silent, rest_pose)
  long cap = 0;
  VecF c, x;  // the frame's smoothed c and its shape x (eq. 1)
};

Synthesizer::Synthesizer(std::shared_ptr<const Model> model, const SynthOptions &opt, int sample_rate, int fps_n,
                         int fps_d)
    : model_(std::move(model)), opt_(opt), rate_(sample_rate) {
  if (!model_) throw Error("synthesizer: no model");
  opt_.validate();  // the ranges of synth_option_table()
  const Model &m = *model_;
  fps_n_ = fps_n > 0 ? fps_n : m.fps_n;
  fps_d_ = fps_d > 0 ? fps_d : m.fps_d;
  w_ = opt_.width > 0 ? opt_.width : m.frame_width;
  h_ = opt_.height > 0 ? opt_.height : m.frame_height;
  if (w_ < kMinFrameSide || h_ < kMinFrameSide || w_ > kMaxFrameSide || h_ > kMaxFrameSide)
    throw Error("output size " + std::to_string(w_) + "x" + std::to_string(h_) + " is outside " +
                std::to_string(kMinFrameSide) + ".." + std::to_string(kMaxFrameSide));
  set_smoothing(opt_.smoothing);
  const double fps = double(fps_n_) / fps_d_;
  ff_ = std::make_unique<FrameFeatures>(m.speech.features.mfcc, rate_, fps_n_, fps_d_);
  FeatureOptions features = m.speech.features;
  if (opt_.gate_db >= 0) features.gate_db = opt_.gate_db;
  if (opt_.noise_margin_db >= 0) features.noise_margin_db = opt_.noise_margin_db;
  if (opt_.speech_hold_s >= 0) features.speech_hold_s = opt_.speech_hold_s;
  if (opt_.vad >= 0) features.vad = opt_.vad;
  ff_->set_voice_activity(features.gating_vad());
  sp_ = std::make_unique<SpeechPipeline>(features, m.speech.feat_mean, m.speech.feat_sd, m.speech.speech_level,
                                         fps, &m.speech.pca);
  mfcc_.resize(size_t(m.speech.frame_dim()));
  ff_->set_drive_low_hz(opt_.drive_low_hz);
  shaping_ = std::make_unique<Shaping>(m, opt_, fps);
  if (opt_.shared_motion != 0 && !m.shared.empty()) {
    stage_ = std::make_unique<MotionStage>(m, opt_, rate_, fps_n_, fps_d_);
    ff_->set_pitch(stage_->hears_pitch());
  }
  a_.resize(size_t(m.speech.input_dim()));
  s_.resize(size_t(m.speech.n_s()));
  const LandmarkScheme &sch = m.scheme();
  nodes_.resize(m.nodes.size());
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const NodeModel &node = m.nodes[ni];
    NodeState &st = nodes_[ni];
    st.est = std::make_unique<NodeEstimator>(m, ni, opt_);
    st.nc = node.n_c();
    st.c.resize(st.nc);
    st.x.resize(node.shape.mean.size());
    st.cap = 64;
    st.ring.assign(size_t(st.cap) * st.nc, 0.0f);
    st.ring_cluster.assign(size_t(st.cap), 0);
    st.ring_own.assign(size_t(st.cap), 1.0f);
    st.ring_rest.assign(size_t(st.cap), 0);
    node_c_.push_back(&st.c);
    const bool frames = ni > 0 && opt_.texture == MouthTexture::Frames && node.frames.count > 0;
    frames_on_.push_back(frames);
    choosers_.push_back(frames ? std::make_unique<FrameChooser>(node) : nullptr);
  }
  choice_.assign(m.nodes.size(), FrameChoice{});
  std::vector<int> root_local(size_t(sch.n_points), -1);
  for (size_t k = 0; k < m.nodes[0].points.size(); ++k) root_local[size_t(m.nodes[0].points[k])] = int(k);
  eyes_ = std::make_unique<EyeAnimator>(m, opt_, root_local, fps_n_, fps_d_);
  renderer_ = std::make_unique<Renderer>(m, opt_, w_, h_, root_local, frames_on_);
  shape_.resize(size_t(2 * sch.n_points));
  img_shape_.resize(size_t(2 * sch.n_points));
  size_t key = img_shape_.size() + 1 + 3 * nodes_.size();
  for (const NodeState &st : nodes_) key += size_t(st.nc);
  key_.assign(key, 0.0f);
  last_key_ = held_key_ = key_;
  if (opt_.reuse_frames) held_.assign(renderer_->plate().size(), 0);
}

Synthesizer::~Synthesizer() = default;

void Synthesizer::set_smoothing(int frames) {
  int w = frames > 0 ? frames : model_->smoothing;
  if (w < 1 || w > 25) throw Error("smoothing window " + std::to_string(w) + " is outside 1..25 frames");
  if (w % 2 == 0) ++w;  // centred windows are odd
  half_ = w / 2;
}

long long Synthesizer::latency_samples() const {
  // MFCC half window + feature context + smoothing half-window, in samples.
  const double frame = double(rate_) * fps_d_ / fps_n_;
  const long long own = ff_->lookahead_samples() + (long long)std::ceil((model_->speech.features.context + half_) * frame);
  return stage_ ? std::max(own, stage_->latency_samples()) : own;
}

double Synthesizer::latency_seconds() const { return double(latency_samples()) / rate_; }

size_t Synthesizer::push(const float *samples, size_t n) {
  const size_t fixed = ff_->push(samples, n);
  if (stage_) stage_->push(samples, n);
  pump();
  return fixed;
}

void Synthesizer::finish() {
  if (stage_) stage_->finish();
  ff_->finish();
  pump();
  sp_->finish();
  finished_ = true;
  pump();
}

const VecF &Synthesizer::appearance(size_t node) const { return nodes_.at(node).c; }

const FrameChoice &Synthesizer::frame_choice(size_t node) const { return choice_.at(node); }

void Synthesizer::pump() {
  for (;;) {
    while (sp_->ready() > 0) {
      const bool silent = sp_->pull(a_.data(), s_.data());
      shaping_->begin(estimated_, silent);
      // Whose voice, as heard up to this frame (not the whole stream's, when it all came at once).
      const float own = stage_ ? float(stage_->next_own_share()) : 1.0f;
      for (size_t ni = 0; ni < nodes_.size(); ++ni) {
        NodeState &st = nodes_[ni];
        if (estimated_ - rendered_ + half_ + 1 >= st.cap) {
          // Grow the ring (only when the caller lets frames pile up).
          const long ncap = st.cap * 2;
          std::vector<float> nr(static_cast<size_t>(ncap) * st.nc);
          std::vector<int> ncl(static_cast<size_t>(ncap));
          std::vector<float> nown(static_cast<size_t>(ncap), 1.0f);
          std::vector<char> nrest(static_cast<size_t>(ncap), 0);
          for (long f = std::max(0L, rendered_ - half_ - 1); f < estimated_; ++f) {
            std::copy_n(&st.ring[size_t(f % st.cap) * st.nc], st.nc, &nr[size_t(f % ncap) * st.nc]);
            ncl[size_t(f % ncap)] = st.ring_cluster[size_t(f % st.cap)];
            nown[size_t(f % ncap)] = st.ring_own[size_t(f % st.cap)];
            nrest[size_t(f % ncap)] = st.ring_rest[size_t(f % st.cap)];
          }
          st.ring.swap(nr);
          st.ring_cluster.swap(ncl);
          st.ring_own.swap(nown);
          st.ring_rest.swap(nrest);
          st.cap = ncap;
        }
        const size_t slot = size_t(estimated_ % st.cap);
        float *c = &st.ring[slot * st.nc];
        st.ring_cluster[slot] = st.est->estimate(s_.data(), c);
        st.ring_rest[slot] = shaping_->rests(ni);
        st.ring_own[slot] = own;
        shaping_->apply(ni, c);  // rest pose, energy drive, quiet rest
      }
      shaping_->end();
      ++estimated_;
    }
    if (ff_->frames_ready() <= 0) break;
    ff_->pull(mfcc_.data());
    if (stage_) stage_->hear(mfcc_.data(), ff_->voiced(), ff_->pitch_hz());  // whose voice (VoiceMatch)
    shaping_->record(ff_->band_rms(), ff_->drive_rms());
    sp_->push(mfcc_.data(), ff_->voiced());
  }
}

int Synthesizer::frames_ready() {
  long avail = finished_ ? estimated_ : estimated_ - half_;
  if (stage_) avail = std::min(avail, stage_->frames_available());
  return int(std::max(0L, avail - rendered_));
}

void Synthesizer::shape_for(long n, FrameInfo *info) {
  const Model &m = *model_;
  // Local averaging (section 4.5) of c over the window; x and g are linear in c
  // (eqs. (1)-(2)), so this equals averaging the synthesised x and g.
  const long lo = std::max(0L, n - half_), hi = std::min(estimated_ - 1, n + half_);
  for (size_t ni = 0; ni < nodes_.size(); ++ni) {
    NodeState &st = nodes_[ni];
    st.c.setZero();
    for (long f = lo; f <= hi; ++f) st.c += Eigen::Map<const VecF>(&st.ring[size_t(f % st.cap) * st.nc], st.nc);
    st.c /= float(hi - lo + 1);
  }
  // Motion from any voice (synth/motion.h): c += w Dm (f* - f(c)), f(c) = f0 + G c.
  if (stage_) {
    stage_->next(target_);
    const float w = opt_.shared_motion >= 0 ? float(opt_.shared_motion)
                                            : 1.0f - nodes_[0].ring_own[size_t(n % nodes_[0].cap)];
    shared_w_ = w;
    for (size_t ni = 0; ni < nodes_.size(); ++ni) {
      const Model::Derived &d = m.derived[ni];
      if (d.motion_D.size() == 0) continue;
      Eigen::Matrix<float, SharedMotion::kFeatures, 1> df;
      df.noalias() = d.motion_G * nodes_[ni].c;
      for (int k = 0; k < SharedMotion::kFeatures; ++k) df(k) = w * (target_[k] - d.motion_f0(k) - df(k));
      nodes_[ni].c.noalias() += d.motion_D * df;
    }
  }
  for (size_t ni = 0; ni < nodes_.size(); ++ni) {
    NodeState &st = nodes_[ni];
    const NodeModel &node = m.nodes[ni];
    st.x = node.shape.mean;
    st.x.noalias() += m.derived[ni].Ax * st.c;  // eq. (1)
    if (choosers_[ni]) choice_[ni] = choosers_[ni]->next(st.c);  // texture=frames
  }
  // Top-down: the root's shape, with each child's points substituted (section 5).
  const NodeModel &root = m.nodes[0];
  for (size_t k = 0; k < root.points.size(); ++k) {
    shape_[2 * size_t(root.points[k])] = nodes_[0].x(Eigen::Index(2 * k));
    shape_[2 * size_t(root.points[k]) + 1] = nodes_[0].x(Eigen::Index(2 * k + 1));
  }
  if (opt_.mouth_node)
    for (size_t ni = 1; ni < nodes_.size(); ++ni) {
      const NodeModel &node = m.nodes[ni];
      for (size_t k = 0; k < node.points.size(); ++k) {
        shape_[2 * size_t(node.points[k])] = nodes_[ni].x(Eigen::Index(2 * k));
        shape_[2 * size_t(node.points[k]) + 1] = nodes_[ni].x(Eigen::Index(2 * k + 1));
      }
    }
  blink_ = eyes_->place(n, shape_.data());
  const Similarity &p = m.pose;
  const float scale = renderer_->scale(), ox = renderer_->offset_x(), oy = renderer_->offset_y();
  for (size_t k = 0; k < shape_.size() / 2; ++k) {
    const float x = shape_[2 * k], y = shape_[2 * k + 1];
    img_shape_[2 * k] = float((p.a * x - p.b * y + p.tx) * scale) + ox;
    img_shape_[2 * k + 1] = float((p.b * x + p.a * y + p.ty) * scale) + oy;
  }
  if (!info) return;
  info->index = n;
  info->landmarks.assign(img_shape_.begin(), img_shape_.end());
  eyes_->shut(blink_, info->landmarks);  // what the viewer sees of a blink
  info->cluster.resize(nodes_.size());
  for (size_t ni = 0; ni < nodes_.size(); ++ni) info->cluster[ni] = nodes_[ni].ring_cluster[size_t(n % nodes_[ni].cap)];
  const LandmarkScheme &sch = m.scheme();
  info->openness = float(lipsync::openness(img_shape_.data(), sch));
  const float ex = img_shape_[2 * sch.eye_outer_left] - img_shape_[2 * sch.eye_outer_right];
  const float ey = img_shape_[2 * sch.eye_outer_left + 1] - img_shape_[2 * sch.eye_outer_right + 1];
  info->eye_openness = EyeAnimator::openness(sch, info->landmarks.data(), std::sqrt(ex * ex + ey * ey));
  info->blink = blink_;
  info->shared = stage_ ? shared_w_ : 0.0f;
  info->rest = true;  // the mouth's node, or the face's when it has no child
  const NodeState &rn = nodes_[nodes_.size() > 1 && opt_.mouth_node ? 1 : 0];
  for (long f = lo; f <= hi && info->rest; ++f) info->rest = rn.ring_rest[size_t(f % rn.cap)] != 0;
}

void Synthesizer::skip(FrameInfo *info) {
  if (frames_ready() <= 0) throw Error("synthesizer: no frame is ready");
  shape_for(rendered_, info);
  ++rendered_;
}

// rows rows of `bytes` bytes each, between buffers with their own strides.
static void copy_rows(const uint8_t *from, size_t from_stride, uint8_t *to, size_t to_stride, int rows,
                      size_t bytes) {
  for (int y = 0; y < rows; ++y) std::memcpy(to + size_t(y) * to_stride, from + size_t(y) * from_stride, bytes);
}

void Synthesizer::render(const ImageView &dst, FrameInfo *info) {
  if (frames_ready() <= 0) throw Error("synthesizer: no frame is ready");
  if (dst.width != w_ || dst.height != h_ || dst.channels != opt_.channels)
    throw Error("synthesizer: destination image does not match the configured output");
  shape_for(rendered_, info);
  const size_t row = size_t(w_) * opt_.channels;
  // A frame whose parameters are, bit for bit, those of a frame already drawn
  // (the rest pose held through a pause) has that frame's pixels: copy them.
  frame_key(key_.data());
  const size_t key_bytes = key_.size() * sizeof(float);
  if (opt_.reuse_frames && held_valid_ && std::memcmp(key_.data(), held_key_.data(), key_bytes) == 0) {
    copy_rows(held_.data(), row, dst.data, dst.stride, h_, row);
    ++rendered_;
    ++repeated_;
    return;
  }
  // The second frame in a row with the same parameters is kept for the rest
  // of the run (one copy per pause, none while the face moves).
  const bool hold = opt_.reuse_frames && last_valid_ && std::memcmp(key_.data(), last_key_.data(), key_bytes) == 0;
  std::swap(key_, last_key_);
  last_valid_ = true;
  // Background plate, then the nodes over it.
  copy_rows(renderer_->plate().data(), row, dst.data, dst.stride, h_, row);
  renderer_->draw(img_shape_, node_c_, choice_, *eyes_, blink_, dst);
  if (hold) {
    copy_rows(dst.data, dst.stride, held_.data(), row, h_, row);
    held_key_ = last_key_;
    held_valid_ = true;
  }
  ++rendered_;
}

// Everything a frame's pixels depend on that changes between frames: the
// shape in output pixels, each node's appearance parameters and the blink.
void Synthesizer::frame_key(float *k) const {
  k = std::copy(img_shape_.begin(), img_shape_.end(), k);
  for (const NodeState &st : nodes_) k = std::copy(st.c.data(), st.c.data() + st.nc, k);
  for (const FrameChoice &ch : choice_) {  // texture=frames: which frames, and how far faded
    *k++ = float(ch.from);
    *k++ = float(ch.to);
    *k++ = ch.alpha;
  }
  *k = blink_;
}

void Synthesizer::reset() {
  if (stage_) stage_->reset();
  ff_->reset();
  sp_->reset();
  shaping_->reset();
  for (auto &c : choosers_)
    if (c) c->reset();
  estimated_ = rendered_ = 0;
  finished_ = false;
  held_valid_ = last_valid_ = false;
}

}  // namespace speechface
