#include "speechface/resync/resync.h"

#include <algorithm>

#include "speechface/error.h"
#include "speechface/geometry/procrustes.h"

namespace speechface {

namespace {
constexpr size_t kFitFrames = 25;  // faces seen before misfit() judges
}

Resyncer::Resyncer(std::shared_ptr<const Model> model, const SynthOptions &synth, const TrackerOptions &tracker,
                   int sample_rate, int fps_n, int fps_d)
    : tracker_(tracker) {
  if (!model) throw Error("resync: no model");
  if (model->nodes.size() < 2) throw Error("resync: the model has no mouth node");
  if (model->scheme().n_points != 68) throw Error("resync: the model's landmark scheme is not the tracker's 68 points");
  SynthOptions o = synth;
  o.width = o.height = 64;  // the synthesiser's own canvas is unused: frames are drawn into
  o.channels = 3;
  syn_ = std::make_unique<Synthesizer>(model, o, sample_rate, fps_n, fps_d);
  compositor_ = std::make_unique<MouthCompositor>(*model, o);
  face_.resize(136);
  errors_.reserve(kFitFrames);
}

ResyncResult Resyncer::process(const ImageView &frame, FrameInfo *info) {
  if (frame.channels != 3) throw Error("resync: frames must be RGB, 3 bytes a pixel");
  ResyncResult r;
  if (frame.bgr) throw Error("resync: frames must be RGB (the tracker reads RGB)");
  const FitResult fit = tracker_.track(frame.data, frame.width, frame.height, frame.stride);
  r.status = fit.status;
  FrameInfo &fi = info ? *info : info_;
  if (fit.status != FitStatus::Ok) {
    syn_->skip(&fi);  // the speech goes on; the frame passes through
    return r;
  }
  for (size_t k = 0; k < 136; ++k) face_[k] = float(fit.shape(Eigen::Index(k)));
  syn_->skip(&fi);
  compositor_->draw(*syn_, frame, face_.data(), &fi);
  r.face = true;
  r.fit_error = fi.fit_error;
  r.openness = fi.openness;
  if (errors_.size() < kFitFrames) errors_.push_back(shape_misfit());
  return r;
}

// How far the tracked face is from every face the model knows: aligned to
// the root's mean shape, projected onto its shape modes (each clamped to
// +-3 s.d.), the RMS residual of the points outside the mouth node, over the
// mean shape's eye-corner distance. The model's own speaker leaves tracking
// noise; another person's proportions are outside the modes.
float Resyncer::shape_misfit() const {
  const Model &m = syn_->model();
  const NodeModel &root = m.nodes[0];
  const LandmarkScheme &sch = m.scheme();
  const int np = int(root.points.size());
  Eigen::VectorXd y(2 * np), mean = root.shape.mean.cast<double>();
  for (int k = 0; k < np; ++k) {
    y(2 * k) = face_[2 * size_t(root.points[size_t(k)])];
    y(2 * k + 1) = face_[2 * size_t(root.points[size_t(k)]) + 1];
  }
  const Eigen::VectorXd ya = align_similarity(y, mean).apply(y);
  const Eigen::MatrixXd P = root.shape.P.cast<double>();
  Eigen::VectorXd b = P.transpose() * (ya - mean);
  for (Eigen::Index i = 0; i < b.size(); ++i) {
    const double lim = 3.0 * std::sqrt(std::max(0.0, double(root.shape.lambda(i))));
    b(i) = std::clamp(b(i), -lim, lim);
  }
  const Eigen::VectorXd res = ya - mean - P * b;
  std::vector<bool> mouth(size_t(sch.n_points), false);
  for (size_t ni = 1; ni < m.nodes.size(); ++ni)
    for (int p : m.nodes[ni].points) mouth[size_t(p)] = true;
  double sq = 0;
  int cnt = 0;
  int le = -1, re = -1;
  for (int k = 0; k < np; ++k) {
    const int p = root.points[size_t(k)];
    if (p == sch.eye_outer_left) le = k;
    if (p == sch.eye_outer_right) re = k;
    if (mouth[size_t(p)]) continue;
    sq += res(2 * k) * res(2 * k) + res(2 * k + 1) * res(2 * k + 1);
    ++cnt;
  }
  if (cnt == 0 || le < 0 || re < 0) return 0;
  const double eye = std::hypot(mean(2 * le) - mean(2 * re), mean(2 * le + 1) - mean(2 * re + 1));
  return float(std::sqrt(sq / cnt) / eye);
}

float Resyncer::median_fit_error() const {
  if (errors_.empty()) return 0;
  std::vector<float> e = errors_;
  std::nth_element(e.begin(), e.begin() + long(e.size() / 2), e.end());
  return e[e.size() / 2];
}

bool Resyncer::misfit() const { return errors_.size() >= kFitFrames && median_fit_error() > kMisfit; }

void Resyncer::reset() {
  syn_->reset();
  tracker_.reset();
  errors_.clear();
}

}  // namespace speechface
