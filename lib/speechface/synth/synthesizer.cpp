#include "speechface/synth/synthesizer.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "speechface/error.h"

namespace speechface {

std::string SynthOptions::to_string() const {
  std::ostringstream o;
  o << "smoothing=" << smoothing << " mapping=" << (mapping == Mapping::Paper ? "paper" : "conditional")
    << " selection=" << (selection == Selection::Hard ? "hard" : "soft") << " soft_temperature=" << soft_temperature
    << " clamp_sd=" << clamp_sd << " feather=" << feather << " intensity_match=" << intensity_match
    << " mouth_node=" << mouth_node << " rest_pose=" << rest_pose;
  if (gate_db >= 0) o << " gate_db=" << gate_db;
  if (noise_margin_db >= 0) o << " noise_margin_db=" << noise_margin_db;
  return o.str();
}

struct Synthesizer::NodeState {
  // Per cluster: c = o_i + K_i (s - s̄_i), then clamp to [lo_i, hi_i].
  std::vector<MatF> K;
  std::vector<VecF> o, sbar, lo, hi;
  // Conditional mapping: d = D_i (s - s̄_i), clamped to +-dsd_i, then c = o_i + Rc_i d.
  std::vector<MatF> D, Rc;
  std::vector<VecF> dsd;
  VecF d;
  // Soft selection: log p(i | s) = logw_i - (s - s̄_i)^T Sinv_i (s - s̄_i) / 2 + const.
  std::vector<MatF> Sinv;
  std::vector<float> logw, logp;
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
  std::vector<float> dist;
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
  set_smoothing(opt_.smoothing);
  const double fps = double(fps_n_) / fps_d_;
  ff_ = std::make_unique<FrameFeatures>(m.speech.features.mfcc, rate_, fps_n_, fps_d_);
  if (!(opt_.gate_db <= 120) || !(opt_.noise_margin_db <= 60))
    throw Error("gate_db must be <= 120 and noise_margin_db <= 60");
  FeatureOptions features = m.speech.features;
  if (opt_.gate_db >= 0) features.gate_db = opt_.gate_db;
  if (opt_.noise_margin_db >= 0) features.noise_margin_db = opt_.noise_margin_db;
  sp_ = std::make_unique<SpeechPipeline>(features, m.speech.feat_mean, m.speech.feat_sd, m.speech.speech_level,
                                         fps, &m.speech.pca);
  mfcc_.resize(size_t(m.speech.frame_dim()));
  a_.resize(size_t(m.speech.input_dim()));
  const int ns = m.speech.n_s();
  s_.resize(size_t(ns));
  const LandmarkScheme &sch = m.scheme();
  nodes_.resize(m.nodes.size());
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const NodeModel &node = m.nodes[ni];
    NodeState &st = nodes_[ni];
    st.nc = node.n_c();
    const float wc = float(node.wc);
    double total = 0;
    for (const Cluster &cl : node.clusters) total += cl.size;
    for (const Cluster &cl : node.clusters) {
      const int mm = int(cl.R.cols());
      const MatF Rc = cl.R.topRows(st.nc), Rs = cl.R.bottomRows(ns);
      MatF K(st.nc, ns);
      MatF Dm;
      {
        // The cluster's own speech distribution, N(s̄_i, R_s Λ R_s^T + σ² I), and
        // its prior (its share of the training frames), for soft selection.
        const Eigen::MatrixXd L = cl.lambda.cast<double>().asDiagonal();
        const Eigen::MatrixXd Rsd = Rs.cast<double>();
        Eigen::MatrixXd Css = mm > 0 ? Eigen::MatrixXd(Rsd * L * Rsd.transpose()) : Eigen::MatrixXd::Zero(ns, ns);
        const double sigma2 = std::max(0.05 * Css.trace() / ns, 1e-3 * m.speech.pca.lambda.cast<double>().mean());
        Css.diagonal().array() += sigma2;
        const Eigen::LDLT<Eigen::MatrixXd> ldlt(Css);
        st.Sinv.push_back(ldlt.solve(Eigen::MatrixXd::Identity(ns, ns)).cast<float>());
        st.logw.push_back(float(std::log(double(cl.size) / total) - 0.5 * ldlt.vectorD().array().log().sum()));
      }
      if (mm == 0) {
        K.setZero();
      } else if (opt_.mapping == Mapping::Paper) {
        K = Rc * Rs.transpose() / wc;  // eqs. (11) then (9): W_c c = c̄ + R_c R_s^T (s - s̄)
      } else {
        // E[d | s] for the cluster's Gaussian M = M̄ + R d, d ~ N(0, Λ), observed
        // through s with noise σ² I: d = Λ R_s^T (R_s Λ R_s^T + σ² I)^-1 (s - s̄).
        const Eigen::MatrixXd L = cl.lambda.cast<double>().asDiagonal();
        const Eigen::MatrixXd Rsd = Rs.cast<double>();
        Eigen::MatrixXd Css = Rsd * L * Rsd.transpose();
        const double sigma2 = 0.05 * Css.trace() / ns + 1e-6;
        Css.diagonal().array() += sigma2;
        Dm = (L * Rsd.transpose() * Css.ldlt().solve(Eigen::MatrixXd::Identity(ns, ns))).cast<float>();
      }
      if (opt_.mapping != Mapping::Paper && mm > 0) {
        // d is clamped to +-clamp_sd s.d. of the cluster's own variation before
        // eq. (9), so speech unlike anything in the cluster cannot extrapolate.
        st.D.push_back(Dm);
        st.dsd.push_back(cl.lambda.cwiseMax(0.0f).cwiseSqrt() * float(opt_.clamp_sd > 0 ? opt_.clamp_sd : 1e6));
        st.Rc.push_back(Rc / wc);
        K.setZero();
      } else {
        st.D.emplace_back();
        st.dsd.emplace_back();
        st.Rc.emplace_back();
      }
      st.K.push_back(K);
      st.o.push_back(cl.mean.head(st.nc) / wc);
      st.sbar.push_back(cl.mean.tail(ns));
      const VecF half = float(opt_.clamp_sd) * cl.c_sd;
      st.lo.push_back(st.o.back() - half);
      st.hi.push_back(st.o.back() + half);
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
    st.dist.resize(node.clusters.size());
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
  for (size_t i = 0; i < st.K.size(); ++i) {
    const float d = ((sv - st.sbar[i]).array().square() / lam.array()).sum();
    st.dist[i] = d;
    if (d < bd) { bd = d; best = int(i); }
  }
  *cluster = best;
  Eigen::Map<VecF> cv(c, st.nc);
  auto one = [&](size_t i, VecF &out) {
    st.diff = sv - st.sbar[i];
    if (st.D[i].size() > 0) {
      st.d.noalias() = st.D[i] * st.diff;
      st.d = st.d.cwiseMax(-st.dsd[i]).cwiseMin(st.dsd[i]);
      out.noalias() = st.Rc[i] * st.d;  // eq. (9) with the conditional d
    } else {
      out.noalias() = st.K[i] * st.diff;  // eqs. (11), (9)
    }
    out += st.o[i];
    if (opt_.clamp_sd > 0) out = out.cwiseMax(st.lo[i]).cwiseMin(st.hi[i]);  // +-3 s.d. of the cluster
  };
  if (opt_.selection == Selection::Hard) {
    one(size_t(best), st.cs);
    cv = st.cs;
    return;
  }
  cv.setZero();
  double wsum = 0;
  // Posterior of each cluster under its own speech Gaussian and prior.
  float best_lp = -1e30f;
  for (size_t i = 0; i < st.K.size(); ++i) {
    st.diff = sv - st.sbar[i];
    st.tmp.noalias() = st.Sinv[i] * st.diff;
    st.logp[i] = st.logw[i] - 0.5f * st.diff.dot(st.tmp);
    best_lp = std::max(best_lp, st.logp[i]);
  }
  const double T = opt_.soft_temperature;
  for (size_t i = 0; i < st.K.size(); ++i) {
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
      }
      ++estimated_;
    }
    if (ff_->frames_ready() <= 0) break;
    ff_->pull(mfcc_.data());
    sp_->push(mfcc_.data());
  }
  (void)m;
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
  const Similarity &p = m.pose;
  for (size_t k = 0; k < shape_.size() / 2; ++k) {
    const float x = shape_[2 * k], y = shape_[2 * k + 1];
    img_shape_[2 * k] = float((p.a * x - p.b * y + p.tx) * scale_) + ox_;
    img_shape_[2 * k + 1] = float((p.b * x + p.a * y + p.ty) * scale_) + oy_;
  }
  if (info) {
    info->index = n;
    info->landmarks.assign(img_shape_.begin(), img_shape_.end());
    info->cluster.resize(nodes_.size());
    for (size_t ni = 0; ni < nodes_.size(); ++ni) info->cluster[ni] = nodes_[ni].ring_cluster[size_t(n % nodes_[ni].cap)];
    const LandmarkScheme &sch = m.scheme();
    float gap = 0;
    for (auto &pr : sch.inner_lip_pairs) gap += std::abs(img_shape_[2 * pr.second + 1] - img_shape_[2 * pr.first + 1]);
    const float ex = img_shape_[2 * sch.eye_outer_left] - img_shape_[2 * sch.eye_outer_right];
    const float ey = img_shape_[2 * sch.eye_outer_left + 1] - img_shape_[2 * sch.eye_outer_right + 1];
    info->openness = gap / float(sch.inner_lip_pairs.size()) / std::sqrt(ex * ex + ey * ey);
  }
}

