#include "speechface/train/footage.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <sys/stat.h>

#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"
#include "speechface/detect/face_tracker.h"  // landmark_video, with landmarks
#include "speechface/video/frozen.h"
#include "speechface/video/open.h"

namespace speechface {

namespace {

// A video's frames on a constant-rate timeline. Variable-frame-rate footage
// (phones drop frames) keeps its timing: the nominal frame interval is the
// median gap between frame timestamps, source frame j goes to slot
// round(t_j / interval), and slots no source frame fills are left out of
// training (no made-up frames, no drift between picture and speech).
struct Timeline {
  double interval_s = 0;
  std::vector<int> slot_of;  // per source frame; -1 = a second frame in one slot (dropped)
  std::vector<int> src_of;   // per slot; -1 = no source frame
  int empty_slots = 0, doubled = 0;
};

Timeline make_timeline(const std::string &path, double container_fps) {
  cv::VideoCapture cap;
  if (!speechface::open_video(cap, path)) throw speechface::Error(speechface::cannot_open_video(path));
  std::vector<double> t;
  while (cap.grab()) t.push_back(cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0);
  if (t.empty()) throw speechface::Error(path + ": the video has no frames");
  std::vector<double> gaps;
  for (size_t i = 1; i < t.size(); ++i)
    if (t[i] > t[i - 1]) gaps.push_back(t[i] - t[i - 1]);
  Timeline tl;
  if (gaps.size() < 2) {
    tl.interval_s = 1.0 / container_fps;
  } else {
    std::nth_element(gaps.begin(), gaps.begin() + long(gaps.size() / 2), gaps.end());
    tl.interval_s = gaps[gaps.size() / 2];
  }
  // Some demuxers report no time (0) for the last frames: a time that does not
  // advance is taken as one nominal interval after the previous frame.
  for (size_t j = 1; j < t.size(); ++j)
    if (!(t[j] > t[j - 1])) t[j] = t[j - 1] + tl.interval_s;
  gaps.clear();
  for (size_t i = 1; i < t.size(); ++i) gaps.push_back(t[i] - t[i - 1]);
  const bool constant = gaps.size() + 1 == t.size() &&
                        std::all_of(gaps.begin(), gaps.end(), [&](double g) { return std::abs(g - tl.interval_s) < 0.25 * tl.interval_s; });
  for (size_t j = 0; j < t.size(); ++j) {
    const int k = constant ? int(j) : int(std::lround((t[j] - t[0]) / tl.interval_s));
    if (k >= int(tl.src_of.size())) tl.src_of.resize(size_t(k) + 1, -1);
    if (tl.src_of[size_t(k)] >= 0) { tl.slot_of.push_back(-1); ++tl.doubled; continue; }
    tl.src_of[size_t(k)] = int(j);
    tl.slot_of.push_back(k);
  }
  tl.empty_slots = int(std::count(tl.src_of.begin(), tl.src_of.end(), -1));
  return tl;
}

}  // namespace

struct Footage::Reader {
  std::string path;
  cv::VideoCapture cap;
  int position = 0;  // index of the next frame cap gives
  RepeatWatch watch{25};  // set to the footage's rate before reading
  int last_index = -1;     // the last frame read

  // Source frame `index` as RGB into rgb (w x h). A picture repeated exactly
  // for a frozen run is an error here: the landmarks were given, so the
  // frames cannot simply be left out as the landmarking pass does.
  bool read(int index, int w, int h, std::vector<uint8_t> &rgb) {
    if (index < position) {  // back to the start (long footage is read twice): open it again
      if (!open_video(cap, path)) return false;
      position = 0;
      last_index = -1;
      watch.forget();
    }
    while (position < index) {
      if (!cap.grab()) return false;
      ++position;
    }
    cv::Mat bgr;
    if (!cap.read(bgr)) return false;
    ++position;
    if (bgr.cols != w || bgr.rows != h || bgr.type() != CV_8UC3 || !bgr.isContinuous()) return false;
    if (last_index != index - 1) watch.forget();  // not the next frame: no run goes on
    const int repeats = watch.see(bgr);
    last_index = index;
    if (watch.frozen())
      throw Error(path + ": frames " + std::to_string(index - repeats) + "-" + std::to_string(index) +
                  " are one picture repeated: the video froze there, or its frame size changes "
                  "mid-stream, which the reader cannot follow. Cut that part out, or re-encode it at one "
                  "size (ffmpeg -i IN -vf scale=" + std::to_string(w) + ":-2 OUT.mp4)");
    cv::Mat dst(h, w, CV_8UC3, rgb.data());
    cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGB);
    return true;
  }
};

Footage::~Footage() = default;

