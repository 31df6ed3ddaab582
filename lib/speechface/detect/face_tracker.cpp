#include "speechface/detect/face_tracker.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include <dlib/image_processing.h>
#include <dlib/image_processing/frontal_face_detector.h>
#include <dlib/opencv/cv_image.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "speechface/error.h"
#include "speechface/video/frozen.h"
#include "speechface/video/open.h"

namespace speechface {

const char *to_string(FitStatus s) {
  switch (s) {
    case FitStatus::Ok: return "ok";
    case FitStatus::NoFace: return "no face";
    case FitStatus::TooSmall: return "face too small";
    case FitStatus::Collapsed: return "implausible shape";
    case FitStatus::Jump: return "jump";
  }
  return "?";
}

std::string TrackerStats::to_string() const {
  std::ostringstream o;
  o << ok << " of " << frames << " frames landmarked";
  if (frames > ok) {
    o << " (left out: ";
    bool first = true;
    auto item = [&](int n, const char *what) {
      if (!n) return;
      o << (first ? "" : ", ") << n << " " << what;
      first = false;
    };
    item(no_face, "no face found");
    item(too_small, "face too small");
    item(collapsed, "implausible shape");
    item(jump, "sudden jump");
    item(frozen, "one picture repeated: the video froze, or its frame size changed mid-stream");
    o << ")";
  }
  o << "; whole-frame face detection on " << detections << " frames";
  return o.str();
}

namespace {

constexpr int kPoints = 68;
constexpr int kEyeL = 36, kEyeR = 45, kJawL = 0, kJawR = 16, kChin = 8, kBridge = 27;

std::string predictor_path(const TrackerOptions &o) {
  if (!o.predictor.empty()) return o.predictor;
  if (const char *e = std::getenv("SPEECHFACE_SHAPE_PREDICTOR")) return e;
  return "/usr/share/dlib/shape_predictor_68_face_landmarks.dat";
}

// The shape predictor (about 100 MB, 1-2 s to read) is immutable once loaded:
// trackers share one per file while any holds it.
std::shared_ptr<const dlib::shape_predictor> shared_predictor(const std::string &path) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<const dlib::shape_predictor>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  if (auto p = cache[path].lock()) return p;
  auto p = std::make_shared<dlib::shape_predictor>();
  try {
    dlib::deserialize(path) >> *p;
  } catch (const std::exception &e) {
    throw Error(path + ": cannot load the 68-point landmark model (" + std::string(e.what()).substr(0, 200) +
                "); install Debian's libdlib-data or set SPEECHFACE_SHAPE_PREDICTOR");
  }
  if (p->num_parts() != 68)
    throw Error(path + ": the shape predictor has " + std::to_string(p->num_parts()) +
                " points, not the 68 of the iBUG layout");
  cache[path] = p;
  return p;
}

double dist(const Eigen::VectorXd &s, int a, int b) {
  return std::hypot(s(2 * a) - s(2 * b), s(2 * a + 1) - s(2 * b + 1));
}

// Is this a face's shape? Proportions of the iBUG layout for a roughly
// frontal face: outer eye corners span 55-75 % of the jaw width, the nose
// bridge to chin is 1-2 eye distances; loose bounds so that turned heads and
// open mouths pass and collapsed or exploded fits do not.
FitStatus plausible(const Eigen::VectorXd &s, double min_eye) {
  const double eye = dist(s, kEyeL, kEyeR);
  if (!(eye >= min_eye)) return std::isfinite(eye) && eye > 1.0 ? FitStatus::TooSmall : FitStatus::Collapsed;
  const double jaw = dist(s, kJawL, kJawR), height = dist(s, kBridge, kChin);
  const double rw = eye / jaw, rh = height / eye;
  if (!(rw > 0.3 && rw < 1.0 && rh > 0.7 && rh < 3.0)) return FitStatus::Collapsed;
  // Left is left: the subject's right eye corner (36) is left of the left one (45) in the picture.
  if (s(2 * kEyeL) >= s(2 * kEyeR)) return FitStatus::Collapsed;
  return FitStatus::Ok;
}

// dlib's HOG face detector, decoded once: get_frontal_face_detector()
// decompresses the detector each call (0.2-0.3 s, most of a re-sync stream's
// start). Each tracker takes a copy, since detecting is not const.
dlib::frontal_face_detector new_detector() {
  static const dlib::frontal_face_detector decoded = dlib::get_frontal_face_detector();
  return decoded;
}

}  // namespace