void Synthesizer::skip(FrameInfo *info) {
  if (frames_ready() <= 0) throw Error("synthesizer: no frame is ready");
  shape_for(rendered_, info);
  ++rendered_;
}

void Synthesizer::render(const ImageView &dst, FrameInfo *info) {
  if (frames_ready() <= 0) throw Error("synthesizer: no frame is ready");
  if (dst.width != w_ || dst.height != h_ || dst.channels != opt_.channels)
    throw Error("synthesizer: destination image does not match the configured output");
  const Model &m = *model_;
  shape_for(rendered_, info);
  // Background plate.
  const size_t row = size_t(w_) * opt_.channels;
  for (int y = 0; y < h_; ++y) std::memcpy(dst.data + size_t(y) * dst.stride, &plate_[size_t(y) * row], row);
  ImageView out = dst;
  out.bgr = opt_.bgr;
  float root_mean[3] = {0, 0, 0}, root_var[3] = {0, 0, 0};
  const size_t nodes = opt_.mouth_node ? nodes_.size() : 1;
  for (size_t ni = 0; ni < nodes; ++ni) {
    NodeState &st = nodes_[ni];
    const NodeModel &node = m.nodes[ni];
    st.g = node.texture.mean;
    st.g.noalias() += m.derived[ni].Ag * st.c;  // eq. (2)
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
  ++rendered_;
}

void Synthesizer::reset() {
  ff_->reset();
  sp_->reset();
  estimated_ = rendered_ = 0;
  finished_ = false;
}

}  // namespace speechface
