#include "speechface/synth/synthesizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/options.h"

namespace speechface {

const char *to_string(Eyes e) { return eyes_names().nick(int(e)); }

namespace {
// Blinks (Eyes::Blink). Spontaneous blinks come every 3-4 s while talking
// (about 17 a minute, Bentivoglio et al. 1997) and last 0.25-0.3 s: a quick
// closing, a brief closure and a slower opening.
constexpr double kBlinkClose = 0.08, kBlinkHold = 0.04, kBlinkOpen = 0.17;
constexpr double kBlinkMinGap = 0.8, kBlinkMeanExtra = 2.7, kBlinkMaxGap = 10.0;
// Where the lids meet: a quarter of the way from the lower lid to the upper.
constexpr float kLidMeet = 0.25f;
// An eye outline's lid pairs (positions in its 6 points): upper 1 over lower 5, upper 2 over lower 4.
constexpr std::pair<int, int> kLidPairs[2] = {{1, 5}, {2, 4}};
// The warp closes the lids only this far; the rest of the closure is painted
// into the eye's texture (lid skin and a lash line), so the skin between lid
// and brow is not stretched over the brow.
constexpr float kWarpClose = 0.35f;

uint64_t splitmix(uint64_t &x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
double uniform01(uint64_t &x) { return double(splitmix(x) >> 11) * (1.0 / 9007199254740992.0); }
double blink_gap(uint64_t &x) {
  return std::min(kBlinkMaxGap, kBlinkMinGap - kBlinkMeanExtra * std::log(1.0 - uniform01(x)));
}

// eq. (2): g = ḡ + P_g Q_g c; with the float16 copy of P_g Q_g where the CPU
// runs the AVX2 kernel (half the bytes streamed per frame). g keeps its size.
void texture_of(const Model::Derived &d, const VecF &mean, const VecF &c, VecF &g) {
  g.resize(mean.size());
  if (simd::active() == simd::Level::Avx2 && !d.Ag16.empty()) {
    simd::apply_f16(d.Ag16, mean.data(), c.data(), g.data());
    return;
  }
  g = mean;
  g.noalias() += d.Ag * c;
}
}  // namespace

std::string SynthOptions::to_string() const {
  std::ostringstream o;
  o << "smoothing=" << smoothing << " mapping=" << mapping_names().nick(int(mapping))
    << " selection=" << selection_names().nick(int(selection)) << " soft_temperature=" << soft_temperature
    << " distance_weight=" << distance_weight
    << " clamp_sd=" << clamp_sd << " feather=" << feather << " intensity_match=" << intensity_match
    << " mouth_node=" << mouth_node << " rest_pose=" << rest_pose << " eyes=" << speechface::to_string(eyes);
  if (eyes == Eyes::Blink) o << " blink_seed=" << blink_seed;
  if (gate_db >= 0) o << " gate_db=" << gate_db;
  if (noise_margin_db >= 0) o << " noise_margin_db=" << noise_margin_db;
  if (speech_hold_s >= 0) o << " speech_hold_s=" << speech_hold_s;
  if (vad >= 0) o << " vad=" << vad;
  if (energy_drive > 0) o << " energy_drive=" << energy_drive << " drive_low_hz=" << drive_low_hz;
  if (quiet_rest > 0) o << " quiet_rest=" << quiet_rest;
  return o.str();
}

struct Synthesizer::NodeState {
  // The model's per-cluster mapping (Model::Derived::maps), and this stream's
  // clamps: c to [lo_i, hi_i] (+-clamp_sd s.d. of the cluster), the
  // conditional d to +-dsd_i.
  const std::vector<Model::Derived::ClusterMap> *maps = nullptr;
  std::vector<VecF> lo, hi, dsd;
  VecF d;
  std::vector<float> logp;
  VecF tmp;
  int nc = 0;
  // Ring of raw (unsmoothed) estimates by frame index.
  std::vector<float> ring;
  std::vector<int> ring_cluster;
  long cap = 0;
  // Scratch, sized once.
  VecF c, cs, x, g, ds, diff;
  TextureCanvas canvas;
  std::vector<int> local;      // landmark index -> position in this node's points, or -1
  std::vector<std::pair<int, int>> match;  // (child sample, root sample) for intensity matching
  std::vector<float> pts;      // node points in output pixels
};

Synthesizer::Synthesizer(std::shared_ptr<const Model> model, const SynthOptions &opt, int sample_rate, int fps_n,
                         int fps_d)
    : model_(std::move(model)), opt_(opt), rate_(sample_rate) {
  if (!model_) throw Error("synthesizer: no model");
  const Model &m = *model_;
  fps_n_ = fps_n > 0 ? fps_n : m.fps_n;
  fps_d_ = fps_d > 0 ? fps_d : m.fps_d;
  w_ = opt_.width > 0 ? opt_.width : m.frame_width;
  h_ = opt_.height > 0 ? opt_.height : m.frame_height;
  if (w_ < 16 || h_ < 16 || w_ > 8192 || h_ > 8192)
    throw Error("output size " + std::to_string(w_) + "x" + std::to_string(h_) + " is outside 16..8192");
  if (opt_.channels != 3 && opt_.channels != 4) throw Error("output must have 3 or 4 bytes per pixel");
  if (!(opt_.clamp_sd >= 0 && opt_.clamp_sd <= 100)) throw Error("clamp_sd must be in [0, 100]");
  if (!(opt_.soft_temperature > 0 && opt_.soft_temperature <= 1e6)) throw Error("soft_temperature must be > 0");
  if (!(opt_.distance_weight >= 0 && opt_.distance_weight <= 1)) throw Error("distance_weight must be in [0, 1]");
  set_smoothing(opt_.smoothing);
  const double fps = double(fps_n_) / fps_d_;
  ff_ = std::make_unique<FrameFeatures>(m.speech.features.mfcc, rate_, fps_n_, fps_d_);
  if (!(opt_.gate_db <= 120) || !(opt_.noise_margin_db <= 60) || !(opt_.speech_hold_s <= 10))
    throw Error("gate_db must be <= 120, noise_margin_db <= 60 and speech_hold_s <= 10");
  FeatureOptions features = m.speech.features;
  if (opt_.gate_db >= 0) features.gate_db = opt_.gate_db;
  if (opt_.noise_margin_db >= 0) features.noise_margin_db = opt_.noise_margin_db;
  if (opt_.speech_hold_s >= 0) features.speech_hold_s = opt_.speech_hold_s;
  if (opt_.vad > 4 || opt_.vad < -1) throw Error("vad must be -1 (the model's), 0 (off) or 1-4, not " + std::to_string(opt_.vad));
  if (opt_.vad >= 0) features.vad = opt_.vad;
  ff_->set_voice_activity(features.gating_vad());
  sp_ = std::make_unique<SpeechPipeline>(features, m.speech.feat_mean, m.speech.feat_sd, m.speech.speech_level,
                                         fps, &m.speech.pca);
  mfcc_.resize(size_t(m.speech.frame_dim()));
  if (!(opt_.energy_drive >= 0 && opt_.energy_drive <= 1)) throw Error("energy_drive must be in [0, 1]");
  if (!(opt_.drive_low_hz >= 50 && opt_.drive_low_hz < kBandHiHz))
    throw Error("drive_low_hz must be in [50, 3000) Hz");
  ff_->set_drive_low_hz(opt_.drive_low_hz);
  if (!(opt_.quiet_rest >= 0 && opt_.quiet_rest <= 1)) throw Error("quiet_rest must be in [0, 1]");
  quiet_hold_ = std::min(kQuietRestRing - 1, int(std::lround(kQuietRestHoldS * fps)));
  voice_band_.ring.assign(size_t(4 * m.speech.features.context + 8), 0.0f);  // frames wait at most 2 context + 1 in the pipeline
  drive_band_.ring.assign(voice_band_.ring.size(), 0.0f);
  band_decay_ = std::pow(10.0, -m.speech.features.level_decay_db_s / 20.0 / fps);
  a_.resize(size_t(m.speech.input_dim()));
  const int ns = m.speech.n_s();
  s_.resize(size_t(ns));
  const LandmarkScheme &sch = m.scheme();
  nodes_.resize(m.nodes.size());
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const NodeModel &node = m.nodes[ni];
    NodeState &st = nodes_[ni];
    st.nc = node.n_c();
    st.maps = &m.derived[ni].maps;
    const float dk = float(opt_.clamp_sd > 0 ? opt_.clamp_sd : 1e6);
    for (size_t ci = 0; ci < node.clusters.size(); ++ci) {
      const Model::Derived::ClusterMap &cm = (*st.maps)[ci];
      // d is clamped to +-clamp_sd s.d. of the cluster's own variation before
      // eq. (9), so speech unlike anything in the cluster cannot extrapolate.
      st.dsd.push_back(cm.d_sd * dk);
      const VecF half = float(opt_.clamp_sd) * node.clusters[ci].c_sd;
      st.lo.push_back(cm.o - half);
      st.hi.push_back(cm.o + half);
    }
    st.c.resize(st.nc); st.cs.resize(st.nc);
    {
      Eigen::Index mmax = 0;
      for (const Cluster &cl : node.clusters) mmax = std::max(mmax, cl.R.cols());
      st.d.resize(mmax);
    } st.ds.resize(ns); st.diff.resize(ns);
    st.x.resize(node.shape.mean.size());
    st.g.resize(node.texture.mean.size());
    st.canvas.resize(node.frame);
    st.logp.resize(node.clusters.size());
    st.tmp.resize(ns);
    st.pts.resize(2 * node.points.size());
    st.cap = 64;
    st.ring.assign(size_t(st.cap) * st.nc, 0.0f);
    st.ring_cluster.assign(size_t(st.cap), 0);
    st.local.assign(size_t(sch.n_points), -1);
    for (size_t k = 0; k < node.points.size(); ++k) st.local[size_t(node.points[k])] = int(k);
  }
  // Intensity matching pairs: each child sample's position in the root's frame.
  const NodeModel &root = m.nodes[0];
  std::vector<int> root_at(size_t(root.frame.width) * root.frame.height, -1);
  for (size_t i = 0; i < root.frame.pixels.size(); ++i) root_at[size_t(root.frame.pixels[i])] = int(i);
  for (size_t ni = 1; ni < m.nodes.size(); ++ni) {
    const NodeModel &node = m.nodes[ni];
    for (size_t j = 0; j < node.frame.pixels.size(); j += 3) {
      const auto &t = node.frame.triangles[size_t(node.frame.pixel_tri[j])];
      float u = 0, v = 0;
      bool ok = true;
      for (int k = 0; k < 3; ++k) {
        const int rl = nodes_[0].local[size_t(node.points[size_t(t[size_t(k)])])];
        if (rl < 0) { ok = false; break; }
        u += node.frame.bary[3 * j + size_t(k)] * root.frame.vertices[2 * size_t(rl)];
        v += node.frame.bary[3 * j + size_t(k)] * root.frame.vertices[2 * size_t(rl) + 1];
      }
      if (!ok) continue;
      const int iu = int(std::lround(u)), iv = int(std::lround(v));
      if (iu < 0 || iv < 0 || iu >= root.frame.width || iv >= root.frame.height) continue;
      const int ri = root_at[size_t(iv) * root.frame.width + iu];
      if (ri >= 0) nodes_[ni].match.emplace_back(int(j), ri);
    }
  }
  // Eyes: the lids' mean placement relative to the corners, from the root's
  // mean shape, and the root texture samples around the eyes.
  if (opt_.eyes != Eyes::Speech && sch.left_eye.size() == 6 && sch.right_eye.size() == 6) {
    const VecF &mean = root.shape.mean;
    const std::vector<int> &rl = nodes_[0].local;
    bool ok = true;
    for (const auto *e : {&sch.left_eye, &sch.right_eye})
      for (int p : *e) ok = ok && rl[size_t(p)] >= 0;
    if (ok) {
      cv::Mat inside(root.frame.height, root.frame.width, CV_8U, cv::Scalar(255));
      double eye_px = 0;
      for (const auto *e : {&sch.left_eye, &sch.right_eye}) {
        EyeRef ref;
        ref.pts = *e;
        auto at = [&](const VecF &v, int p) {
          return cv::Point2f(v(2 * rl[size_t(p)]), v(2 * rl[size_t(p)] + 1));
        };
        const cv::Point2f a = at(mean, ref.pts[0]), b = at(mean, ref.pts[3]), ax = b - a, pp(-ax.y, ax.x);
        const float n2 = ax.dot(ax);
        for (int p : ref.pts) {
          const cv::Point2f d = at(mean, p) - a;
          ref.uv.push_back(d.dot(ax) / n2);
          ref.uv.push_back(d.dot(pp) / n2);
        }
        eyes_.push_back(ref);
        std::vector<cv::Point> poly;
        for (int p : ref.pts)
          poly.emplace_back(int(std::lround(root.frame.vertices[2 * size_t(rl[size_t(p)])])),
                            int(std::lround(root.frame.vertices[2 * size_t(rl[size_t(p)]) + 1])));
        cv::fillPoly(inside, std::vector<std::vector<cv::Point>>{poly}, cv::Scalar(0));
        eye_px += cv::norm(poly[3] - poly[0]) / 2;
      }
      // Weight 1 over the eye and a margin of a tenth of its width, then a
      // linear ramp to 0 over another fifth: the lids' skin moves with them.
      cv::Mat dist;
      cv::distanceTransform(inside, dist, cv::DIST_L2, 3);
      const float margin = float(0.1 * eye_px), ramp = float(std::max(1.0, 0.2 * eye_px));
      for (size_t i = 0; i < root.frame.pixels.size(); ++i) {
        const int px = root.frame.pixels[i];
        const float d = dist.at<float>(px / root.frame.width, px % root.frame.width);
        const float w = d <= margin ? 1.0f : 1.0f - (d - margin) / ramp;
        if (w > 0) eye_tex_.emplace_back(int(i), w);
      }
      // The closed eye, in the texture frame: lid skin (the mean texture just
      // above the upper lid) over the eye, and a lash line where the lids meet.
      const NodeModel &r = root;
      for (const EyeRef &e : eyes_) {
        std::vector<cv::Point2f> v;
        for (int p : e.pts)
          v.emplace_back(r.frame.vertices[2 * size_t(rl[size_t(p)])], r.frame.vertices[2 * size_t(rl[size_t(p)]) + 1]);
        // y of a polyline at x (the upper lid 0-1-2-3, the lower 0-5-4-3).
        auto at_x = [](const cv::Point2f *q, float x) {
          for (int k = 0; k < 3; ++k) {
            const float x0 = q[k].x, x1 = q[k + 1].x;
            if ((x >= std::min(x0, x1) && x <= std::max(x0, x1)) || k == 2) {
              const float t = std::abs(x1 - x0) > 1e-6f ? std::clamp((x - x0) / (x1 - x0), 0.0f, 1.0f) : 0.5f;
              return q[k].y + t * (q[k + 1].y - q[k].y);
            }
          }
          return q[0].y;
        };
        const cv::Point2f upper[4] = {v[0], v[1], v[2], v[3]}, lower[4] = {v[0], v[5], v[4], v[3]};
        const float width = float(cv::norm(v[3] - v[0]));
        const float x_lo = std::min(v[0].x, v[3].x), x_hi = std::max(v[0].x, v[3].x);
        double skin[3] = {0, 0, 0};
        int n_skin = 0;
        std::vector<std::pair<int, float>> inner;  // (sample, y - meet line)
        std::vector<int> band;                     // samples above the upper lid
        for (size_t i = 0; i < r.frame.pixels.size(); ++i) {
          const int px = r.frame.pixels[i];
          const float x = float(px % r.frame.width), y = float(px / r.frame.width);
          if (x < x_lo || x > x_hi) continue;
          const float yu = at_x(upper, x), yl = at_x(lower, x);
          if (y >= yu && y <= yl) {
            inner.emplace_back(int(i), y - (yl + kLidMeet * (yu - yl)));
          } else if (y < yu - 0.06f * width && y >= yu - 0.2f * width && x > x_lo + 0.2f * width &&
                     x < x_hi - 0.2f * width) {
            band.push_back(int(i));
          }
        }
        // The lid's skin: the brighter half of that band (lashes, crease and
        // brow hairs are darker than skin).
        std::vector<std::pair<float, int>> lum;
        for (int i : band) {
          float y = 0;
          for (int k = 0; k < 3; ++k) y += r.texture.mean(3 * Eigen::Index(i) + k);
          lum.emplace_back(y, i);
        }
        std::sort(lum.begin(), lum.end());
        for (size_t q = lum.size() / 2; q < lum.size(); ++q, ++n_skin)
          for (int k = 0; k < 3; ++k) skin[k] += r.texture.mean(3 * Eigen::Index(lum[q].second) + k);
        if (n_skin == 0) continue;
        for (auto &k : skin) k /= n_skin;
        const float lash = std::max(0.8f, 0.03f * width);  // lash line half-width, texture pixels
        for (const auto &pr : inner) {
          const float dark = std::max(0.0f, 1.0f - std::abs(pr.second) / lash);
          for (int k = 0; k < 3; ++k) {
            // Normalised texture: darken towards the texture's low end, not 0.
            const float lo = -1.5f;
            lid_tex_.push_back(float(skin[k] + 0.5 * dark * (lo - skin[k])));
          }
          lid_at_.push_back(pr.first);
        }
      }
    }
  }
  // Re-sync: the rigid points (those the mouth and the lids do not move), and
  // the mouth samples under its feathered border (skin in footage and model).
  for (int p : {0, 1, 2, 14, 15, 16, 27, 28, 29, 30, 36, 39, 42, 45})
    if (p < sch.n_points && nodes_[0].local[size_t(p)] >= 0) rigid_.push_back(p);
  if (m.nodes.size() > 1) {
    const TextureFrame &mf = m.nodes[1].frame;
    for (size_t j = 0; j < mf.alpha.size(); ++j)
      if (mf.alpha[j] < 1.0f) ring_.push_back(int(j));
    if (ring_.size() < 20) {
      ring_.clear();
      for (size_t j = 0; j < mf.alpha.size(); ++j) ring_.push_back(int(j));
    }
  }
  // Plate at the output size and layout: the model frame scaled uniformly to
  // fit and centred; black borders where the aspect ratios differ.
  scale_ = std::min(float(w_) / m.frame_width, float(h_) / m.frame_height);
  const int fw = std::max(1, std::min(w_, int(std::lround(m.frame_width * double(scale_))))),
            fh = std::max(1, std::min(h_, int(std::lround(m.frame_height * double(scale_)))));
  const int ox = (w_ - fw) / 2, oy = (h_ - fh) / 2;
  ox_ = float(ox);
  oy_ = float(oy);
  cv::Mat src(m.plate.height, m.plate.width, CV_8UC3, const_cast<uint8_t *>(m.plate.rgb.data()));
  cv::Mat sized(h_, w_, CV_8UC3, cv::Scalar(0, 0, 0));
  if (fw == m.frame_width && fh == m.frame_height) src.copyTo(sized(cv::Rect(ox, oy, fw, fh)));
  else cv::resize(src, sized(cv::Rect(ox, oy, fw, fh)), cv::Size(fw, fh), 0, 0,
                  fw < m.frame_width ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::Mat conv;
  if (opt_.channels == 3) {
    if (opt_.bgr) cv::cvtColor(sized, conv, cv::COLOR_RGB2BGR);
    else conv = sized;
  } else {
    cv::cvtColor(sized, conv, opt_.bgr ? cv::COLOR_RGB2BGRA : cv::COLOR_RGB2RGBA);
  }
  plate_.assign(conv.data, conv.data + conv.total() * conv.elemSize());
  shape_.resize(size_t(2 * sch.n_points));
  img_shape_.resize(size_t(2 * sch.n_points));
  size_t key = img_shape_.size() + 1;
  for (const NodeState &st : nodes_) key += size_t(st.nc);
  key_.assign(key, 0.0f);
  last_key_ = held_key_ = key_;
  if (opt_.reuse_frames) held_.assign(plate_.size(), 0);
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
  return ff_->lookahead_samples() + (long long)std::ceil((model_->speech.features.context + half_) * frame);
}

double Synthesizer::latency_seconds() const { return double(latency_samples()) / rate_; }

size_t Synthesizer::push(const float *samples, size_t n) {
  const size_t fixed = ff_->push(samples, n);
  pump();
  return fixed;
}

void Synthesizer::finish() {
  ff_->finish();
  pump();
  sp_->finish();
  finished_ = true;
  pump();
}

void Synthesizer::estimate(size_t ni, const float *s, float *c, int *cluster) {
  NodeState &st = nodes_[ni];
  const Model &m = *model_;
  const VecF &lam = m.speech.pca.lambda;
  const Eigen::Map<const VecF> sv(s, Eigen::Index(s_.size()));
  // eq. (8): D_i = (s - s̄_i)^T Σ^-1 (s - s̄_i), Σ = diag of the speech variances.
  int best = 0;
  float bd = 1e30f;
  const std::vector<Model::Derived::ClusterMap> &maps = *st.maps;
  for (size_t i = 0; i < maps.size(); ++i) {
    const float d = ((sv - maps[i].sbar).array().square() / lam.array()).sum();
    st.logp[i] = -0.5f * d;  // soft selection's distance term, eq. (8)
    if (d < bd) { bd = d; best = int(i); }
  }
  *cluster = best;
  Eigen::Map<VecF> cv(c, st.nc);
  auto one = [&](size_t i, VecF &out) {
    const Model::Derived::ClusterMap &cm = maps[i];
    st.diff = sv - cm.sbar;
    if (opt_.mapping == Mapping::Paper) {
      out.noalias() = cm.K * st.diff;  // eqs. (11), (9)
    } else if (cm.D.size() > 0) {
      auto d = st.d.head(cm.D.rows());
      d.noalias() = cm.D * st.diff;
      d = d.cwiseMax(-st.dsd[i]).cwiseMin(st.dsd[i]);
      out.noalias() = cm.Rc * d;  // eq. (9) with the conditional d
    } else {
      out.setZero();  // a one-frame cluster: its mean
    }
    out += cm.o;
    if (opt_.clamp_sd > 0) out = out.cwiseMax(st.lo[i]).cwiseMin(st.hi[i]);  // +-3 s.d. of the cluster
  };
  if (opt_.selection == Selection::Hard) {
    one(size_t(best), st.cs);
    cv = st.cs;
    return;
  }
  cv.setZero();
  double wsum = 0;
  // Each cluster's log weight: (1 - w) log p(i | s), the posterior under its
  // own speech Gaussian and prior, plus w (-D_i / 2), eq. (8)'s distance
  // under the shared diagonal covariance (w = distance_weight).
  float best_lp = -0.5f * bd;
  const float w_dist = float(opt_.distance_weight);
  if (w_dist < 1) {
    best_lp = -1e30f;
    for (size_t i = 0; i < maps.size(); ++i) {
      st.diff = sv - maps[i].sbar;
      st.tmp.noalias() = maps[i].Sinv * st.diff;
      st.logp[i] = (1 - w_dist) * (maps[i].logw - 0.5f * st.diff.dot(st.tmp)) + w_dist * st.logp[i];
      best_lp = std::max(best_lp, st.logp[i]);
    }
  }
  const double T = opt_.soft_temperature;
  for (size_t i = 0; i < maps.size(); ++i) {
    const double w = std::exp((double(st.logp[i]) - best_lp) / T);
    if (w < 1e-4) continue;
    one(i, st.cs);
    cv += float(w) * st.cs;
    wsum += w;
  }
  cv /= float(wsum);
}

void Synthesizer::pump() {
  const Model &m = *model_;
  for (;;) {
    while (sp_->ready() > 0) {
      const bool silent = sp_->pull(a_.data(), s_.data());
      // quiet_rest: this frame's voice-band amplitude over its running peak;
      // energy_drive: the drive band's, likewise.
      double level = 0, drive = 0;
      if (opt_.energy_drive > 0 || opt_.quiet_rest > 0) {
        const size_t slot = size_t(estimated_ % long(voice_band_.ring.size()));
        level = voice_band_.level(slot, band_decay_, silent);
        drive = drive_band_.level(slot, band_decay_, silent);
      }
      // quiet_rest: the share of its departure from the rest pose this frame
      // keeps, from the loudest drive of the frame and the hold before it.
      float keep = 1;
      if (!silent && opt_.quiet_rest > 0 && opt_.rest_pose && level < opt_.quiet_rest) {
        double held = level;
        for (long k = 1; k <= quiet_hold_ && k <= estimated_; ++k)
          held = std::max(held, double(level_hist_[size_t((estimated_ - k) % kQuietRestRing)]));
        keep = float(std::min(1.0, held / opt_.quiet_rest));
      }
      for (size_t ni = 0; ni < nodes_.size(); ++ni) {
        NodeState &st = nodes_[ni];
        if (estimated_ - rendered_ + half_ + 1 >= st.cap) {
          // Grow the ring (only when the caller lets frames pile up).
          const long ncap = st.cap * 2;
          std::vector<float> nr(static_cast<size_t>(ncap) * st.nc);
          std::vector<int> ncl(static_cast<size_t>(ncap));
          for (long f = std::max(0L, rendered_ - half_ - 1); f < estimated_; ++f) {
            std::copy_n(&st.ring[size_t(f % st.cap) * st.nc], st.nc, &nr[size_t(f % ncap) * st.nc]);
            ncl[size_t(f % ncap)] = st.ring_cluster[size_t(f % st.cap)];
          }
          st.ring.swap(nr);
          st.ring_cluster.swap(ncl);
          st.cap = ncap;
        }
        const size_t slot = size_t(estimated_ % st.cap);
        estimate(ni, s_.data(), &st.ring[slot * st.nc], &st.ring_cluster[slot]);
        const VecF &rest = m.nodes[ni].rest_c;
        if (silent && opt_.rest_pose && rest.size() == st.nc)  // the rest pose; smoothing eases in and out
          std::copy_n(rest.data(), st.nc, &st.ring[slot * st.nc]);
        if (!silent && drive > 0 && opt_.energy_drive > 0 && m.derived[ni].open_dir.size() == st.nc)
          Eigen::Map<VecF>(&st.ring[slot * st.nc], st.nc) += float(opt_.energy_drive * drive) * m.derived[ni].open_dir;
        if (keep < 1 && rest.size() == st.nc) {
          Eigen::Map<VecF> c(&st.ring[slot * st.nc], st.nc);
          c = rest + keep * (c - rest);
        }
      }
      level_hist_[size_t(estimated_ % kQuietRestRing)] = float(silent ? 0.0 : level);
      ++estimated_;
    }
    if (ff_->frames_ready() <= 0) break;
    ff_->pull(mfcc_.data());
    const size_t slot = size_t(band_frames_++ % long(voice_band_.ring.size()));
    voice_band_.ring[slot] = float(ff_->band_rms());
    drive_band_.ring[slot] = float(ff_->drive_rms());
    sp_->push(mfcc_.data(), ff_->voiced());
  }
}

int Synthesizer::frames_ready() {
  const long avail = finished_ ? estimated_ : estimated_ - half_;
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
    const NodeModel &node = m.nodes[ni];
    st.x = node.shape.mean;
    st.x.noalias() += m.derived[ni].Ax * st.c;  // eq. (1)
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
  place_eyes(n);
  const Similarity &p = m.pose;
  for (size_t k = 0; k < shape_.size() / 2; ++k) {
    const float x = shape_[2 * k], y = shape_[2 * k + 1];
    img_shape_[2 * k] = float((p.a * x - p.b * y + p.tx) * scale_) + ox_;
    img_shape_[2 * k + 1] = float((p.b * x + p.a * y + p.ty) * scale_) + oy_;
  }
  if (info) {
    info->index = n;
    info->landmarks.assign(img_shape_.begin(), img_shape_.end());
    if (blink_ > 0) {
      // What the viewer sees is a shut eye: the lids where a full warp would
      // put them (the warp closes kWarpClose of the way; the texture the rest).
      const float f = (1.0f - blink_) / (1.0f - kWarpClose * blink_);
      for (const EyeRef &e : eyes_)
        for (auto pr : kLidPairs) {
          float *up = &info->landmarks[2 * size_t(e.pts[size_t(pr.first)])];
          float *lo = &info->landmarks[2 * size_t(e.pts[size_t(pr.second)])];
          for (int c = 0; c < 2; ++c) {
            const float meet = lo[c] + kLidMeet * (up[c] - lo[c]);
            up[c] = meet + f * (up[c] - meet);
            lo[c] = meet + f * (lo[c] - meet);
          }
        }
    }
    info->cluster.resize(nodes_.size());
    for (size_t ni = 0; ni < nodes_.size(); ++ni) info->cluster[ni] = nodes_[ni].ring_cluster[size_t(n % nodes_[ni].cap)];
    const LandmarkScheme &sch = m.scheme();
    info->openness = float(lipsync::openness(img_shape_.data(), sch));
    const float ex = img_shape_[2 * sch.eye_outer_left] - img_shape_[2 * sch.eye_outer_right];
    const float ey = img_shape_[2 * sch.eye_outer_left + 1] - img_shape_[2 * sch.eye_outer_right + 1];
    const float eye = std::sqrt(ex * ex + ey * ey);
    float lids = 0;
    int pairs = 0;
    for (const auto *e : {&sch.left_eye, &sch.right_eye}) {
      if (e->size() != 6) continue;
      for (auto pr : kLidPairs) {
        const int u = (*e)[size_t(pr.first)], l = (*e)[size_t(pr.second)];
        const std::vector<float> &q = info->landmarks;
        lids += std::hypot(q[2 * size_t(u)] - q[2 * size_t(l)], q[2 * size_t(u) + 1] - q[2 * size_t(l) + 1]);
        ++pairs;
      }
    }
    info->eye_openness = pairs ? lids / float(pairs) / eye : 0.0f;
    info->blink = blink_;
  }
}

float Synthesizer::blink_at(long n) {
  const double t = double(n) * fps_d_ / fps_n_;
  if (n == 0 || t < blink_t_) {  // a new stream (or a reset): the first blink comes after a gap
    blink_rng_ = opt_.blink_seed;
    blink_start_ = 0.5 + uniform01(blink_rng_) * kBlinkMeanExtra;
  }
  blink_t_ = t;
  const double total = kBlinkClose + kBlinkHold + kBlinkOpen;
  while (t >= blink_start_ + total) blink_start_ += total + blink_gap(blink_rng_);
  const double d = t - blink_start_;
  if (d < 0) return 0.0f;
  if (d < kBlinkClose) return float(d / kBlinkClose);
  if (d < kBlinkClose + kBlinkHold) return 1.0f;
  return float(1.0 - (d - kBlinkClose - kBlinkHold) / kBlinkOpen);
}

void Synthesizer::place_eyes(long n) {
  blink_ = 0;
  if (eyes_.empty()) return;
  if (opt_.eyes == Eyes::Blink) blink_ = blink_at(n);
  for (const EyeRef &e : eyes_) {
    // The corners stay where the face puts them; the lids go to the mean
    // aperture in the corners' frame.
    float *s = shape_.data();
    const float ax = s[2 * e.pts[3]] - s[2 * e.pts[0]], ay = s[2 * e.pts[3] + 1] - s[2 * e.pts[0] + 1];
    const float x0 = s[2 * e.pts[0]], y0 = s[2 * e.pts[0] + 1];
    for (int k : {1, 2, 4, 5}) {
      const float u = e.uv[2 * size_t(k)], v = e.uv[2 * size_t(k) + 1];
      s[2 * e.pts[size_t(k)]] = x0 + u * ax - v * ay;
      s[2 * e.pts[size_t(k)] + 1] = y0 + u * ay + v * ax;
    }
    if (blink_ > 0)
      for (auto pr : kLidPairs) {
        float *up = &s[2 * e.pts[size_t(pr.first)]], *lo = &s[2 * e.pts[size_t(pr.second)]];
        for (int c = 0; c < 2; ++c) {
          const float meet = lo[c] + kLidMeet * (up[c] - lo[c]);
          up[c] += kWarpClose * blink_ * (meet - up[c]);
          lo[c] += kWarpClose * blink_ * (meet - lo[c]);
        }
      }
  }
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
  const Model &m = *model_;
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
  // Background plate.
  copy_rows(plate_.data(), row, dst.data, dst.stride, h_, row);
  ImageView out = dst;
  out.bgr = opt_.bgr;
  float root_mean[3] = {0, 0, 0}, root_var[3] = {0, 0, 0};
  const size_t nodes = opt_.mouth_node ? nodes_.size() : 1;
  for (size_t ni = 0; ni < nodes; ++ni) {
    NodeState &st = nodes_[ni];
    const NodeModel &node = m.nodes[ni];
    texture_of(m.derived[ni], node.texture.mean, st.c, st.g);  // eq. (2)
    if (ni == 0)  // Eyes::Open/Blink: the mean texture over the eyes (none under Speech)
      for (const auto &pr : eye_tex_)
        for (int k = 0; k < 3; ++k) {
          const Eigen::Index j = 3 * Eigen::Index(pr.first) + k;
          st.g(j) = node.texture.mean(j) + (1.0f - pr.second) * (st.g(j) - node.texture.mean(j));
        }
    if (ni == 0 && blink_ > 0) {  // the painted part of a blink: lid skin grows over the eye
      const float w = std::min(1.0f, blink_ * 1.25f);
      for (size_t q = 0; q < lid_at_.size(); ++q)
        for (int k = 0; k < 3; ++k) {
          const Eigen::Index j = 3 * Eigen::Index(lid_at_[q]) + k;
          st.g(j) += w * (lid_tex_[3 * q + size_t(k)] - st.g(j));
        }
    }
    // Undo the photometric normalisation with the training's average statistics.
    float gain[3], offset[3];
    for (int k = 0; k < 3; ++k) { gain[k] = node.tex_sd[k]; offset[k] = node.tex_mean[k]; }
    if (ni > 0 && opt_.intensity_match && !st.match.empty()) {
      // Section 5: scale the child's pixels to the mean and variance of the
      // root texture over the same area.
      double sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
      for (const auto &pr : st.match)
        for (int k = 0; k < 3; ++k) {
          const double v = st.g(3 * pr.first + k);
          sm[k] += v; sq[k] += v * v;
        }
      const double cnt = double(st.match.size());
      for (int k = 0; k < 3; ++k) {
        const double mu = sm[k] / cnt, var = std::max(1e-8, sq[k] / cnt - mu * mu);
        // child value v -> gain v + offset has the root's mean/var.
        const double gk = std::sqrt(double(root_var[k]) / var);
        gain[k] = float(gk);
        offset[k] = float(root_mean[k] - gk * mu);
      }
    }
    if (ni == 0 && nodes_.size() > 1 && opt_.intensity_match) {
      // Statistics of the root texture over each child's area (child 1 used).
      const auto &match = nodes_[1].match;
      double sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
      for (const auto &pr : match)
        for (int k = 0; k < 3; ++k) {
          const double v = gain[k] * st.g(3 * pr.second + k) + offset[k];
          sm[k] += v; sq[k] += v * v;
        }
      const double cnt = std::max<double>(1.0, double(match.size()));
      for (int k = 0; k < 3; ++k) {
        root_mean[k] = float(sm[k] / cnt);
        root_var[k] = float(std::max(1e-8, sq[k] / cnt - (sm[k] / cnt) * (sm[k] / cnt)));
      }
    }
    fill_canvas(node.frame, st.g.data(), gain, offset, st.canvas, ni == 0 || opt_.feather);
    std::vector<float> &pts = st.pts;
    for (size_t k = 0; k < node.points.size(); ++k) {
      pts[2 * k] = img_shape_[2 * size_t(node.points[k])];
      pts[2 * k + 1] = img_shape_[2 * size_t(node.points[k]) + 1];
    }
    render_texture(node.frame, st.canvas, pts.data(), out);
  }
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
  *k = blink_;
}

void Synthesizer::render_into(const ImageView &frame, const float *face, FrameInfo *info) {
  if (frames_ready() <= 0) throw Error("synthesizer: no frame is ready");
  if (!face) throw Error("synthesizer: render_into needs the frame's landmarks");
  const Model &m = *model_;
  const LandmarkScheme &sch = m.scheme();
  shape_for(rendered_, nullptr);
  ++rendered_;
  // The pose: least-squares similarity from the synthesised face (aligned
  // coordinates, shape_) to the tracked one at the rigid points.
  double mx = 0, my = 0, fx = 0, fy = 0;
  const double nr = double(rigid_.size());
  for (int p : rigid_) {
    mx += shape_[2 * size_t(p)]; my += shape_[2 * size_t(p) + 1];
    fx += face[2 * p]; fy += face[2 * p + 1];
  }
  mx /= nr; my /= nr; fx /= nr; fy /= nr;
  double sxx = 0, sa = 0, sb = 0;
  for (int p : rigid_) {
    const double x = shape_[2 * size_t(p)] - mx, y = shape_[2 * size_t(p) + 1] - my;
    const double u = face[2 * p] - fx, v = face[2 * p + 1] - fy;
    sxx += x * x + y * y;
    sa += x * u + y * v;
    sb += x * v - y * u;
  }
  const double a = sxx > 0 ? sa / sxx : 1.0, b = sxx > 0 ? sb / sxx : 0.0;
  auto place = [&](size_t k, float *out) {
    const double x = shape_[2 * k] - mx, y = shape_[2 * k + 1] - my;
    out[0] = float(a * x - b * y + fx);
    out[1] = float(b * x + a * y + fy);
  };
  double res = 0;
  for (int p : rigid_) {
    float q[2];
    place(size_t(p), q);
    res += (q[0] - face[2 * p]) * (q[0] - face[2 * p]) + (q[1] - face[2 * p + 1]) * (q[1] - face[2 * p + 1]);
  }
  const double eye = std::hypot(face[2 * sch.eye_outer_left] - face[2 * sch.eye_outer_right],
                                face[2 * sch.eye_outer_left + 1] - face[2 * sch.eye_outer_right + 1]);
  if (info) {
    info->index = rendered_ - 1;
    info->landmarks.assign(face, face + 2 * sch.n_points);
    info->fit_error = eye > 0 ? float(std::sqrt(res / nr) / eye) : 0.0f;
    info->cluster.resize(nodes_.size());
    for (size_t ni = 0; ni < nodes_.size(); ++ni)
      info->cluster[ni] = nodes_[ni].ring_cluster[size_t((rendered_ - 1) % nodes_[ni].cap)];
  }
  if (nodes_.size() < 2 || !opt_.mouth_node) return;
  NodeState &st = nodes_[1];
  const NodeModel &node = m.nodes[1];
  for (size_t k = 0; k < node.points.size(); ++k) place(size_t(node.points[k]), &st.pts[2 * k]);
  texture_of(m.derived[1], node.texture.mean, st.c, st.g);  // eq. (2)
  float gain[3], offset[3];
  for (int k = 0; k < 3; ++k) { gain[k] = node.tex_sd[k]; offset[k] = node.tex_mean[k]; }
  if (opt_.intensity_match) {
    // The frame's pixels where the patch's border samples land, against the
    // patch's own values there.
    const int ri = frame.bgr ? 2 : 0, bi = frame.bgr ? 0 : 2;
    double fm[3] = {0, 0, 0}, fq[3] = {0, 0, 0}, sm[3] = {0, 0, 0}, sq[3] = {0, 0, 0};
    int cnt = 0;
    for (int j : ring_) {
      const auto &t = node.frame.triangles[size_t(node.frame.pixel_tri[size_t(j)])];
      float x = 0, y = 0;
      for (int k = 0; k < 3; ++k) {
        x += node.frame.bary[3 * size_t(j) + size_t(k)] * st.pts[2 * size_t(t[size_t(k)])];
        y += node.frame.bary[3 * size_t(j) + size_t(k)] * st.pts[2 * size_t(t[size_t(k)]) + 1];
      }
      const int ix = int(std::lround(x)), iy = int(std::lround(y));
      if (ix < 0 || iy < 0 || ix >= frame.width || iy >= frame.height) continue;
      const uint8_t *px = frame.data + size_t(iy) * frame.stride + size_t(ix) * size_t(frame.channels);
      const int chan[3] = {ri, 1, bi};
      for (int k = 0; k < 3; ++k) {
        const double f = px[chan[k]], v = gain[k] * st.g(3 * Eigen::Index(j) + k) + offset[k];
        fm[k] += f; fq[k] += f * f; sm[k] += v; sq[k] += v * v;
      }
      ++cnt;
    }
    if (cnt >= 10)
      for (int k = 0; k < 3; ++k) {
        const double fmu = fm[k] / cnt, smu = sm[k] / cnt;
        const double fv = std::max(1.0, fq[k] / cnt - fmu * fmu), sv = std::max(1.0, sq[k] / cnt - smu * smu);
        // Variance matching is bounded: the border is small and a shadow or a
        // hand over it should not wash the mouth out.
        const double gk = std::clamp(std::sqrt(fv / sv), 0.5, 2.0);
        gain[k] = float(gk * gain[k]);
        offset[k] = float(gk * (offset[k] - smu) + fmu);
      }
  }
  fill_canvas(node.frame, st.g.data(), gain, offset, st.canvas, true);
  render_texture(node.frame, st.canvas, st.pts.data(), frame);
  if (info)
    for (size_t k = 0; k < node.points.size(); ++k) {
      info->landmarks[2 * size_t(node.points[k])] = st.pts[2 * k];
      info->landmarks[2 * size_t(node.points[k]) + 1] = st.pts[2 * k + 1];
    }
  if (info) {
    const double o = lipsync::openness(info->landmarks.data(), sch);
    info->openness = std::isfinite(o) ? float(o) : 0.0f;
  }
}

void Synthesizer::reset() {
  ff_->reset();
  sp_->reset();
  band_frames_ = 0;
  voice_band_.peak = drive_band_.peak = 0;
  std::fill(std::begin(level_hist_), std::end(level_hist_), 0.0f);
  estimated_ = rendered_ = 0;
  finished_ = false;
  held_valid_ = last_valid_ = false;
}

}  // namespace speechface