struct FaceTracker::Impl {
  TrackerOptions opt;
  dlib::frontal_face_detector detector = new_detector();
  std::shared_ptr<const dlib::shape_predictor> predictor;
  dlib::cv_image<unsigned char> full;  // the frame's grey picture, in place
  dlib::array2d<unsigned char> small;
  cv::Mat grey, rgb_grey, small_mat;
  Eigen::VectorXd prev;  // the last fitted shape (accepted or the reference after a jump)
  int since_prev = 1 << 20, since_detect = 1 << 20;
  static void to_dlib(const cv::Mat &m, dlib::array2d<unsigned char> &a) {
    a.set_size(m.rows, m.cols);
    for (int y = 0; y < m.rows; ++y) std::copy_n(m.ptr<uint8_t>(y), m.cols, &a[y][0]);
  }

  static void bbox(const Eigen::VectorXd &s, double &x0, double &y0, double &x1, double &y1) {
    x0 = y0 = 1e30;
    x1 = y1 = -1e30;
    for (int i = 0; i < kPoints; ++i) {
      x0 = std::min(x0, s(2 * i)); x1 = std::max(x1, s(2 * i));
      y0 = std::min(y0, s(2 * i + 1)); y1 = std::max(y1, s(2 * i + 1));
    }
  }

  // The shape in the box r; with opt.fits > 1 the mean of that many fits
  // from boxes shifted by 3 % of the box's width. dlib's fit depends on
  // where its box lies by a pixel or two, and gives whole pixels; the mean
  // depends less on the box and is finer than a pixel.
  Eigen::VectorXd fit(const dlib::rectangle &r) {
    const long d = std::max(1L, std::lround(0.03 * double(r.width())));
    const long shift[5][2] = {{0, 0}, {d, 0}, {-d, 0}, {0, d}, {0, -d}};
    const int n = opt.fits;  // 1-5, checked by the constructor
    Eigen::VectorXd s = Eigen::VectorXd::Zero(2 * kPoints);
    for (int k = 0; k < n; ++k) {
      const dlib::full_object_detection det =
          (*predictor)(full, dlib::translate_rect(r, dlib::point(shift[k][0], shift[k][1])));
      for (int i = 0; i < kPoints; ++i) {
        s(2 * i) += double(det.part(unsigned(i)).x());
        s(2 * i + 1) += double(det.part(unsigned(i)).y());
      }
    }
    return s / n;
  }

  // The region the detector looks in near the face, and its scale (the face
  // about 1.5 detector windows wide). It is kept while the face stays well
  // inside it: were it to follow every frame's landmarks, the box they give
  // the shape predictor would feed back into the next frame's region, and a
  // still face's landmarks would cycle by a pixel or more (a closed mouth
  // read 0.012-0.032 open over three frames, on and on).
  cv::Rect roi;
  double roi_sc = 0, roi_cx = 0, roi_cy = 0, roi_size = 0;