Footage::Footage(const FootageOptions &o) {
  const std::vector<std::string> &videos = o.videos, &audios = o.audios, &marks = o.landmarks;
  if (!o.decode_audio) throw Error("footage: no speech decoder given");
  auto say = [&](const std::string &line) {
    if (o.say) o.say(line);
  };
  // Every video opened and its frame size compared before any work: the
  // trainer takes one size, and a second video that differs was found only
  // after the first had been landmarked, minutes later (issue 29 item 6).
  int w0 = 0, h0 = 0;
  for (size_t i = 0; i < videos.size() && videos.size() > 1; ++i) {
    cv::VideoCapture cap;
    if (!open_video(cap, videos[i])) throw Error(cannot_open_video(videos[i]));
    const int w = int(cap.get(cv::CAP_PROP_FRAME_WIDTH)), h = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
    if (i == 0) { w0 = w; h0 = h; continue; }
    if (w != w0 || h != h0)
      throw Error(videos[i] + ": its frames are " + std::to_string(w) + "x" + std::to_string(h) + ", " + videos[0] +
                  "'s " + std::to_string(w0) + "x" + std::to_string(h0) +
                  ": one model's footage must have one frame size (scale it first)");
  }
  for (size_t i = 0; i < videos.size(); ++i) {
    readers_.push_back(std::make_unique<Reader>());
    Reader &reader = *readers_.back();
    reader.path = videos[i];
    cv::VideoCapture &cap = reader.cap;
    if (!open_video(cap, videos[i])) throw Error(cannot_open_video(videos[i]));
    TrainingSequence s;
    s.name = videos[i];
    s.width = int(cap.get(cv::CAP_PROP_FRAME_WIDTH));
    s.height = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
    const double container_fps = cap.get(cv::CAP_PROP_FPS);
    if (!(container_fps > 0 && container_fps < 1000)) throw Error(videos[i] + ": unknown frame rate");
    const Timeline tl = make_timeline(videos[i], container_fps);
    const double fps = 1.0 / tl.interval_s;
    int fn, fd;
    fps_fraction(fps, fn, fd);
    if (tl.empty_slots || tl.doubled)
      say(videos[i] + ": variable frame rate: " + std::to_string(tl.slot_of.size()) + " frames on a " +
          std::to_string(fn) + "/" + std::to_string(fd) + " fps timeline, " + std::to_string(tl.empty_slots) +
          " frame times have no frame" +
          (tl.doubled ? ", " + std::to_string(tl.doubled) + " frames share a time and are left out" : ""));
    missing += tl.empty_slots;
    if (i == 0) { fps_n = fn; fps_d = fd; }
    else if (fn != fps_n || fd != fps_d) throw Error(videos[i] + ": frame rate differs from the first video");
    // Landmarks per source frame -> per timeline slot.
    auto to_slots = [&](const std::vector<Eigen::VectorXd> &per_src, const std::string &what) {
      std::vector<Eigen::VectorXd> slots(tl.src_of.size());
      if (per_src.size() == tl.src_of.size() && tl.src_of.size() != tl.slot_of.size()) return per_src;  // already slots
      if (per_src.size() != tl.slot_of.size())
        throw Error(what + " has " + std::to_string(per_src.size()) + " frames, the video " +
                    std::to_string(tl.slot_of.size()));
      for (size_t j = 0; j < per_src.size(); ++j)
        if (tl.slot_of[j] >= 0) slots[size_t(tl.slot_of[j])] = per_src[j];
      return slots;
    };
    // The speech first: a video without it fails before the landmarking pass.
    s.audio = o.decode_audio(audios.empty() ? videos[i] : audios[i], o.audio_rate);
    s.sample_rate = o.audio_rate;
    LandmarkTrack track;
    if (!marks.empty()) {
      const std::string &lm = marks[i];
      struct stat st;
      const bool dir = ::stat(lm.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
      track = dir ? read_pts_dir(lm, fps) : read_landmarks_csv(lm);
      track.shapes = to_slots(track.shapes, lm);
    } else {
#ifdef SPEECHFACE_HAVE_LANDMARKS
      auto lbar = [&](const char *stage, double f) {
        if (o.progress) o.progress(stage, f);
      };
      TrackerOptions topt;
      topt.mouth_window = o.mouth_window;
      topt.rigid_window = o.rigid_window;
      topt.fits = o.fits;
      const VideoLandmarks vl = landmark_video(videos[i], topt, [&](double f) { lbar("landmarks", f); });
      lbar("landmarks", 1.0);
      track = vl.track;
      track.shapes = to_slots(track.shapes, videos[i] + " (landmarked)");
      track.times.resize(track.shapes.size());
      for (size_t k = 0; k < track.times.size(); ++k) track.times[k] = double(k) * tl.interval_s;
      const TrackerStats &st = vl.stats;
      say(videos[i] + ": " + st.to_string());
      notes.push_back(videos[i] + ": " + st.to_string() + ".");
      landmarked += st.ok;
      landmark_frames += st.frames;
      frozen += st.frozen;
      if (!o.save_landmarks.empty()) {
        const std::string path = o.save_landmarks + (i ? "." + std::to_string(i + 1) : "");
        write_landmarks_csv(path, track);
        say("wrote " + path);
      }
      if (st.frames == 0) throw Error(videos[i] + ": the video has no frames");
      if (st.ok < std::max(kMinTrainingFrames, st.frames / 2)) {
        std::string why = st.to_string() + ". ";
        if (st.too_small > st.no_face && st.too_small > st.collapsed)
          why += "The face is too small: film closer, at least 20 pixels between the outer eye corners.";
        else if (st.ok == 0 && st.no_face == st.frames)
          why += "No face was found: the speaker should face the camera, well lit, the whole face in view.";
        else if (st.frames < kMinTrainingFrames)
          why += "The video is too short: " + std::to_string(st.frames) + " frames, and training needs at least " +
                 std::to_string(kMinTrainingFrames) + " (about 30 s of the speaker talking for a good model).";
        else
          why += "Too few frames have a usable face: the speaker should face the camera, well lit, "
                 "the whole face in view and not covered.";
        if (st.frames >= kMinTrainingFrames && !o.landmarks_hint.empty()) why += " (" + o.landmarks_hint + ")";
        throw Error(videos[i] + ": " + why);
      }
#endif
    }
    s.shapes = track.shapes;
    reader.watch = RepeatWatch(fps);
    s.read_frame = [&reader, src_of = tl.src_of, w = s.width, h = s.height](int slot, std::vector<uint8_t> &rgb) {
      if (slot < 0 || slot >= int(src_of.size()) || src_of[size_t(slot)] < 0) return false;
      return reader.read(src_of[size_t(slot)], w, h, rgb);
    };
    seqs.push_back(std::move(s));
  }
}

}  // namespace speechface
