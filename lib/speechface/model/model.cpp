#include "speechface/model/model.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "speechface/audio/pitch.h"
#include "speechface/error.h"
#include "speechface/options.h"

namespace speechface {

namespace {
// The synthesiser's per-cluster mapping (section 4.4), for both mappings.
std::vector<Model::Derived::ClusterMap> cluster_maps(const NodeModel &node, const SpeechModel &speech) {
  const int ns = speech.n_s(), nc = node.n_c();
  const float wc = float(node.wc);
  double total = 0;
  for (const Cluster &cl : node.clusters) total += cl.size;
  std::vector<Model::Derived::ClusterMap> maps;
  for (const Cluster &cl : node.clusters) {
    Model::Derived::ClusterMap cm;
    const int mm = int(cl.R.cols());
    const MatF Rc = cl.R.topRows(nc), Rs = cl.R.bottomRows(ns);
    const Eigen::MatrixXd L = cl.lambda.cast<double>().asDiagonal();
    const Eigen::MatrixXd Rsd = Rs.cast<double>();
    {
      // The cluster's own speech distribution, N(s̄_i, R_s Λ R_s^T + σ² I), and
      // its prior (its share of the training frames), for soft selection.
      Eigen::MatrixXd Css = mm > 0 ? Eigen::MatrixXd(Rsd * L * Rsd.transpose()) : Eigen::MatrixXd::Zero(ns, ns);
      const double sigma2 = std::max(0.05 * Css.trace() / ns, 1e-3 * speech.pca.lambda.cast<double>().mean());
      Css.diagonal().array() += sigma2;
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(Css);
      cm.Sinv = ldlt.solve(Eigen::MatrixXd::Identity(ns, ns)).cast<float>();
      cm.logw = float(std::log(double(cl.size) / total) - 0.5 * ldlt.vectorD().array().log().sum());
    }
    if (mm == 0) {
      cm.K = MatF::Zero(nc, ns);
    } else {
      cm.K = Rc * Rs.transpose() / wc;  // eqs. (11) then (9): W_c c = c̄ + R_c R_s^T (s - s̄)
      // E[d | s] for the cluster's Gaussian M = M̄ + R d, d ~ N(0, Λ), observed
      // through s with noise σ² I: d = Λ R_s^T (R_s Λ R_s^T + σ² I)^-1 (s - s̄).
      Eigen::MatrixXd Css = Rsd * L * Rsd.transpose();
      const double sigma2 = 0.05 * Css.trace() / ns + 1e-6;
      Css.diagonal().array() += sigma2;
      cm.D = (L * Rsd.transpose() * Css.ldlt().solve(Eigen::MatrixXd::Identity(ns, ns))).cast<float>();
      cm.Rc = Rc / wc;
      cm.d_sd = cl.lambda.cwiseMax(0.0f).cwiseSqrt();
    }
    cm.o = cl.mean.head(nc) / wc;
    cm.sbar = cl.mean.tail(ns);
    maps.push_back(std::move(cm));
  }
  return maps;
}
// d openness / d c from eq. (1), x = x̄ + A_x c: each inner-lip gap is linear
// in c; the eye-corner distance is the root's mean shape's.
// Where landmark p is among a node's points, or -1.
int point_at(const std::vector<int> &pts, int p) {
  const auto it = std::find(pts.begin(), pts.end(), p);
  return it == pts.end() ? -1 : int(it - pts.begin());
}

// The eye-corner distance of the root's mean shape (0 when the root lacks the corners).
double mean_eye_distance(const NodeModel &root, const LandmarkScheme &sch) {
  const int el = point_at(root.points, sch.eye_outer_left), er = point_at(root.points, sch.eye_outer_right);
  if (el < 0 || er < 0) return 0.0;
  return std::hypot(double(root.shape.mean(2 * el)) - root.shape.mean(2 * er),
                    double(root.shape.mean(2 * el + 1)) - root.shape.mean(2 * er + 1));
}

VecF opening_direction(const NodeModel &node, const MatF &Ax, const NodeModel &root, const LandmarkScheme &sch) {
  if (sch.inner_lip_pairs.empty()) return {};
  const double eye = mean_eye_distance(root, sch);
  if (!(eye > 0)) return {};
  const std::vector<std::pair<int, int>> lips = inner_lip_rows(node.points, sch);
  if (lips.size() != sch.inner_lip_pairs.size()) return {};
  Eigen::VectorXd g = Eigen::VectorXd::Zero(Ax.cols());
  for (const auto &[up, lo] : lips) {
    const double sign = node.shape.mean(lo) >= node.shape.mean(up) ? 1.0 : -1.0;
    g += sign * (Ax.row(lo) - Ax.row(up)).transpose().cast<double>();
  }
  g /= double(sch.inner_lip_pairs.size()) * eye;
  const Eigen::VectorXd lg = node.combined.lambda.cast<double>().cwiseMax(0.0).cwiseProduct(g);
  const double den = g.dot(lg);
  if (!(den > 1e-20)) return {};
  return (lg / den).cast<float>();
}

// f = f0 + G c for the mouth's openness and width (Model::Derived), with the
// most probable c change per unit of each: Dm = Λ Gᵀ (G Λ Gᵀ)⁻¹.
void motion_directions(const NodeModel &node, const MatF &Ax, const NodeModel &root, const LandmarkScheme &sch,
                       Model::Derived &d) {
  const int ml = point_at(node.points, sch.mouth_left), mr = point_at(node.points, sch.mouth_right);
  const std::vector<std::pair<int, int>> lips = inner_lip_rows(node.points, sch);
  if (ml < 0 || mr < 0 || lips.empty() || lips.size() != sch.inner_lip_pairs.size()) return;
  const double eye = mean_eye_distance(root, sch);
  if (!(eye > 0)) return;
  const Eigen::Index nc = Ax.cols();
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(SharedMotion::kFeatures, nc);
  Eigen::VectorXd f0 = Eigen::VectorXd::Zero(SharedMotion::kFeatures);
  const VecF &x = node.shape.mean;
  for (const auto &[up, lo] : lips) {  // openness: the mean inner-lip gap
    const double sign = x(lo) >= x(up) ? 1.0 : -1.0;
    G.row(0) += sign * (Ax.row(lo) - Ax.row(up)).cast<double>();
    f0(0) += sign * (double(x(lo)) - x(up));
  }
  G.row(0) /= double(lips.size()) * eye;
  f0(0) /= double(lips.size()) * eye;
  // width: the corners' distance, linearised about the mean shape
  const double dx = double(x(2 * ml)) - x(2 * mr), dy = double(x(2 * ml + 1)) - x(2 * mr + 1);
  const double w0 = std::hypot(dx, dy);
  if (!(w0 > 0)) return;
  G.row(1) = ((dx / w0) * (Ax.row(2 * ml) - Ax.row(2 * mr)).cast<double>() +
              (dy / w0) * (Ax.row(2 * ml + 1) - Ax.row(2 * mr + 1)).cast<double>()) / eye;
  f0(1) = w0 / eye;
  const Eigen::VectorXd lam = node.combined.lambda.cast<double>().cwiseMax(0.0);
  const Eigen::MatrixXd LGt = lam.asDiagonal() * G.transpose();
  const Eigen::MatrixXd GLGt = G * LGt;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(GLGt);
  if (ldlt.info() != Eigen::Success || !(GLGt.determinant() > 1e-24 * GLGt.trace() * GLGt.trace())) return;
  d.motion_f0 = f0.cast<float>();
  d.motion_G = G.cast<float>();
  d.motion_D = (LGt * ldlt.solve(Eigen::MatrixXd::Identity(SharedMotion::kFeatures, SharedMotion::kFeatures))).cast<float>();
}

}  // namespace

const OptionTable &feature_norm_names() {
  static const OptionTable t{
      "feature normalisation",
      {{int(FeatureNorm::None), "none", "Raw MFCCs (the paper)"},
       {int(FeatureNorm::Cmvn), "cmvn", "Running cepstral mean/variance normalisation"},
       {int(FeatureNorm::SpeechCmvn), "speech-cmvn",
        "Running CMVN from the training speech's statistics, updated on speech frames only"}}};
  return t;
}

const OptionTable &photometric_names() {
  static const OptionTable t{
      "photometric normalisation",
      {{int(Photometric::MeanVariance), "meanvar", "Each texture's channels to zero mean, unit variance"},
       {int(Photometric::None), "none", "Raw RGB"}}};
  return t;
}

const char *to_string(FeatureNorm n) { return feature_norm_names().nick(int(n)); }

std::string FeatureOptions::to_string() const {
  std::ostringstream o;
  o << mfcc.to_string() << " norm=" << speechface::to_string(norm) << " cmvn_time_constant_s=" << cmvn_time_constant_s
    << " context=" << context << " level_norm=" << level_norm << " gate_db=" << gate_db
    << " level_decay_db_s=" << level_decay_db_s << " noise_margin_db=" << noise_margin_db
    << " noise_window_s=" << noise_window_s << " speech_margin_db=" << speech_margin_db
    << " speech_hold_s=" << speech_hold_s << " vad=" << vad;
  return o.str();
}

// texture=frames' correction (synth/node_texture.h): the range of the mouth's
// features over the frames, and where the frames' samples lie in the PCA's
// texture frame. Both texture frames are the node's mean shape, scaled and
// offset: fit the map from the frames' pixels to the PCA frame's at the
// vertices (least squares, one scale), then give each frames sample its four
// PCA neighbours. Needs motion_directions' G.
static void frames_tables(const NodeModel &n, const LandmarkScheme &sch, Model::Derived &d) {
  if (d.motion_G.size() > 0)
    for (int q = 0; q < n.frames.count; ++q) {
      const Eigen::Matrix<float, SharedMotion::kFeatures, 1> f =
          d.motion_G * Eigen::Map<const VecF>(&n.frames.c[size_t(q) * size_t(n.n_c())], n.n_c());
      d.frames_f_lo = q ? d.frames_f_lo.cwiseMin(f) : f;
      d.frames_f_hi = q ? d.frames_f_hi.cwiseMax(f) : f;
    }
  const TextureFrame &to = n.frame, &from = n.frames.frame;
  const size_t P = to.vertices.size() / 2;
  d.frames_mouth_px = float(from.width);
  const int lc = point_at(n.points, sch.mouth_left), rc = point_at(n.points, sch.mouth_right);
  if (lc >= 0 && rc >= 0 && 2 * size_t(std::max(lc, rc)) + 1 < from.vertices.size())
    d.frames_mouth_px = float(std::hypot(from.vertices[2 * size_t(lc)] - from.vertices[2 * size_t(rc)],
                                         from.vertices[2 * size_t(lc) + 1] - from.vertices[2 * size_t(rc) + 1]));
  double mf[2] = {0, 0}, mp[2] = {0, 0};
  for (size_t k = 0; k < P; ++k)
    for (int a = 0; a < 2; ++a) {
      mf[a] += from.vertices[2 * k + size_t(a)] / double(P);
      mp[a] += to.vertices[2 * k + size_t(a)] / double(P);
    }
  double num = 0, den = 0;
  for (size_t k = 0; k < P; ++k)
    for (int a = 0; a < 2; ++a) {
      const double f = from.vertices[2 * k + size_t(a)] - mf[a];
      num += f * (to.vertices[2 * k + size_t(a)] - mp[a]);
      den += f * f;
    }
  const double scale = den > 0 ? num / den : 1.0;
  std::vector<int32_t> at(size_t(to.width) * size_t(to.height), -1);  // PCA pixel -> sample
  for (int i = 0; i < to.samples(); ++i) at[size_t(to.pixels[size_t(i)])] = i;
  const int S = from.samples();
  d.frames_pca_idx.assign(size_t(S) * 4, 0);
  d.frames_pca_w.assign(size_t(S) * 4, 0.0f);
  for (int i = 0; i < S; ++i) {
    const int pix = from.pixels[size_t(i)];
    const double x = mp[0] + scale * (pix % from.width - mf[0]), y = mp[1] + scale * (pix / from.width - mf[1]);
    const int x0 = int(std::floor(x)), y0 = int(std::floor(y));
    const double fx = x - x0, fy = y - y0;
    double sum = 0;
    for (int k = 0; k < 4; ++k) {
      const int xx = x0 + (k & 1), yy = y0 + (k >> 1);
      const double w = ((k & 1) ? fx : 1 - fx) * ((k >> 1) ? fy : 1 - fy);
      const int32_t j = xx >= 0 && yy >= 0 && xx < to.width && yy < to.height
                            ? at[size_t(yy) * size_t(to.width) + size_t(xx)] : -1;
      if (j < 0) continue;
      d.frames_pca_idx[4 * size_t(i) + size_t(k)] = j;
      d.frames_pca_w[4 * size_t(i) + size_t(k)] = float(w);
      sum += w;
    }
    for (int k = 0; k < 4; ++k)
      d.frames_pca_w[4 * size_t(i) + size_t(k)] = sum > 1e-6 ? float(d.frames_pca_w[4 * size_t(i) + size_t(k)] / sum) : 0.0f;
  }
}

void Model::prepare() {
  const LandmarkScheme &sch = scheme();
  auto bad = [](const std::string &what) { throw Error("model is inconsistent: " + what); };
  for (const NodeModel &n : nodes)
    if (n.rest_c.size() != 0 && (n.rest_c.size() != n.combined.P.cols() || !n.rest_c.allFinite()))
      bad("node '" + n.name + "': rest pose has " + std::to_string(n.rest_c.size()) + " values for " +
          std::to_string(n.combined.P.cols()) + " appearance modes");
  if (frame_width < 16 || frame_height < 16 || frame_width > 8192 || frame_height > 8192)
    bad("frame size " + std::to_string(frame_width) + "x" + std::to_string(frame_height));
  if (fps_n <= 0 || fps_d <= 0 || fps() > 1000 || fps() < 1) bad("frame rate");
  speech.features.mfcc.validate();
  if (speech.features.context < 0 || speech.features.context > 10) bad("feature context");
  if (!(speech.features.gate_db >= 0 && speech.features.gate_db <= 120)) bad("gate_db");
  if (!(speech.features.level_decay_db_s > 0 && speech.features.level_decay_db_s <= 100)) bad("level_decay_db_s");
  if (!(speech.features.noise_margin_db >= 0 && speech.features.noise_margin_db <= 40)) bad("noise_margin_db");
  if (!(speech.features.noise_window_s >= 0.1 && speech.features.noise_window_s <= 30)) bad("noise_window_s");
  if (!(speech.features.speech_margin_db >= 0 && speech.features.speech_margin_db <= 60)) bad("speech_margin_db");
  if (!(speech.features.speech_hold_s >= 0 && speech.features.speech_hold_s <= 10)) bad("speech_hold_s");
  if (speech.features.vad < 0 || speech.features.vad > 4)
    bad("vad: voice activity level " + std::to_string(speech.features.vad) + " is outside 0-4");
  if (!std::isfinite(speech.speech_level)) bad("speech level");
  if (!(speech.features.cmvn_time_constant_s > 0.05 && speech.features.cmvn_time_constant_s < 1e4)) bad("CMVN time constant");
  const int fd = speech.frame_dim(), ad = speech.input_dim();
  if (speech.feat_mean.size() != fd || speech.feat_sd.size() != fd) bad("feature statistics size");
  for (int i = 0; i < fd; ++i)
    if (!(speech.feat_sd(i) > 0) || !std::isfinite(speech.feat_mean(i))) bad("feature statistics values");
  if (speech.pca.mean.size() != ad || speech.pca.P.rows() != ad || speech.pca.lambda.size() != speech.pca.P.cols() ||
      speech.pca.P.cols() < 1)
    bad("speech PCA dimensions");
  for (int i = 0; i < speech.pca.lambda.size(); ++i)
    if (!(speech.pca.lambda(i) > 0)) bad("speech variances must be positive");
  if (nodes.empty() || nodes.size() != sch.nodes.size()) bad("node count differs from scheme '" + sch.name + "'");
  if (plate.width != frame_width || plate.height != frame_height ||
      plate.rgb.size() != size_t(frame_width) * frame_height * 3)
    bad("background plate size");
  if (!(pose.scale() > 0)) bad("pose scale");
  if (smoothing < 1 || smoothing > 25) bad("smoothing window");
  derived.assign(nodes.size(), Derived{});
  const int ns = speech.n_s();
  for (size_t ni = 0; ni < nodes.size(); ++ni) {
    NodeModel &n = nodes[ni];
    const std::string nn = "node '" + n.name + "': ";
    if (n.points != sch.nodes[ni].points) bad(nn + "landmark indices differ from the scheme");
    const int P = int(n.points.size());
    if (int(n.frame.vertices.size()) != 2 * P) bad(nn + "texture frame vertex count");
    n.frame.prepare();
    const int S = n.frame.samples();
    if (n.shape.mean.size() != 2 * P || n.shape.P.rows() != 2 * P || n.shape.lambda.size() != n.shape.P.cols())
      bad(nn + "shape model dimensions");
    if (n.texture.mean.size() != 3 * S || n.texture.P.rows() != 3 * S || n.texture.lambda.size() != n.texture.P.cols())
      bad(nn + "texture model has " + std::to_string(n.texture.mean.size()) + " values, frame has " +
          std::to_string(3 * S));
    const int nb = n.n_shape() + n.n_tex();
    if (n.combined.P.rows() != nb || n.combined.lambda.size() != n.combined.P.cols() || n.n_c() < 1 ||
        n.combined.mean.size() != nb)
      bad(nn + "combined model dimensions");
    if (!(n.ws > 0) || !(n.wc > 0)) bad(nn + "weights W_s/W_c must be positive");
    if (n.clusters.empty()) bad(nn + "no clusters");
    for (size_t ci = 0; ci < n.clusters.size(); ++ci) {
      const Cluster &c = n.clusters[ci];
      if (c.mean.size() != n.n_c() + ns || c.R.rows() != c.mean.size() || c.lambda.size() != c.R.cols() ||
          c.c_sd.size() != n.n_c())
        bad(nn + "cluster " + std::to_string(ci) + " dimensions");
    }
    for (int k = 0; k < 3; ++k)
      if (!(n.tex_sd[k] > 0)) bad(nn + "texture s.d.");
    NodeModel::Frames &fr = n.frames;
    if (fr.count > 0) {
      if (int(fr.frame.vertices.size()) != 2 * P) bad(nn + "its training frames' texture frame vertex count");
      fr.frame.prepare();
    }
    const int FS = fr.count > 0 ? fr.frame.samples() : 0;
    if (fr.count < 0 || fr.c.size() != size_t(fr.count) * size_t(n.n_c()) || fr.stats.size() != size_t(fr.count) * 6 ||
        fr.seq.size() != size_t(fr.count) || fr.index.size() != size_t(fr.count) ||
        fr.tex.size() != size_t(fr.count) * 3 * size_t(FS))
      bad(nn + "its " + std::to_string(fr.count) + " training frames do not match its " + std::to_string(n.n_c()) +
          " appearance modes and " + std::to_string(FS) + " texture samples");
    for (size_t k = 0; k < fr.c.size(); ++k)
      if (!std::isfinite(fr.c[k])) bad(nn + "a training frame's appearance parameters are not finite");
    for (size_t k = 0; k < fr.stats.size(); ++k)
      if (!std::isfinite(fr.stats[k]) || (k % 6 >= 3 && !(fr.stats[k] > 0)))
        bad(nn + "a training frame's texture statistics are not usable");
    Derived &d = derived[ni];
    const int nsh = n.n_shape();
    // eq. (1): x = x̄ + P_s W_s^-1 Q_s c ; eq. (2): g = ḡ + P_g Q_g c
    d.Ax = n.shape.P * (n.combined.P.topRows(nsh) / float(n.ws));
    d.Ag = n.texture.P * n.combined.P.bottomRows(n.n_tex());
    if (simd::detected() == simd::Level::Avx2) d.Ag16 = simd::pack_f16(d.Ag.data(), int(d.Ag.rows()), int(d.Ag.cols()));
    d.maps = cluster_maps(n, speech);
    d.open_dir = opening_direction(n, d.Ax, nodes[0], sch);
    motion_directions(n, d.Ax, nodes[0], sch, d);
    d.frames_f_lo.setZero();
    d.frames_f_hi.setZero();
    d.frames_mouth_px = 0;
    if (fr.count > 0) frames_tables(n, sch, d);
  }
  if (!shared.empty()) {
    const size_t q = size_t(SharedMotion::kFeatures) * SharedMotion::kQuantiles;
    if (shared.q_stage.size() != q || shared.q_own.size() != q)
      bad("shared motion has " + std::to_string(shared.q_stage.size()) + " and " + std::to_string(shared.q_own.size()) +
          " quantiles, not " + std::to_string(q));
    for (int k = 0; k < SharedMotion::kFeatures; ++k)
      for (int i = 0; i < SharedMotion::kQuantiles; ++i) {
        const size_t at = size_t(k) * SharedMotion::kQuantiles + size_t(i);
        for (const std::vector<float> *v : {&shared.q_stage, &shared.q_own})
          if (!std::isfinite((*v)[at]) || (i > 0 && (*v)[at] < (*v)[at - 1]))
            bad("shared motion's quantiles must be finite and ascending");
      }
    const int nf = speech.frame_dim();
    if (shared.voice_mean.size() != nf || shared.voice_sd.size() != nf || !shared.voice_mean.allFinite() ||
        !(shared.voice_sd.array() > 0).all() || shared.voice_ref.size() != SharedMotion::kVoiceWindow ||
        !(shared.voice_ref.array() > 0).all() || !shared.voice_ref.allFinite())
      bad("shared motion's voice statistics");
    if (shared.voice_pitch_hz != 0 && !(shared.voice_pitch_hz >= Pitch::kMinHz && shared.voice_pitch_hz <= Pitch::kMaxHz))
      bad("shared motion's voice pitch must be 0 or in [" + std::to_string(int(Pitch::kMinHz)) + ", " +
          std::to_string(int(Pitch::kMaxHz)) + "] Hz");
    if (shared.stage->scheme_name != scheme_name) bad("shared motion's stage has another landmark scheme");
    if (!shared.stage->shared.empty()) bad("shared motion's stage has a stage of its own");
  }
}

}  // namespace speechface