  void place_roi(const Eigen::VectorXd &p) {
    double x0, y0, x1, y1;
    bbox(p, x0, y0, x1, y1);
    const double w = x1 - x0, h = y1 - y0, size = std::max(w, h);
    const double cx = 0.5 * (x0 + x1), cy = 0.5 * (y0 + y1);
    if (roi_size > 0 && std::hypot(cx - roi_cx, cy - roi_cy) < 0.08 * roi_size &&
        std::abs(size / roi_size - 1.0) < 0.08)
      return;  // still well inside: keep the region and its scale
    const double m = 0.6 * size;
    roi = cv::Rect(int(std::lround(x0 - m)), int(std::lround(y0 - m)), int(std::lround(w + 2 * m)),
                   int(std::lround(h + 2 * m)));
    roi_sc = std::min(1.0, 120.0 / size);
    roi_cx = cx, roi_cy = cy, roi_size = size;
  }

  // Runs the detector on the region around the face only: a few
  // milliseconds, and it confirms there still is a face where the tracker looks.
  bool detect_near(const Eigen::VectorXd &p, dlib::rectangle &out) {
    place_roi(p);
    const cv::Rect r = roi & cv::Rect(0, 0, grey.cols, grey.rows);
    if (r.width < 16 || r.height < 16) return false;
    const double sc = roi_sc;
    cv::resize(grey(r), small_mat, cv::Size(), sc, sc, sc < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
    to_dlib(small_mat, small);
    const std::vector<dlib::rectangle> faces = detector(small);
    if (faces.empty()) return false;
    size_t best = 0;
    for (size_t i = 1; i < faces.size(); ++i)
      if (faces[i].area() > faces[best].area()) best = i;
    const dlib::rectangle &f = faces[best];
    out = dlib::rectangle(long(r.x + f.left() / sc), long(r.y + f.top() / sc), long(r.x + f.right() / sc),
                          long(r.y + f.bottom() / sc));
    return true;
  }

  // Runs the detector on the whole frame (downscaled); false when it finds no face.
  bool detect(dlib::rectangle &out, TrackerStats &st) {
    ++st.detections;
    since_detect = 0;
    const int side = std::max(grey.cols, grey.rows);
    for (int max_side : {opt.detect_max_side, 2 * opt.detect_max_side}) {
      const double sc = std::min(1.0, double(max_side) / side);
      if (sc < 1.0) {
        cv::resize(grey, small_mat, cv::Size(), sc, sc, cv::INTER_AREA);
        to_dlib(small_mat, small);
      } else {
        to_dlib(grey, small);
      }
      const std::vector<dlib::rectangle> faces = detector(small);
      if (!faces.empty()) {
        // The face nearest the previous one, else the largest.
        size_t best = 0;
        double best_score = -1e30;
        for (size_t i = 0; i < faces.size(); ++i) {
          const double cx = 0.5 * (faces[i].left() + faces[i].right()) / sc;
          const double cy = 0.5 * (faces[i].top() + faces[i].bottom()) / sc;
          double score = double(faces[i].area());
          if (prev.size() && since_prev < 30) {
            double x0, y0, x1, y1;
            bbox(prev, x0, y0, x1, y1);
            score = -std::hypot(cx - 0.5 * (x0 + x1), cy - 0.5 * (y0 + y1));
          }
          if (score > best_score) { best_score = score; best = i; }
        }
        const dlib::rectangle &f = faces[best];
        out = dlib::rectangle(long(f.left() / sc), long(f.top() / sc), long(f.right() / sc), long(f.bottom() / sc));
        return true;
      }
      if (sc >= 1.0) break;
    }
    return false;
  }
};

FaceTracker::FaceTracker(const TrackerOptions &opt) : impl_(std::make_unique<Impl>()) {
  if (opt.fits < 1 || opt.fits > 5)
    throw Error("face tracker: fits must be 1-5, got " + std::to_string(opt.fits));
  impl_->opt = opt;
  impl_->predictor = shared_predictor(predictor_path(opt));
}

std::shared_ptr<const void> FaceTracker::preload(const TrackerOptions &opt) {
  return shared_predictor(predictor_path(opt));
}

FaceTracker::~FaceTracker() = default;

void FaceTracker::reset() {
  impl_->prev.resize(0);
  impl_->roi_size = 0;
  impl_->since_prev = impl_->since_detect = 1 << 20;
}

FitResult FaceTracker::track(const uint8_t *rgb, int width, int height, size_t stride) {
  const cv::Mat img(height, width, CV_8UC3, const_cast<uint8_t *>(rgb), stride);
  cv::cvtColor(img, impl_->rgb_grey, cv::COLOR_RGB2GRAY);
  return track_grey(impl_->rgb_grey.data, width, height, impl_->rgb_grey.step);
}

FitResult FaceTracker::track_grey(const uint8_t *grey, int width, int height, size_t stride) {
  Impl &m = *impl_;
  FitResult r;
  ++stats_.frames;
  ++m.since_prev;
  ++m.since_detect;
  m.grey = cv::Mat(height, width, CV_8UC1, const_cast<uint8_t *>(grey), stride);
  m.full = dlib::cv_image<unsigned char>(m.grey);
  auto check = [&](const Eigen::VectorXd &s) {
    FitStatus st = plausible(s, m.opt.min_eye_px);
    if (st == FitStatus::Ok && m.prev.size() && m.since_prev <= 2) {
      const double eye = dist(s, kEyeL, kEyeR);
      const double motion = (s - m.prev).reshaped(2, kPoints).colwise().norm().mean();
      if (motion > m.opt.max_jump * eye) st = FitStatus::Jump;
    }
    return st;
  };
  // Track: find the face again near the previous one when that is recent
  // and a full detection is not due.
  dlib::rectangle box;
  if (m.prev.size() && m.since_prev <= 1 && m.since_detect < m.opt.redetect_interval && m.detect_near(m.prev, box)) {
    const Eigen::VectorXd s = m.fit(box);
    r.status = check(s);
    if (r.status == FitStatus::Ok) {
      m.prev = s;
      m.since_prev = 0;
      r.shape = s;
      ++stats_.ok;
      return r;
    }
  }
  r.detected = true;
  if (!m.detect(box, stats_)) {
    r.status = FitStatus::NoFace;
    ++stats_.no_face;
    return r;
  }
  Eigen::VectorXd s = m.fit(box);
  // The whole-frame detector's box differs from the one found near the face
  // by a few pixels, and so would the landmarks every redetection: the
  // fit's box comes from the detector near the face here too. The region is
  // placed afresh, so that what follows a redetection does not depend on what
  // came before it (landmark_video's halves rely on that).
  m.roi_size = 0;
  if (plausible(s, m.opt.min_eye_px) == FitStatus::Ok && m.detect_near(s, box)) s = m.fit(box);
  r.status = check(s);
  if (r.status == FitStatus::Ok || r.status == FitStatus::Jump) {
    // After a jump the new fit becomes the reference: a real cut loses one frame.
    m.prev = s;
    m.since_prev = 0;
  }
  switch (r.status) {
    case FitStatus::Ok: ++stats_.ok; r.shape = s; break;
    case FitStatus::TooSmall: ++stats_.too_small; break;
    case FitStatus::Collapsed: ++stats_.collapsed; break;
    case FitStatus::Jump: ++stats_.jump; break;
    case FitStatus::NoFace: ++stats_.no_face; break;
  }
  return r;
}

namespace {

// Centred Savitzky-Golay smoothing weights, quadratic fit over 2m+1 points:
// c_k = (3(3m^2 + 3m - 1) - 15 k^2) / ((4m^2 - 1)(2m + 3)).
std::vector<double> sg_weights(int window) {
  const int m = window / 2;
  std::vector<double> c(size_t(2 * m + 1));
  const double den = double(4 * m * m - 1) * (2 * m + 3);
  for (int k = -m; k <= m; ++k) c[size_t(k + m)] = (3.0 * (3 * m * m + 3 * m - 1) - 15.0 * k * k) / den;
  return c;
}

}  // namespace

void smooth_track(LandmarkTrack &track, int mouth_window, int rigid_window) {
  if (mouth_window < 1 || rigid_window < 1 || mouth_window % 2 == 0 || rigid_window % 2 == 0)
    throw Error("smoothing windows must be odd and positive");
  const int n = int(track.shapes.size());
  const std::vector<double> cm = sg_weights(mouth_window), cr = sg_weights(rigid_window);
  const std::vector<Eigen::VectorXd> in = track.shapes;
  for (int a = 0; a < n;) {
    if (in[size_t(a)].size() == 0) { ++a; continue; }
    int b = a;
    while (b < n && in[size_t(b)].size() == in[size_t(a)].size()) ++b;  // run [a, b)
    const int np = int(in[size_t(a)].size() / 2);
    for (int p = 0; p < np; ++p) {
      const bool mouth = np == kPoints && p >= 48;
      const std::vector<double> &c = mouth ? cm : cr;
      const int half = int(c.size() / 2);
      if (b - a < int(c.size()) || half == 0) continue;
      for (int i = a; i < b; ++i) {
        // Near the run's ends the window shrinks symmetrically (to what fits).
        const int h = std::min({half, i - a, b - 1 - i});
        if (h == 0) continue;
        const std::vector<double> w = h == half ? c : sg_weights(2 * h + 1);
        double x = 0, y = 0;
        for (int k = -h; k <= h; ++k) {
          x += w[size_t(k + h)] * in[size_t(i + k)](2 * p);
          y += w[size_t(k + h)] * in[size_t(i + k)](2 * p + 1);
        }
        track.shapes[size_t(i)](2 * p) = x;
        track.shapes[size_t(i)](2 * p + 1) = y;
      }
    }
    a = b;
  }
}

namespace {

// One stretch of a video, frames [first, last) (last < 0: to the end),
// tracked from a fresh tracker: the shapes found, and for each frame whether
// it repeats the picture before it (the frame before `first` is read for that).
struct Span {
  std::vector<Eigen::VectorXd> shapes;
  std::vector<char> repeat;
  TrackerStats stats;
  std::exception_ptr error;
};

void track_span(const std::string &path, const TrackerOptions &opt, double fps, long first, long last, Span &out,
                std::atomic<long> &done) {
  try {
    cv::VideoCapture cap;
    if (!open_video(cap, path)) throw Error(cannot_open_video(path));
    // Frame by frame to `first` (grab decodes but does not convert): exact
    // whatever the container, where seeking may land near the frame asked for.
    for (long i = 0; i + 1 < first; ++i)
      if (!cap.grab()) return;
    RepeatWatch watch(fps);
    FaceTracker tracker(opt);
    cv::Mat bgr, grey;
    if (first > 0) {
      if (!cap.read(bgr)) return;
      watch.see(bgr);
    }
    for (long i = first; (last < 0 || i < last) && cap.read(bgr); ++i) {
      if (bgr.type() != CV_8UC3) throw Error(path + ": frame " + std::to_string(i) + " is not 8-bit colour");
      out.repeat.push_back(watch.see(bgr) > 0);
      // Grey straight from BGR: the same pixels as RGB to grey, one conversion fewer.
      cv::cvtColor(bgr, grey, cv::COLOR_BGR2GRAY);
      const FitResult r = tracker.track_grey(grey.data, grey.cols, grey.rows, grey.step);
      out.shapes.push_back(r.status == FitStatus::Ok ? r.shape : Eigen::VectorXd());
      ++done;
    }
    out.stats = tracker.stats();
  } catch (...) {
    out.error = std::current_exception();
  }
}

}  // namespace

VideoLandmarks landmark_video(const std::string &path, const TrackerOptions &opt,
                              const std::function<void(double)> &progress) {
  cv::VideoCapture cap;
  if (!open_video(cap, path)) throw Error(cannot_open_video(path));
  VideoLandmarks v;
  v.width = int(cap.get(cv::CAP_PROP_FRAME_WIDTH));
  v.height = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
  v.fps = cap.get(cv::CAP_PROP_FPS);
  const double count = cap.get(cv::CAP_PROP_FRAME_COUNT);
  cap.release();
  if (!(v.fps > 0 && v.fps < 1000)) throw Error(path + ": unknown frame rate");
  // The landmark model, loaded once and held for both halves (throws if missing);
  // the cache keeps it only while someone holds it.
  const std::shared_ptr<const void> predictor = FaceTracker::preload(opt);
  // Two halves on two threads when the machine has two cores: the tracker
  // is sequential, but a fresh tracker starts with a full detection, so a
  // split at a multiple of the redetection interval (where the one tracker
  // would also detect afresh, the face being tracked) gives the same
  // landmarks as one pass. The second half decodes its way to its first
  // frame, so frame numbers are exact whatever the container.
  const long n_est = count > 0 && count < 1e8 ? long(count) : 0;
  const long step = std::max(1, opt.redetect_interval);
  // (Giving the second half, which decodes the first on its way, 45 % of
  // the frames measured no faster: 20.4-23.6 s against 20.4-22.9 s.)
  const long split =
      opt.threads >= 2 && std::thread::hardware_concurrency() >= 2 && n_est >= 200 ? (n_est / 2 / step) * step : 0;
  Span a, b;
  std::atomic<long> done{0};
  std::atomic<int> finished{0};
  auto run_span = [&](long from, long to, Span &out) {
    track_span(path, opt, v.fps, from, to, out, done);
    ++finished;
  };
  std::thread second;
  if (split > 0) second = std::thread(run_span, split, -1, std::ref(b));
  std::thread first(run_span, 0, split > 0 ? split : -1, std::ref(a));
  const int threads = split > 0 ? 2 : 1;
  while (progress && n_est > 0 && finished.load() < threads) {  // the halves' frames together
    progress(std::min(1.0, double(done.load()) / double(n_est)));
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  first.join();
  if (second.joinable()) second.join();
  if (a.error) std::rethrow_exception(a.error);
  if (b.error) std::rethrow_exception(b.error);
  if (split > 0 && long(a.shapes.size()) < split && !b.shapes.empty())
    throw Error(path + ": the video's frames could not be read in order");
  v.track.n_points = kPoints;
  std::vector<char> repeat = std::move(a.repeat);
  repeat.insert(repeat.end(), b.repeat.begin(), b.repeat.end());
  v.track.shapes = std::move(a.shapes);
  for (auto &s : b.shapes) v.track.shapes.push_back(std::move(s));
  for (size_t i = 0; i < v.track.shapes.size(); ++i) v.track.times.push_back(double(i) / v.fps);
  v.stats = a.stats;
  v.stats.frames += b.stats.frames;
  v.stats.ok += b.stats.ok;
  v.stats.no_face += b.stats.no_face;
  v.stats.too_small += b.stats.too_small;
  v.stats.collapsed += b.stats.collapsed;
  v.stats.jump += b.stats.jump;
  v.stats.detections += b.stats.detections;
  // Frozen video: runs of repeats as long as RepeatWatch's (across the split
  // too); the run's frames after its first are left out.
  const int run = frozen_run_frames(v.fps);
  for (size_t i = 0; i < repeat.size();) {
    if (!repeat[i]) { ++i; continue; }
    size_t j = i;
    while (j < repeat.size() && repeat[j]) ++j;
    if (long(j - i) >= run)
      for (size_t k = i; k < j; ++k) {
        if (v.track.shapes[k].size() == 0) continue;
        v.track.shapes[k] = Eigen::VectorXd();
        --v.stats.ok;
        ++v.stats.frozen;
      }
    i = j;
  }
  smooth_track(v.track, opt.mouth_window, opt.rigid_window);
  return v;
}

}  // namespace speechface
