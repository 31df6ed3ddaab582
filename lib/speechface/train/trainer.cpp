#include "speechface/train/trainer.h"
#include "speechface/train/speech_offset.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <memory>
#include <cmath>
#include <exception>
#include <sstream>
#include <thread>

#include "speechface/alongside.h"
#include "speechface/audio/mfcc.h"
#include "speechface/error.h"
#include "speechface/synth/motion.h"
#include "speechface/eval/lipsync.h"
#include "speechface/model/speech.h"
#include "speechface/stats/cluster.h"
#include "speechface/stats/pca.h"

namespace speechface {

namespace {

PcaF to_float(const Pca &p) {
  PcaF f;
  f.mean = p.mean.cast<float>();
  f.P = p.P.cast<float>();
  f.lambda = p.lambda.cast<float>();
  f.total_variance = p.total_variance;
  return f;
}

Eigen::VectorXd subset(const Eigen::VectorXd &shape, const std::vector<int> &idx) {
  Eigen::VectorXd o(2 * idx.size());
  for (size_t i = 0; i < idx.size(); ++i) { o(2 * i) = shape(2 * idx[i]); o(2 * i + 1) = shape(2 * idx[i] + 1); }
  return o;
}

double eye_distance(const Eigen::VectorXd &s, const LandmarkScheme &sch) {
  const double dx = s(2 * sch.eye_outer_left) - s(2 * sch.eye_outer_right);
  const double dy = s(2 * sch.eye_outer_left + 1) - s(2 * sch.eye_outer_right + 1);
  return std::sqrt(dx * dx + dy * dy);
}

double openness(const Eigen::VectorXd &s, const LandmarkScheme &sch) { return lipsync::openness(s.data(), sch); }

// Photometric normalisation: per channel zero mean, unit s.d.; returns the statistics.
void normalise_texture(float *g, int samples, float mean[3], float sd[3]) {
  for (int k = 0; k < 3; ++k) {
    double s = 0, s2 = 0;
    for (int i = 0; i < samples; ++i) { s += g[3 * i + k]; s2 += double(g[3 * i + k]) * g[3 * i + k]; }
    const double m = s / samples;
    const double v = std::max(1e-6, s2 / samples - m * m);
    mean[k] = float(m);
    sd[k] = float(std::sqrt(v));
    const float inv = 1.0f / sd[k];
    for (int i = 0; i < samples; ++i) g[3 * i + k] = (g[3 * i + k] - mean[k]) * inv;
  }
}

}  // namespace

std::string TrainSummary::to_string() const {
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(1);
  o << "frames: " << frames_used << " used of " << frames_total;
  if (frames_no_face) o << ", " << frames_no_face << " without a usable face";
  if (frames_missing) o << ", " << frames_missing << " frame times with no frame (variable frame rate)";
  if (frames_unreadable) o << ", " << frames_unreadable << " unreadable or without audio";
  o << "\n";
  o << "speech: " << speech_modes << " modes keep " << 100.0 * speech_kept << "% of the MFCC variance\n";
  for (const NodeSummary &n : nodes) {
    o << "node '" << n.name << "': shape " << n.shape_modes << " modes (" << 100 * n.shape_kept << "%), texture "
      << n.texture_modes << " modes (" << 100 * n.texture_kept << "%) over " << n.texture_samples
      << " pixels, appearance " << n.appearance_modes << " modes (" << 100 * n.appearance_kept << "%)\n";
    o << "  " << n.cluster_sizes.size() << " clusters, sizes:";
    for (int s : n.cluster_sizes) o << " " << s;
    o << "\n";
    o.precision(2);
    o << "  appearance-model fit: landmarks " << n.shape_fit_px << " px RMS, texture " << n.texture_fit
      << " grey levels RMS\n";
    o.precision(1);
  }
  if (!rest_pose.empty()) o << "rest pose: " << rest_pose << "\n";
  if (!shared_motion.empty()) o << "shared motion: " << shared_motion << "\n";
  for (const std::string &l : speech_offset) o << "speech against the picture: " << l << "\n";
  for (const std::string &w : warnings) o << "warning: " << w << "\n";
  o << "training took " << seconds << " s\n";
  return o.str();
}

namespace {

struct Ref { int seq, frame; };

// What the stages hand on to each other.
struct Work {
  Work(const std::vector<TrainingSequence> &s, const TrainOptions &o, const LandmarkScheme &k)
      : seqs(s), opt(o), sch(k) {}
  const std::vector<TrainingSequence> &seqs;
  const TrainOptions &opt;
  const LandmarkScheme &sch;
  TrainSummary summary;
  Model m;
  std::vector<Ref> used;                // frames with a face and audio
  Pca speech;
  Eigen::MatrixXd S;                    // eq. (5): speech parameters, one row per used frame
  std::vector<Eigen::VectorXd> shapes;  // landmarks of the used frames (image pixels)
  ProcrustesResult gpa;
  double eye_units = 0;                 // eye-corner distance of the mean shape
  size_t plate_j = 0;                   // the used frame the background plate comes from
  std::vector<Eigen::MatrixXf> T;       // per node: shape-free textures, one row per used frame
  std::vector<std::array<double, 6>> photo;  // per node: summed per-channel texture means and s.d.s
  // Long footage (TrainOptions::keep_textures_mb): T holds only the texture
  // PCA's frames; the texture model is fitted before the pass over every
  // frame, which keeps each frame's texture parameters instead.
  bool streamed = false;
  std::vector<Pca> tex_fit;             // streamed: per node, the texture PCA
  std::vector<Eigen::MatrixXd> Bg;      // streamed: per node, texture parameters, one row per used frame
  // TrainOptions::mouth_frames: the used frames kept (in order), and each
  // used frame's place among them or -1.
  std::vector<size_t> kept;
  std::vector<int> kept_at;
};

// The kept frames' texture frame against the footage's own pixels. The round
// trip into a shape-free texture and back out with Catmull-Rom reads kept
// 0.72 of the footage's Laplacian variance at 1x (0.52 bilinear), 0.81 at
// 1.08x and 0.88 at 1.32x; the re-synced mouth of the tuning part's
// presenter-de kept 0.71 at 1.3x and 0.74 at 1.6x (docs/quality.md).
constexpr double kFramesOversample = 1.6;

// One node's appearance model, eqs. (1)-(3), as the cluster stage and the
// report see it.
struct NodeFit {
  Pca shape, tex, app;
  Eigen::MatrixXd X;        // aligned shapes, one row per used frame
  Eigen::MatrixXd Bs, Bg;   // shape and texture parameters
  Eigen::MatrixXd C;        // eq. (3): appearance parameters, one row per used frame
  double ws = 1;            // W_s
};

// The training report as an observer: the stages say what they made, the
// observer keeps what the report shows. The stages run the same without one.
class Observer {
public:
  virtual ~Observer() = default;
  virtual void texture_frame(size_t, int, int, const std::vector<uint8_t> &, const Eigen::VectorXd &) {}
  virtual void appearance(const Work &, size_t, const NodeFit &) {}
  virtual void clusters(size_t, const std::vector<int> &) {}
};

class ReportObserver : public Observer {
public:
  ReportObserver(TrainReport &r, const Work &w) : r_(r) {
    r_.width = w.seqs[0].width;
    r_.height = w.seqs[0].height;
    r_.plate_seq = w.used[w.plate_j].seq;
    r_.plate_frame = w.used[w.plate_j].frame;
    // A few evenly spaced training frames, kept for reconstruction.
    const size_t nshow = std::min<size_t>(4, w.used.size());
    for (size_t i = 0; i < nshow; ++i) show_.push_back((2 * i + 1) * w.used.size() / (2 * nshow));
    r_.frames.resize(nshow);
  }
  void texture_frame(size_t j, int seq, int frame, const std::vector<uint8_t> &rgb,
                     const Eigen::VectorXd &landmarks) override {
    for (size_t i = 0; i < show_.size(); ++i)
      if (show_[i] == j) {
        ReportFrame &rf = r_.frames[i];
        rf.seq = seq;
        rf.frame = frame;
        rf.original = rgb;
        rf.landmarks = landmarks;
      }
  }
  void appearance(const Work &w, size_t ni, const NodeFit &f) override {
    const NodeModel &node = w.m.nodes[ni];
    NodeReport nr;
    nr.name = node.name;
    auto vec = [](const Eigen::VectorXd &v) { return std::vector<double>(v.data(), v.data() + v.size()); };
    nr.shape_lambda = vec(f.shape.lambda);
    nr.texture_lambda = vec(f.tex.lambda);
    nr.appearance_lambda = vec(f.app.lambda);
    nr.shape_total = f.shape.total_variance;
    nr.texture_total = f.tex.total_variance;
    nr.appearance_total = f.app.total_variance;
    nr.c2 = f.C.leftCols(std::min<Eigen::Index>(2, f.C.cols()));
    r_.nodes.push_back(std::move(nr));
    if (ni != 0) return;
    // The root's reconstruction of each report frame from its c alone:
    // b = Q c (eq. (3)), x = x̄ + P_s b_s / W_s, g = ḡ + P_g b_g (eqs. (1)-(2)),
    // placed with the frame's own pose.
    TextureCanvas canvas;
    canvas.resize(node.frame);
    for (size_t i = 0; i < show_.size(); ++i) {
      const size_t j = show_[i];
      const Eigen::VectorXd b = f.app.P * f.C.row(Eigen::Index(j)).transpose();
      const Eigen::VectorXd xs = f.shape.mean + f.shape.P * (b.head(f.Bs.cols()) / f.ws);
      const Eigen::VectorXf gv = (f.tex.mean + f.tex.P * b.tail(f.Bg.cols())).cast<float>();
      Eigen::VectorXd full = w.gpa.aligned[j];
      for (size_t k = 0; k < node.points.size(); ++k) {
        full(2 * node.points[k]) = xs(Eigen::Index(2 * k));
        full(2 * node.points[k] + 1) = xs(Eigen::Index(2 * k + 1));
      }
      const Eigen::VectorXd img = w.gpa.to_image[j].apply(full);
      std::vector<float> p2(node.points.size() * 2);
      for (size_t k = 0; k < node.points.size(); ++k) {
        p2[2 * k] = float(img(2 * node.points[k]));
        p2[2 * k + 1] = float(img(2 * node.points[k] + 1));
      }
      fill_canvas(node.frame, gv.data(), node.tex_sd, node.tex_mean, canvas, true);
      ReportFrame &rf = r_.frames[i];
      rf.reconstruction = rf.original;
      render_texture(node.frame, canvas, p2.data(),
                     ImageView{rf.reconstruction.data(), r_.width, r_.height, size_t(r_.width) * 3, 3, false});
    }
  }
  void clusters(size_t, const std::vector<int> &labels) override { r_.nodes.back().labels = labels; }

private:
  TrainReport &r_;
  std::vector<size_t> show_;
};

void check_sequences(const std::vector<TrainingSequence> &seqs, const TrainOptions &opt, const LandmarkScheme &sch) {
  const int N = sch.n_points;
  if (seqs.empty()) throw Error("training needs at least one sequence");
  opt.features.mfcc.validate();
  if (!(opt.texture_scale >= 0.1 && opt.texture_scale <= 4.0))
    throw Error("texture scale " + std::to_string(opt.texture_scale) + " is outside 0.1-4");
  const int W = seqs[0].width, H = seqs[0].height;
  for (const TrainingSequence &s : seqs) {
    if (s.width != W || s.height != H)
      throw Error("sequence '" + s.name + "' is " + std::to_string(s.width) + "x" + std::to_string(s.height) +
                  ", the first is " + std::to_string(W) + "x" + std::to_string(H));
    if (s.audio.empty()) throw Error("sequence '" + s.name + "' has no audio");
    if (!s.read_frame) throw Error("sequence '" + s.name + "' has no frame reader");
    for (const auto &sh : s.shapes)
      if (sh.size() != 0 && sh.size() != 2 * N)
        throw Error("sequence '" + s.name + "': a shape has " + std::to_string(sh.size() / 2) + " landmarks, scheme '" +
                    sch.name + "' has " + std::to_string(N));
  }
}

// Speech features, eqs. (4)-(5): MFCCs per video frame, the frames used,
// their normalisation statistics and the speech PCA.
void speech_stage(Work &w) {
  const TrainOptions &opt = w.opt;
  const double fps = double(opt.fps_n) / opt.fps_d;
  // Raw MFCCs per video frame of every sequence.
  std::vector<std::vector<Eigen::VectorXf>> raw(w.seqs.size());
  std::vector<std::vector<char>> voiced(w.seqs.size());  // the voice activity detector's decisions
  for (size_t si = 0; si < w.seqs.size(); ++si) {
    const TrainingSequence &s = w.seqs[si];
    FrameFeatures ff(opt.features.mfcc, s.sample_rate, opt.fps_n, opt.fps_d);
    ff.set_voice_activity(opt.features.gating_vad());
    ff.push(s.audio.data(), s.audio.size());
    ff.finish();
    const long n = std::min<long>(ff.frames_ready(), long(s.shapes.size()));
    raw[si].resize(size_t(n));
    voiced[si].resize(size_t(n));
    for (long i = 0; i < n; ++i) {
      raw[si][size_t(i)].resize(ff.dim());
      ff.pull(raw[si][size_t(i)].data());
      voiced[si][size_t(i)] = char(ff.voiced());
    }
  }
  // Frames used: a face and audio.
  for (size_t si = 0; si < w.seqs.size(); ++si)
    for (size_t fi = 0; fi < w.seqs[si].shapes.size(); ++fi) {
      ++w.summary.frames_total;
      if (w.seqs[si].shapes[fi].size() == 0) { ++w.summary.frames_no_face; continue; }
      if (fi >= raw[si].size()) { ++w.summary.frames_unreadable; continue; }
      w.used.push_back({int(si), int(fi)});
    }
  if (int(w.used.size()) < kMinTrainingFrames)
    throw Error("only " + std::to_string(w.used.size()) + " frames have both a face and audio; training needs at least " +
                std::to_string(kMinTrainingFrames) + " (about 400 for a stable model, 700 for good results)");
  const int nf = opt.features.mfcc.n_ceps;
  // The training speech level: the 95th percentile of c0 over all frames.
  float level = 0;
  {
    std::vector<float> c0;
    for (const auto &seqraw : raw)
      for (const auto &f : seqraw) c0.push_back(f(0));
    std::sort(c0.begin(), c0.end());
    level = c0[size_t(0.95 * double(c0.size() - 1))];
  }
  // Per-coefficient statistics: of every frame, or (speech-only CMVN) of the
  // frames within the silence gate of the speech level.
  const bool speech_only = opt.features.norm == FeatureNorm::SpeechCmvn && opt.features.gate_db > 0;
  const float min_c0 = level - float(opt.features.gate_db * std::log(10.0) / 10.0);
  Eigen::VectorXd fmean = Eigen::VectorXd::Zero(nf), fsq = Eigen::VectorXd::Zero(nf);
  long fcount = 0;
  for (const auto &seqraw : raw)
    for (const auto &f : seqraw) {
      if (speech_only && f(0) < min_c0) continue;
      fmean += f.cast<double>(); fsq += f.cast<double>().array().square().matrix(); ++fcount;
    }
  if (fcount == 0) throw Error("no training frame is within the silence gate of the speech level");
  fmean /= double(fcount);
  Eigen::VectorXd fsd = (fsq / double(fcount) - fmean.array().square().matrix()).cwiseMax(1e-8).cwiseSqrt();
  Model &m = w.m;
  m.speech.features = opt.features;
  m.speech.feat_mean = fmean.cast<float>();
  m.speech.feat_sd = fsd.cast<float>();
  m.speech.speech_level = level;

  // Stacked, normalised speech vectors a for every used frame.
  const int ad = m.speech.input_dim();
  Eigen::MatrixXd A(w.used.size(), ad);
  {
    std::vector<std::vector<Eigen::VectorXf>> stacked(w.seqs.size());
    for (size_t si = 0; si < w.seqs.size(); ++si) {
      SpeechPipeline sp(opt.features, m.speech.feat_mean, m.speech.feat_sd, m.speech.speech_level, fps, nullptr);
      Eigen::VectorXf a(ad);
      for (size_t fi = 0; fi < raw[si].size(); ++fi) {
        sp.push(raw[si][fi].data(), voiced[si][fi] != 0);
        while (sp.ready() > 0) { sp.pull(a.data(), nullptr); stacked[si].push_back(a); }
      }
      sp.finish();
      while (sp.ready() > 0) { sp.pull(a.data(), nullptr); stacked[si].push_back(a); }
    }
    for (size_t j = 0; j < w.used.size(); ++j)
      A.row(Eigen::Index(j)) = stacked[size_t(w.used[j].seq)][size_t(w.used[j].frame)].cast<double>().transpose();
  }
  w.speech = fit_pca(A, opt.speech_keep, opt.max_speech_modes);
  m.speech.pca = to_float(w.speech);
  w.summary.speech_modes = w.speech.modes();
  w.summary.speech_kept = w.speech.kept_fraction();
  w.S = (A.rowwise() - w.speech.mean.transpose()) * w.speech.P;  // eq. (5), one row per frame
}

// Shapes: generalised Procrustes on the root's landmarks, the mean pose, and
// the background plate's frame: the most closed mouth with the pose nearest
// the mean (so the plate's own jaw never shows below the synthesised one).
void shapes_and_plate(Work &w) {
  w.shapes.reserve(w.used.size());
  for (const Ref &r : w.used) w.shapes.push_back(w.seqs[size_t(r.seq)].shapes[size_t(r.frame)]);
  w.gpa = generalized_procrustes(w.shapes);
  Model &m = w.m;
  {
    Similarity mp{0, 0, 0, 0};
    for (const Similarity &t : w.gpa.to_image) { mp.a += t.a; mp.b += t.b; mp.tx += t.tx; mp.ty += t.ty; }
    const double k = double(w.gpa.to_image.size());
    mp.a /= k; mp.b /= k; mp.tx /= k; mp.ty /= k;
    m.pose = mp;
  }
  w.eye_units = eye_distance(w.gpa.mean, w.sch);
  double best = 1e300;
  for (size_t j = 0; j < w.used.size(); ++j) {
    const Similarity &t = w.gpa.to_image[j];
    const double pose_dev = std::hypot(t.tx - m.pose.tx, t.ty - m.pose.ty) / (m.pose.scale() * w.eye_units) +
                            std::abs(t.scale() / m.pose.scale() - 1.0) +
                            std::abs(std::atan2(t.b, t.a) - std::atan2(m.pose.b, m.pose.a));
    const double score = openness(w.shapes[j], w.sch) + 0.5 * pose_dev;
    if (score < best) { best = score; w.plate_j = j; }
  }
}

// Each node's texture frame (its mean shape, triangulated).
void texture_frames(Work &w) {
  const size_t nn = w.sch.nodes.size();
  w.m.nodes.resize(nn);
  w.T.resize(nn);
  w.photo.assign(nn, std::array<double, 6>{0, 0, 0, 0, 0, 0});
  for (size_t ni = 0; ni < nn; ++ni) {
    const NodeDef &def = w.sch.nodes[ni];
    NodeModel &node = w.m.nodes[ni];
    node.name = def.name;
    node.parent = def.parent;
    node.points = def.points;
    node.photometric = w.opt.photometric;
    const double px = def.texture_px * w.opt.texture_scale;
    node.px_per_unit = px / w.eye_units;
    const float feather = ni == 0 ? 2.0f : float(0.08 * px);
    node.frame = make_texture_frame(subset(w.gpa.mean, def.points), node.px_per_unit, 3, feather);
    if (ni > 0 && !w.kept.empty()) {
      // The kept frames' own texture frame: the footage's pixels per aligned
      // unit (its mean pose's scale) times kFramesOversample, so that the
      // footage's detail survives the two resamplings (in, and out again);
      // never coarser than the PCA's.
      const double fpx = std::max(node.px_per_unit, w.m.pose.scale() * kFramesOversample);
      node.frames.frame = make_texture_frame(subset(w.gpa.mean, def.points), fpx, 3,
                                             float(0.08 * fpx * w.eye_units));
    }
  }
  double bytes = 0;
  for (const NodeModel &node : w.m.nodes) bytes += double(w.used.size()) * 3.0 * node.frame.samples() * sizeof(float);
  w.streamed = w.opt.max_pca_frames > 0 && w.used.size() > size_t(w.opt.max_pca_frames) &&
               bytes > w.opt.keep_textures_mb * 1048576.0;
  for (size_t ni = 0; ni < nn; ++ni)
    w.T[ni].resize(Eigen::Index(w.streamed ? size_t(w.opt.max_pca_frames) : w.used.size()),
                   3 * w.m.nodes[ni].frame.samples());
  if (w.streamed) {
    w.tex_fit.resize(nn);
    w.Bg.resize(nn);
  }
}

// The used frame the texture PCA's r-th row comes from: evenly spaced.
size_t pca_frame(const Work &w, int r) {
  return size_t(double(r) * double(w.used.size()) / w.opt.max_pca_frames);
}

// Calls use(j, frame) for each used frame j of `order`, in order, while a
// second thread reads (decodes, or renders for the virtual speaker) the next
// one into the other of two buffers. The same reads and the same work in
// the same order as one thread doing both: the model is the same bytes.
template <class Read, class Use>
void frames_read_ahead(const std::vector<size_t> &order, const Read &read, const Use &use) {
  if (order.empty()) return;
  std::vector<uint8_t> buf[2];
  read(order[0], buf[0]);
  for (size_t k = 0; k < order.size(); ++k) {
    auto use_this = [&] { use(order[k], buf[k % 2]); };
    if (k + 1 < order.size())
      alongside([&] { read(order[k + 1], buf[(k + 1) % 2]); }, use_this);
    else
      use_this();
  }
}

// One pass over the footage: every used frame's shape-free texture per node
// (section 4.1), photometrically normalised, and the plate.
void texture_pass(Work &w, Observer &obs) {
  const int W = w.seqs[0].width, H = w.seqs[0].height;
  const size_t nn = w.m.nodes.size();
  const std::vector<uint8_t> *frame = nullptr;  // the frame being sampled
  std::vector<float> pts, row;  // row: one texture, copied into the column-major matrix
  auto read = [&](size_t j, std::vector<uint8_t> &rgb) {
    const int si = w.used[j].seq, fi = w.used[j].frame;
    rgb.assign(size_t(W) * H * 3, 0);
    if (!w.seqs[size_t(si)].read_frame(fi, rgb) || rgb.size() != size_t(W) * H * 3)
      throw Error("sequence '" + w.seqs[size_t(si)].name + "': cannot read frame " + std::to_string(fi));
  };
  // One node's shape-free texture of frame j (in rgb), photometrically
  // normalised, into row; its mean and s.d. into mu, sd.
  auto texture = [&](size_t j, size_t ni, float *mu, float *sd) {
    const NodeModel &node = w.m.nodes[ni];
    const ConstImageView img{frame->data(), W, H, size_t(W) * 3, 3};
    const Eigen::VectorXd sub = subset(w.shapes[j], node.points);
    pts.resize(size_t(sub.size()));
    for (Eigen::Index k = 0; k < sub.size(); ++k) pts[size_t(k)] = float(sub(k));
    row.resize(size_t(w.T[ni].cols()));
    sample_texture(node.frame, img, pts.data(), row.data());
    if (w.opt.photometric == Photometric::MeanVariance) normalise_texture(row.data(), node.frame.samples(), mu, sd);
  };
  // A kept frame of a child node: its texture in the frames' own texture
  // frame, read with Catmull-Rom (sharper than bilinear), and its statistics.
  std::vector<float> sharp;
  auto keep = [&](size_t j, size_t ni) {
    NodeModel::Frames &f = w.m.nodes[ni].frames;
    const ConstImageView img{frame->data(), W, H, size_t(W) * 3, 3};
    sharp.resize(size_t(3) * size_t(f.frame.samples()));
    sample_texture(f.frame, img, pts.data(), sharp.data(), true);
    uint8_t *dst = &f.tex[size_t(w.kept_at[j]) * sharp.size()];
    for (size_t k = 0; k < sharp.size(); ++k) dst[k] = uint8_t(std::lround(std::clamp(sharp[k], 0.0f, 255.0f)));
    float mu[3], sd[3];
    normalise_texture(sharp.data(), f.frame.samples(), mu, sd);
    for (int k = 0; k < 3; ++k) {
      f.stats[6 * size_t(w.kept_at[j]) + size_t(k)] = mu[k];
      f.stats[6 * size_t(w.kept_at[j]) + 3 + size_t(k)] = sd[k];
    }
  };
  for (size_t ni = 1; ni < nn; ++ni) {
    NodeModel::Frames &f = w.m.nodes[ni].frames;
    f.count = int(w.kept.size());
    f.tex.assign(w.kept.size() * 3 * size_t(f.frame.samples()), 0);
    f.stats.assign(w.kept.size() * 6, 0.0f);
    f.seq.clear();
    f.index.clear();
    for (size_t j : w.kept) {
      f.seq.push_back(w.used[j].seq);
      f.index.push_back(w.used[j].frame);
    }
  }
  std::vector<Eigen::RowVectorXf> mean_f(nn);
  std::vector<Eigen::MatrixXf> P_f(nn);
  if (w.streamed) {
    // First pass: the texture PCA's frames only, then the texture model.
    std::vector<size_t> order;
    for (int r = 0; r < w.opt.max_pca_frames; ++r) order.push_back(pca_frame(w, r));
    int r = 0;
    frames_read_ahead(order, read, [&](size_t j, const std::vector<uint8_t> &rgb) {
      frame = &rgb;
      for (size_t ni = 0; ni < nn; ++ni) {
        float mu[3], sd[3];
        texture(j, ni, mu, sd);
        w.T[ni].row(r) = Eigen::Map<Eigen::RowVectorXf>(row.data(), Eigen::Index(row.size()));
      }
      ++r;
      if (w.opt.progress) w.opt.progress("texture basis", double(r) / w.opt.max_pca_frames);
    });
    for (size_t ni = 0; ni < nn; ++ni) {
      w.tex_fit[ni] = fit_pca(w.T[ni], w.opt.texture_keep, w.opt.max_texture_modes);
      w.T[ni].resize(0, 0);
      mean_f[ni] = w.tex_fit[ni].mean.cast<float>().transpose();
      P_f[ni] = w.tex_fit[ni].P.cast<float>();
      w.Bg[ni].resize(Eigen::Index(w.used.size()), w.tex_fit[ni].P.cols());
    }
  }
  std::vector<size_t> all(w.used.size());
  for (size_t j = 0; j < all.size(); ++j) all[j] = j;
  frames_read_ahead(all, read, [&](size_t j, const std::vector<uint8_t> &rgb) {
      const int si = w.used[j].seq, fi = w.used[j].frame;
      frame = &rgb;
      if (j == w.plate_j) { w.m.plate.width = W; w.m.plate.height = H; w.m.plate.rgb = rgb; }
      obs.texture_frame(j, si, fi, rgb, w.shapes[j]);
      for (size_t ni = 0; ni < nn; ++ni) {
        float mu[3], sd[3];
        texture(j, ni, mu, sd);
        if (w.opt.photometric == Photometric::MeanVariance)
          for (int k = 0; k < 3; ++k) { w.photo[ni][size_t(k)] += mu[k]; w.photo[ni][size_t(3 + k)] += sd[k]; }
        if (ni > 0 && w.kept_at[j] >= 0) keep(j, ni);  // pts: this node's points in frame j
        const Eigen::Map<Eigen::RowVectorXf> g(row.data(), Eigen::Index(row.size()));
        if (w.streamed)
          w.Bg[ni].row(Eigen::Index(j)) = ((g - mean_f[ni]) * P_f[ni]).cast<double>();
        else
          w.T[ni].row(Eigen::Index(j)) = g;
      }
      if (w.opt.progress) w.opt.progress("textures", double(j + 1) / w.used.size());
  });
}

// The rest pose, lips together: the mean c of the frames whose lips touch
// (inner-lip openness below kRestOpenness, and among the least open fifth of
// the frames, for a speaker whose lips touch in most frames), or, when the
// footage has fewer than three, the shape model's mean shape with the inner
// lips closed and the texture of the least open twentieth.
void rest_pose(Work &w, size_t ni, const NodeFit &f) {
  NodeModel &node = w.m.nodes[ni];
  const LandmarkScheme &sch = w.sch;
  std::vector<size_t> closed;
  std::vector<std::pair<double, size_t>> by_open;
  for (size_t j = 0; j < w.used.size(); ++j) by_open.push_back({openness(w.shapes[j], sch), j});
  std::vector<std::pair<double, size_t>> sorted = by_open;
  std::sort(sorted.begin(), sorted.end());
  const double limit = std::min(kRestOpenness, sorted[sorted.size() / 5].first);
  for (const auto &p : by_open)
    if (p.first < kRestOpenness && p.first <= limit) closed.push_back(p.second);
  if (closed.size() >= 3) {
    Eigen::VectorXd acc = Eigen::VectorXd::Zero(f.C.cols());
    for (size_t j : closed) acc += f.C.row(Eigen::Index(j)).transpose();
    node.rest_c = (acc / double(closed.size())).cast<float>();
    if (ni == 0) w.summary.rest_pose = "the mean of " + std::to_string(closed.size()) + " frames with the lips together";
    return;
  }
  // The most probable shape under the shape model (b ~ N(0, diag λ)) whose
  // inner lips touch: the gap is linear in b, gap(b) = gap0 + gᵀb, and the
  // least-norm b in standard deviations with gap(b) = 0 is b = −gap0 Λg / (gᵀΛg).
  const std::vector<std::pair<int, int>> lips = inner_lip_rows(node.points, sch);
  auto gap = [&](auto col) {
    double g = 0;
    for (const auto &[up, lo] : lips) g += col(lo) - col(up);
    return g;
  };
  const double gap0 = gap([&](Eigen::Index i) { return f.shape.mean(i); });
  Eigen::VectorXd g(f.shape.P.cols());
  for (Eigen::Index k = 0; k < g.size(); ++k) g(k) = gap([&](Eigen::Index i) { return f.shape.P(i, k); });
  const Eigen::VectorXd lg = f.shape.lambda.cwiseProduct(g);
  const double denom = g.dot(lg);
  const Eigen::VectorXd bs = denom > 1e-12 ? Eigen::VectorXd(-gap0 * lg / denom) : Eigen::VectorXd::Zero(g.size());
  const size_t k = std::max<size_t>(1, sorted.size() / 20);
  Eigen::VectorXd bg = Eigen::VectorXd::Zero(f.Bg.cols());
  for (size_t i = 0; i < k; ++i) bg += f.Bg.row(Eigen::Index(sorted[i].second)).transpose();
  bg /= double(k);
  Eigen::VectorXd b(bs.size() + bg.size());
  b << f.ws * bs, bg;
  node.rest_c = (f.app.P.transpose() * b).cast<float>();  // eq. (3): c = Q^T b
  if (ni == 0)
    w.summary.rest_pose = "made from the shape model (only " + std::to_string(closed.size()) +
                          " frames have the lips together)";
}

// A node's appearance model, eqs. (1)-(3): shape PCA, texture PCA, the
// combined PCA of the weighted parameters; its rest pose and how well it fits.
NodeFit appearance_model(Work &w, size_t ni, NodeSummary &ns) {
  const TrainOptions &opt = w.opt;
  NodeModel &node = w.m.nodes[ni];
  const size_t nused = w.used.size();
  NodeFit f;
  for (int k = 0; k < 3; ++k) {
    node.tex_mean[k] = opt.photometric == Photometric::MeanVariance ? float(w.photo[ni][size_t(k)] / nused) : 0.0f;
    node.tex_sd[k] = opt.photometric == Photometric::MeanVariance ? float(w.photo[ni][size_t(3 + k)] / nused) : 1.0f;
  }
  f.X.resize(Eigen::Index(nused), Eigen::Index(2 * node.points.size()));
  for (size_t j = 0; j < nused; ++j) f.X.row(Eigen::Index(j)) = subset(w.gpa.aligned[j], node.points).transpose();
  f.shape = fit_pca(f.X, opt.shape_keep);
  // Texture PCA over at most max_pca_frames evenly spaced frames (the Gram
  // trick costs frames^2 x pixels); every frame is then projected onto it.
  if (w.streamed) {  // fitted and projected in texture_pass
    f.tex = std::move(w.tex_fit[ni]);
    f.Bg = std::move(w.Bg[ni]);
  } else {
    Eigen::MatrixXf &T = w.T[ni];
    const Eigen::Index nfr = T.rows();
    if (opt.max_pca_frames > 0 && nfr > opt.max_pca_frames) {
      Eigen::MatrixXf sub(opt.max_pca_frames, T.cols());
      for (int r = 0; r < opt.max_pca_frames; ++r) sub.row(r) = T.row(Eigen::Index(pca_frame(w, r)));
      f.tex = fit_pca(sub, opt.texture_keep, opt.max_texture_modes);
    } else {
      f.tex = fit_pca(T, opt.texture_keep, opt.max_texture_modes);
    }
    f.Bg = ((T.rowwise() - f.tex.mean.cast<float>().transpose()) * f.tex.P.cast<float>()).cast<double>();
    T.resize(0, 0);
  }
  f.Bs = (f.X.rowwise() - f.shape.mean.transpose()) * f.shape.P;
  f.ws = std::sqrt(std::max(f.tex.lambda.sum(), 1e-12) / std::max(f.shape.lambda.sum(), 1e-12));
  Eigen::MatrixXd B(f.Bs.rows(), f.Bs.cols() + f.Bg.cols());
  B << f.ws * f.Bs, f.Bg;
  f.app = fit_pca(B, opt.appearance_keep);
  f.app.mean.setZero();  // b has zero mean by construction; eq. (3) is c = Q^T b
  f.C = B * f.app.P;     // eq. (3), one row per frame
  rest_pose(w, ni, f);
  if (ni > 0 && !w.kept.empty()) {  // the kept frames' place in appearance space
    node.frames.c.resize(w.kept.size() * size_t(f.C.cols()));
    for (size_t q = 0; q < w.kept.size(); ++q)
      for (Eigen::Index k = 0; k < f.C.cols(); ++k)
        node.frames.c[q * size_t(f.C.cols()) + size_t(k)] = float(f.C(Eigen::Index(w.kept[q]), k));
  }
  node.shape = to_float(f.shape);
  node.texture = to_float(f.tex);
  round_to_half(node.texture.P);  // as the model file keeps it (docs/model-format.md)
  node.ws = f.ws;
  node.combined = to_float(f.app);
  ns.shape_modes = f.shape.modes(); ns.shape_kept = f.shape.kept_fraction();
  ns.texture_modes = f.tex.modes(); ns.texture_kept = f.tex.kept_fraction();
  ns.appearance_modes = f.app.modes(); ns.appearance_kept = f.app.kept_fraction();
  const Eigen::MatrixXd Brec = f.C * f.app.P.transpose();
  const Eigen::MatrixXd xs = Brec.leftCols(f.Bs.cols()) / f.ws * f.shape.P.transpose();
  const Eigen::MatrixXd xe = (f.X.rowwise() - f.shape.mean.transpose()) - xs;
  ns.shape_fit_px = std::sqrt(xe.array().square().mean() * 2.0) * w.m.pose.scale();
  const Eigen::MatrixXd ge = f.Bg - Brec.rightCols(f.Bg.cols());  // error in the texture PCA's subspace
  const double sd = (node.tex_sd[0] + node.tex_sd[1] + node.tex_sd[2]) / 3.0;
  ns.texture_fit = std::sqrt(ge.array().square().sum() / (double(ge.rows()) * 3 * node.frame.samples()) +
                             std::max(0.0, f.tex.total_variance - f.tex.lambda.sum()) / (3.0 * node.frame.samples())) *
                   sd;
  return f;
}

// Sections 4.2-4.3: a Gaussian mixture over c initialised by k-means, W_c
// (eq. (6)), and the joint PCA of appearance and speech per cluster (eq. (7)).
void clusters(Work &w, size_t ni, const NodeFit &f, NodeSummary &ns, Observer &obs) {
  const TrainOptions &opt = w.opt;
  NodeModel &node = w.m.nodes[ni];
  const size_t nused = w.used.size();
  const Eigen::MatrixXd &C = f.C;
  const int kmax = std::max(1, int(nused) / std::max(1, opt.min_frames_per_cluster));
  const int k = std::min(opt.clusters, kmax);
  const KMeansResult km = kmeans(C, k, opt.seed + ni);
  const Gmm gmm = fit_gmm(C, km, 50, 1e-3, 2);
  const int kk = int(gmm.means.rows());
  // Too few frames for the clusters asked for (or the default): said, with
  // what was built. A mixture that merges a cluster or two of plenty of
  // frames is ordinary, and not a warning.
  if (kmax < opt.clusters)
    w.summary.warnings.push_back(
        "node '" + node.name + "': " + std::to_string(nused) + " frames made " + std::to_string(kk) +
        " clusters, fewer than " + (opt.clusters_given ? "the " + std::to_string(opt.clusters) + " asked for"
                                                         : "the default " + std::to_string(opt.clusters)) +
        " (a cluster needs " + std::to_string(opt.min_frames_per_cluster) + " frames or more" +
        (kk < k ? "; the mixture merged " + std::to_string(k - kk) + " of " + std::to_string(k) + " that k-means found" : "") +
        "): more footage gives more");
  node.wc = std::sqrt(w.speech.lambda.sum() / std::max(f.app.lambda.sum(), 1e-12));  // eq. (6)
  const int nc = f.app.modes(), nsd = w.speech.modes();
  const Eigen::RowVectorXd c_sd_all = (C.array().square().colwise().mean()).sqrt();
  std::vector<std::vector<int>> members(static_cast<size_t>(kk));
  for (size_t j = 0; j < nused; ++j) members[size_t(gmm.labels[j])].push_back(int(j));
  obs.clusters(ni, gmm.labels);
  for (int ci = 0; ci < kk; ++ci) {
    const auto &mem = members[size_t(ci)];
    if (mem.empty()) continue;
    Eigen::MatrixXd M(Eigen::Index(mem.size()), nc + nsd);
    for (size_t r = 0; r < mem.size(); ++r) {
      M.row(Eigen::Index(r)).head(nc) = node.wc * C.row(mem[r]);  // W_c c_j
      M.row(Eigen::Index(r)).tail(nsd) = w.S.row(mem[r]);         // s_j
    }
    Cluster cl;
    cl.size = uint32_t(mem.size());
    const Pca cp = fit_pca(M, opt.cluster_keep);  // eq. (7)
    cl.mean = cp.mean.cast<float>();
    cl.R = cp.P.cast<float>();
    cl.lambda = cp.lambda.cast<float>();
    Eigen::RowVectorXd csd(nc);
    for (int d = 0; d < nc; ++d) {
      double v = 0;
      for (int r : mem) { const double e = C(r, d) - cp.mean(d) / node.wc; v += e * e; }
      csd(d) = std::max(std::sqrt(v / double(mem.size())), 0.05 * c_sd_all(d));
    }
    cl.c_sd = csd.transpose().cast<float>();
    node.clusters.push_back(std::move(cl));
    ns.cluster_sizes.push_back(int(mem.size()));
  }
}

void describe(Work &w) {
  const TrainOptions &opt = w.opt;
  TrainSummary &summary = w.summary;
  if (summary.frames_used = int(w.used.size()); summary.frames_used < 400)
    summary.warnings.push_back(std::to_string(summary.frames_used) +
                               " training frames: the paper found models unstable below about 400 frames and good "
                               "from about 700 (30 s of speech at 25 fps)");
  Model &m = w.m;
  m.meta["scheme"] = w.sch.name;
  m.meta["fps"] = std::to_string(opt.fps_n) + "/" + std::to_string(opt.fps_d);
  m.meta["frames"] = std::to_string(summary.frames_used);
  m.meta["features"] = opt.features.to_string();
  m.meta["generator"] = "speechface " SPEECHFACE_VERSION;
  std::ostringstream o;
  o << "clusters:";
  for (const auto &n : summary.nodes) o << " " << n.name << "=" << n.cluster_sizes.size();
  o << " speech_modes=" << summary.speech_modes;
  m.meta["summary"] = o.str();
  // The offsets taken out of the speech (train/speech_offset.h), when any was.
  if (std::any_of(summary.speech_shift_s.begin(), summary.speech_shift_s.end(), [](double x) { return x != 0.0; })) {
    std::ostringstream so;
    so.setf(std::ios::fixed);
    so.precision(3);
    for (size_t i = 0; i < summary.speech_shift_s.size(); ++i) so << (i ? " " : "") << summary.speech_shift_s[i];
    m.meta["speech_offset"] = so.str();
  }
}

// Motion from any voice (synth/motion.h): the stage's mouth features over
// each sequence's speech and the speaker's own over the same used frames,
// as quantiles.
void shared_motion(Work &w) {
  const std::shared_ptr<const Model> &stage = w.opt.motion_stage;
  if (stage->scheme_name != w.sch.name)
    throw Error("the shared motion stage uses landmark scheme '" + stage->scheme_name + "', the footage '" + w.sch.name + "'");
  constexpr int F = SharedMotion::kFeatures;
  std::vector<std::vector<float>> per_seq(w.seqs.size());
  std::vector<float> st[F], own[F];
  for (size_t j = 0; j < w.used.size(); ++j) {
    const Ref &r = w.used[j];
    const TrainingSequence &seq = w.seqs[size_t(r.seq)];
    std::vector<float> &sf = per_seq[size_t(r.seq)];
    if (sf.empty())
      sf = stage_features(stage, seq.audio, seq.sample_rate, w.opt.fps_n, w.opt.fps_d, long(seq.shapes.size()));
    float f[F];
    motion_features(w.shapes[j].data(), w.sch, f);
    bool ok = true;
    for (int k = 0; k < F; ++k) ok = ok && std::isfinite(f[k]) && std::isfinite(sf[size_t(r.frame) * F + size_t(k)]);
    if (!ok) continue;
    for (int k = 0; k < F; ++k) {
      st[k].push_back(sf[size_t(r.frame) * F + size_t(k)]);
      own[k].push_back(f[k]);
    }
  }
  SharedMotion &sm = w.m.shared;
  sm.stage = stage;
  sm.q_stage.clear();
  sm.q_own.clear();
  for (int k = 0; k < F; ++k) {
    const std::vector<float> qs = quantiles(st[k]), qo = quantiles(own[k]);
    sm.q_stage.insert(sm.q_stage.end(), qs.begin(), qs.end());
    sm.q_own.insert(sm.q_own.end(), qo.begin(), qo.end());
  }
  // Whose voice (VoiceMatch): the voiced frames' statistics, then the
  // distance's 95th percentile over the training speech once a window is full.
  const FeatureOptions &fo = w.m.speech.features;
  const double fps = double(w.opt.fps_n) / w.opt.fps_d;
  const int nf = fo.mfcc.n_ceps;
  std::vector<float> all;  // every voiced frame's MFCCs, in order, nf a frame
  double log2_f0 = 0;      // summed over the counted frames with a clear period
  uint64_t pitched = 0;
  for (const TrainingSequence &seq : w.seqs) {
    FrameFeatures ff(fo.mfcc, seq.sample_rate, w.opt.fps_n, w.opt.fps_d);
    ff.set_voice_activity(fo.gating_vad());
    ff.set_pitch(true);
    ff.push(seq.audio.data(), seq.audio.size());
    ff.finish();
    VoiceMatch gate(nf, fps);
    std::vector<float> f(static_cast<size_t>(nf), 0.0f);
    while (ff.frames_ready() > 0) {
      ff.pull(f.data());
      if (!gate.add(f.data(), ff.voiced())) continue;
      all.insert(all.end(), f.begin(), f.end());
      if (ff.pitch_hz() > 0) {
        log2_f0 += std::log2(ff.pitch_hz());
        ++pitched;
      }
    }
  }
  // The voice's pitch, where enough frames have a clear period to know it by
  // (VoiceMatch: as many as it needs to tell, in each half of the speech).
  sm.voice_pitch_hz = 0;
  sm.voice_pitch_frames = pitched;
  if (pitched >= uint64_t(2 * VoiceMatch::kPitchFrames))
    sm.voice_pitch_hz = std::clamp(std::exp2(log2_f0 / double(pitched)), Pitch::kMinHz, Pitch::kMaxHz);
  const size_t total = all.size() / size_t(nf), half = total / 2;
  if (total < size_t(2 * VoiceMatch::kWindow)) {  // two halves of a window each: too little to know the voice by
    sm = SharedMotion{};
    w.summary.warnings.push_back("no shared motion: " + std::to_string(total) + " frames of voice in the training speech, " +
                                 std::to_string(2 * VoiceMatch::kWindow) +
                                 " needed to know the speaker's voice by; the model follows its own speaker only");
    return;
  }
  auto stats = [&](size_t from, size_t to, VecF &mean, VecF &sd) {
    Eigen::VectorXd s1 = Eigen::VectorXd::Zero(nf), s2 = Eigen::VectorXd::Zero(nf);
    for (size_t k = from; k < to; ++k)
      for (int i = 0; i < nf; ++i) {
        const double v = all[k * size_t(nf) + size_t(i)];
        s1(i) += v;
        s2(i) += v * v;
      }
    const double n = double(std::max<size_t>(to - from, 1));
    mean = (s1 / n).cast<float>();
    sd = (s2 / n - (s1 / n).cwiseProduct(s1 / n)).cwiseMax(1e-8).cwiseSqrt().cast<float>();
  };
  stats(0, total, sm.voice_mean, sm.voice_sd);
  // After n frames of voice, n = 1 .. kWindow: trajectories starting every
  // second of voice, and from kWindow on each run as a whole. Held out: each
  // half of the training voice against the other half's statistics, which
  // is what new speech of the same voice meets (in-sample distances are
  // too small, the more so the shorter the footage).
  constexpr int W = VoiceMatch::kWindow;
  VecF mean_a, sd_a, mean_b, sd_b;
  stats(0, half, mean_a, sd_a);
  stats(half, total, mean_b, sd_b);
  std::vector<std::vector<double>> dist(W);
  auto trajectories = [&](size_t from, size_t to, const VecF &mean, const VecF &sd) {
    for (size_t start = from; start + W <= to || start == from; start += 25) {
      VoiceMatch vmatch(nf, fps);
      for (size_t k = start; k < to && (k < start + W || start == from); ++k) {
        vmatch.add(&all[k * size_t(nf)], true);
        dist[size_t(std::min<long>(vmatch.frames(), W) - 1)].push_back(vmatch.distance(mean, sd));
      }
    }
  };
  trajectories(0, half, mean_b, sd_b);
  trajectories(half, total, mean_a, sd_a);
  sm.voice_ref.resize(W);
  for (int k = 0; k < W; ++k) {
    std::vector<double> &d = dist[size_t(k)];
    if (d.empty()) d = dist[size_t(k - 1)];  // cannot be empty at 0: count >= W
    std::sort(d.begin(), d.end());
    sm.voice_ref(k) = float(std::max(1e-3, d[size_t(0.95 * double(d.size() - 1))]));
  }
  auto span = [](const std::vector<float> &q, int k) {
    const float *p = &q[size_t(k) * SharedMotion::kQuantiles];
    char b[64];
    std::snprintf(b, sizeof b, "%.3f-%.3f-%.3f", p[3], p[SharedMotion::kQuantiles / 2], p[SharedMotion::kQuantiles - 4]);
    return std::string(b);
  };
  w.summary.shared_motion = "openness (5th-50th-95th percentile) stage " + span(sm.q_stage, 0) + " -> speaker " +
                            span(sm.q_own, 0) + ", width " + span(sm.q_stage, 1) + " -> " + span(sm.q_own, 1) +
                            ", over " + std::to_string(st[0].size()) + " frames; the voice's own distance " +
                            std::to_string(sm.voice_ref(W - 1)).substr(0, 5) + " (95th percentile; " +
                            std::to_string(sm.voice_ref(24)).substr(0, 5) + " after 1 s)" +
                            (sm.voice_pitch_hz > 0
                                 ? "; the voice's pitch " + std::to_string(int(std::lround(sm.voice_pitch_hz))) +
                                       " Hz (" + std::to_string(pitched) + " frames with a clear period)"
                                 : "; the voice's pitch not known (" + std::to_string(pitched) +
                                       " frames with a clear period, " + std::to_string(2 * VoiceMatch::kPitchFrames) +
                                       " needed)");
}

}  // namespace

// Where each sequence's speech sits against its picture (train/speech_offset.h),
// said in summary; returns the sequences with the offsets taken out of their
// speech, or none when every sequence trains as recorded.
std::vector<TrainingSequence> speech_offsets(const std::vector<TrainingSequence> &seqs, const TrainOptions &opt,
                                             const LandmarkScheme &sch, TrainSummary &summary) {
  std::vector<TrainingSequence> out;
  const double frame_s = double(opt.fps_d) / double(opt.fps_n);
  auto ms = [](double s) {
    std::ostringstream o;
    o << std::showpos << std::lround(1000.0 * s) << " ms";
    return o.str();
  };
  for (size_t si = 0; si < seqs.size(); ++si) {
    const TrainingSequence &s = seqs[si];
    const std::string name =
        seqs.size() > 1 ? (s.name.empty() ? "sequence " + std::to_string(si + 1) : s.name) + ": " : "";
    double shift = opt.speech_offset_auto ? 0.0 : opt.speech_offset_s;
    if (opt.speech_offset_auto) {
      std::vector<double> open(s.shapes.size(), std::nan(""));
      for (size_t f = 0; f < s.shapes.size(); ++f)
        if (s.shapes[f].size() == Eigen::Index(2 * sch.n_points)) open[f] = lipsync::openness(s.shapes[f].data(), sch);
      const SpeechOffset so = measure_speech_offset(s.audio, s.sample_rate, opt.features.mfcc, opt.fps_n,
                                                    opt.fps_d, open, opt.speech_natural_lag_s);
      std::ostringstream l;
      l.setf(std::ios::fixed);
      l.precision(2);
      if (!so.measured) {
        l << "not measured (fewer than " << speech_offset_min_frames(opt.fps_n, opt.fps_d) << " frames with a face, "
          << int(SpeechOffset::kMinSeconds) << " s): trained as recorded";
      } else if (so.clear()) {
        shift = so.offset() * frame_s;
        const std::string late = ms(std::abs(shift)).substr(1) + (shift > 0 ? " late" : " early");
        l << late << ": it predicts the mouth best at " << ms(so.lag * frame_s) << " (r " << so.r_best << "), against "
          << so.r_natural << " at " << ms(so.natural * frame_s)
          << ", where speech in step does; put in step before training";
        summary.warnings.push_back(name + "the speech was " + late +
                                   " against the picture and was put in step before training; check the footage's "
                                   "sync (--speech-offset 0 trains on it as recorded)");
      } else if (so.lag == so.natural) {
        l << "in step: it predicts the mouth best at " << ms(so.lag * frame_s) << " (r " << so.r_best
          << "), as speech in step does";
      } else {
        l << "not clearly out of step: it predicts the mouth best at " << ms(so.lag * frame_s) << " (r "
          << so.r_best << "), and " << so.r_natural << " at " << ms(so.natural * frame_s)
          << ", where speech in step does; trained as recorded";
      }
      summary.speech_offset.push_back(name + l.str());
    } else if (shift != 0.0) {
      summary.speech_offset.push_back(name + ms(shift) + " (--speech-offset) taken out of the speech");
    }
    summary.speech_shift_s.push_back(shift);
    const long samples = std::lround(shift * double(s.sample_rate));
    if (samples == 0) continue;
    if (out.empty()) out = seqs;
    out[si].audio = shift_speech(s.audio, samples);
  }
  return out;
}

Model train_model(const std::vector<TrainingSequence> &seqs, const TrainOptions &opt, TrainSummary *out_summary,
                  TrainReport *report) {
  const auto t0 = std::chrono::steady_clock::now();
  const LandmarkScheme &sch = scheme_by_name(opt.scheme);
  check_sequences(seqs, opt, sch);
  TrainSummary offsets;
  const std::vector<TrainingSequence> shifted = speech_offsets(seqs, opt, sch, offsets);
  Work w(shifted.empty() ? seqs : shifted, opt, sch);
  w.summary.speech_offset = std::move(offsets.speech_offset);
  w.summary.speech_shift_s = std::move(offsets.speech_shift_s);
  w.summary.warnings = std::move(offsets.warnings);
  Model &m = w.m;
  m.scheme_name = sch.name;
  m.frame_width = seqs[0].width;
  m.frame_height = seqs[0].height;
  m.fps_n = opt.fps_n;
  m.fps_d = opt.fps_d;
  m.smoothing = opt.smoothing;
  auto progress = [&](const char *stage, double f) { if (opt.progress) opt.progress(stage, f); };

  speech_stage(w);
  progress("speech", 1.0);
  shapes_and_plate(w);
  progress("shapes", 1.0);
  // The frames kept for texture=frames: all, or evenly spaced.
  w.kept_at.assign(w.used.size(), -1);
  if (opt.mouth_frames > 0 && sch.nodes.size() > 1) {
    const size_t keep = std::min(w.used.size(), size_t(opt.mouth_frames));
    for (size_t q = 0; q < keep; ++q) {
      const size_t j = size_t(double(q) * double(w.used.size()) / double(keep));
      w.kept_at[j] = int(w.kept.size());
      w.kept.push_back(j);
    }
  }
  texture_frames(w);
  Observer none;
  std::unique_ptr<ReportObserver> rep;
  if (report) rep = std::make_unique<ReportObserver>(*report, w);
  Observer &obs = rep ? static_cast<Observer &>(*rep) : none;
  texture_pass(w, obs);
  // The nodes' appearance models are independent (each reads the shapes and
  // its own textures and writes its own node), and each spends a second or
  // more in one thread's eigen-solver: the children's are fitted on a second
  // thread while the root's is fitted here. The models are the same bytes.
  const size_t nn = m.nodes.size();
  std::vector<NodeSummary> ns(nn);
  std::vector<NodeFit> fits(nn);
  for (size_t ni = 0; ni < nn; ++ni) {
    ns[ni].name = m.nodes[ni].name;
    ns[ni].texture_samples = m.nodes[ni].frame.samples();
  }
  auto root = [&] { fits[0] = appearance_model(w, 0, ns[0]); };
  if (nn > 1)
    alongside([&] { for (size_t ni = 1; ni < nn; ++ni) fits[ni] = appearance_model(w, ni, ns[ni]); }, root);
  else
    root();
  progress("texture model", 1.0);
  for (size_t ni = 0; ni < nn; ++ni) {
    obs.appearance(w, ni, fits[ni]);
    clusters(w, ni, fits[ni], ns[ni], obs);
    w.summary.nodes.push_back(ns[ni]);
    progress("clusters", double(ni + 1) / nn);
  }
  if (opt.motion_stage) shared_motion(w);
  describe(w);
  m.prepare();
  w.summary.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (out_summary) *out_summary = w.summary;
  return std::move(w.m);
}

}  // namespace speechface
