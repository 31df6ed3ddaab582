// speechface-train: learns a speaker's hierarchical speech-appearance model
// from a video of them talking: the landmarks of each frame come from a file
// or are found automatically (dlib).
#include <algorithm>
#include <cmath>
#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <glib.h>

#include "cli.h"
#include "media.h"
#include "progress.h"
#include "report.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"
#include "speechface/train/trainer.h"
#ifdef SPEECHFACE_HAVE_LANDMARKS
#include "speechface/detect/face_tracker.h"
#endif

static const char *kUsage =
    "usage: speechface-train --video V [--audio A] [--landmarks L.csv] -o MODEL.sfm [options]\n"
    "\n"
    "Learns the speaker's model from a video of them talking (any format OpenCV or\n"
    "GStreamer decodes). The speech comes from the video's own audio track unless\n"
    "--audio is given. The 68 iBUG landmarks of every frame are found automatically\n"
    "(dlib) unless --landmarks gives them. Repeat --video (with --audio/--landmarks)\n"
    "to pool several sequences of the same face (same frame size).\n"
    "\n"
    "  --video V          training footage\n"
    "  --audio A          speech for V (WAV or anything GStreamer decodes)\n"
    "  --landmarks L      68 iBUG landmarks per frame: CSV (frame,time_s,x0,y0,...) or a directory of .pts files\n"
    "  --save-landmarks L write the automatically found landmarks as CSV (with several videos: L, L.2, ...)\n"
    "  --landmark-smoothing M,R  smoothing windows (frames, odd) of found landmarks: lips, rest (default 5,9)\n"
    "  --report DIR       write DIR/index.html: plots of what was learned and whether the footage was good enough\n"
    "  -o MODEL.sfm       the model to write\n"
    "  --clusters K       mixture components per node (default 60; fewer when frames are few)\n"
    "  --norm N           speech feature normalisation: none (default, the paper), cmvn, or speech-cmvn\n"
    "                     (running statistics updated on speech frames only)\n"
    "  --context K        MFCC frames stacked each side (default 0, the paper)\n"
    "  --smoothing N      default synthesis smoothing window in frames (default 3)\n"
    "  --gate-db D        frames more than D dB below the running speech peak count as silence (default 35; 0 = off)\n"
    "  --no-level-norm    keep absolute speech levels (the paper) instead of measuring them against the running peak\n"
    "  --photometric P    texture normalisation: meanvar (default) or none\n"
    "  --seed N           k-means seed (default 1)\n"
    "  --quiet            no progress bar or summary\n";

namespace {

void fps_fraction(double fps, int &n, int &d) {
  if (std::abs(fps - std::round(fps)) < 1e-3) { n = int(std::round(fps)); d = 1; return; }
  if (std::abs(fps * 1.001 - std::round(fps * 1.001)) < 1e-3) { n = int(std::round(fps * 1.001)) * 1000; d = 1001; return; }
  n = int(std::round(fps * 1000)); d = 1000;
}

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
  cv::VideoCapture cap(path);
  if (!cap.isOpened()) throw speechface::Error(path + ": cannot open video");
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

int main(int argc, char **argv) {
  cli::Args args(argc, argv,
                 {"--video", "--audio", "--landmarks", "-o", "--clusters", "--norm", "--context", "--smoothing",
                  "--photometric", "--seed", "--gate-db", "--save-landmarks", "--report",
                  "--landmark-smoothing"},
                 {"--quiet", "--no-level-norm"}, kUsage);
  using namespace speechface;
  const std::vector<std::string> videos = args.get_all("--video");
  const std::vector<std::string> audios = args.get_all("--audio");
  const std::vector<std::string> marks = args.get_all("--landmarks");
  if (videos.empty()) args.fail("missing --video");
#ifdef SPEECHFACE_HAVE_LANDMARKS
  if (!marks.empty() && marks.size() != videos.size()) args.fail("give one --landmarks per --video, or none");
  if (!marks.empty() && args.has("--save-landmarks")) args.fail("--save-landmarks writes found landmarks; --landmarks gives them");
#else
  if (marks.size() != videos.size())
    args.fail("give one --landmarks per --video (this build has no automatic landmarks: it was built without dlib)");
#endif
  if (!audios.empty() && audios.size() != videos.size()) args.fail("give one --audio per --video, or none");
  const std::string out = args.require("-o");
  TrainOptions opt;
  opt.clusters = args.get_int("--clusters", 60, 1, 1000);
  opt.smoothing = args.get_int("--smoothing", 3, 1, 25);
  opt.seed = uint64_t(args.get_int("--seed", 1, 0, 1 << 30));
  opt.features.context = args.get_int("--context", 0, 0, 10);
  opt.features.gate_db = args.get_double("--gate-db", 35.0, 0.0, 120.0);
  opt.features.level_norm = !args.flag("--no-level-norm");
  const bool quiet = args.flag("--quiet");
  try {
    opt.features.norm = feature_norm_from_string(args.get("--norm", "none"));
    const std::string ph = args.get("--photometric", "meanvar");
    if (ph == "meanvar") opt.photometric = Photometric::MeanVariance;
    else if (ph == "none") opt.photometric = Photometric::None;
    else args.fail("--photometric must be meanvar or none");

    std::vector<TrainingSequence> seqs;
    std::vector<std::unique_ptr<cv::VideoCapture>> caps(videos.size());
    std::vector<int> positions(videos.size(), 0);
    int missing = 0, landmarked = 0, landmark_frames = 0;
    std::vector<std::string> notes;
    for (size_t i = 0; i < videos.size(); ++i) {
      caps[i] = std::make_unique<cv::VideoCapture>(videos[i]);
      cv::VideoCapture &cap = *caps[i];
      if (!cap.isOpened()) throw Error(videos[i] + ": cannot open video");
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
      if (!quiet && (tl.empty_slots || tl.doubled))
        std::printf("%s: variable frame rate: %zu frames on a %d/%d fps timeline, %d frame times have no frame%s\n",
                    videos[i].c_str(), tl.slot_of.size(), fn, fd, tl.empty_slots,
                    tl.doubled ? (", " + std::to_string(tl.doubled) + " frames share a time and are left out").c_str() : "");
      missing += tl.empty_slots;
      if (i == 0) { opt.fps_n = fn; opt.fps_d = fd; }
      else if (fn != opt.fps_n || fd != opt.fps_d) throw Error(videos[i] + ": frame rate differs from the first video");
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
      s.audio = media::decode_audio(audios.empty() ? videos[i] : audios[i]);
      s.sample_rate = media::kAnalysisRate;
      LandmarkTrack track;
      if (!marks.empty()) {
        const std::string &lm = marks[i];
        const bool dir = g_file_test(lm.c_str(), G_FILE_TEST_IS_DIR);
        track = dir ? read_pts_dir(lm, fps) : read_landmarks_csv(lm);
        track.shapes = to_slots(track.shapes, lm);
      } else {
#ifdef SPEECHFACE_HAVE_LANDMARKS
        Progress lbar(quiet);
        TrackerOptions topt;
        if (args.has("--landmark-smoothing") &&
            (std::sscanf(args.get("--landmark-smoothing").c_str(), "%d,%d", &topt.mouth_window, &topt.rigid_window) != 2 ||
             topt.mouth_window < 1 || topt.rigid_window < 1 || topt.mouth_window > 99 || topt.rigid_window > 99 ||
             topt.mouth_window % 2 == 0 || topt.rigid_window % 2 == 0))
          args.fail("--landmark-smoothing must be two odd window lengths, e.g. 5,9");
        const VideoLandmarks vl = landmark_video(videos[i], topt, [&](double f) { lbar("landmarks", f); });
        lbar("landmarks", 1.0);
        track = vl.track;
        track.shapes = to_slots(track.shapes, videos[i] + " (landmarked)");
        track.times.resize(track.shapes.size());
        for (size_t k = 0; k < track.times.size(); ++k) track.times[k] = double(k) * tl.interval_s;
        const TrackerStats &st = vl.stats;
        if (!quiet) std::printf("%s: %s\n", videos[i].c_str(), st.to_string().c_str());
        notes.push_back(videos[i] + ": " + st.to_string() + ".");
        landmarked += st.ok;
        landmark_frames += st.frames;
        if (args.has("--save-landmarks")) {
          const std::string path = args.get("--save-landmarks") + (i ? "." + std::to_string(i + 1) : "");
          write_landmarks_csv(path, track);
          if (!quiet) std::printf("wrote %s\n", path.c_str());
        }
        if (st.frames == 0) throw Error(videos[i] + ": the video has no frames");
        if (st.ok < std::max(kMinTrainingFrames, st.frames / 2)) {
          std::string why = st.to_string() + ". ";
          if (st.too_small > st.no_face && st.too_small > st.collapsed)
            why += "The face is too small: film closer, at least 20 pixels between the outer eye corners.";
          else if (st.ok == 0 && st.no_face == st.frames)
            why += "No face was found: the speaker should face the camera, well lit, the whole face in view.";
          else
            why += "Too few frames have a usable face: the speaker should face the camera, well lit, "
                   "the whole face in view and not covered.";
          throw Error(videos[i] + ": " + why + " (Or give the landmarks with --landmarks.)");
        }
#endif
      }
      s.shapes = track.shapes;
      const size_t idx = i;
      s.read_frame = [&caps, &positions, idx, src_of = tl.src_of, w = s.width, h = s.height](int slot,
                                                                                        std::vector<uint8_t> &rgb) {
        if (slot < 0 || slot >= int(src_of.size()) || src_of[size_t(slot)] < 0) return false;
        const int index = src_of[size_t(slot)];
        cv::VideoCapture &c = *caps[idx];
        while (positions[idx] < index) {
          if (!c.grab()) return false;
          ++positions[idx];
        }
        cv::Mat bgr;
        if (!c.read(bgr)) return false;
        ++positions[idx];
        if (bgr.cols != w || bgr.rows != h || bgr.type() != CV_8UC3) return false;
        cv::Mat dst(h, w, CV_8UC3, rgb.data());
        cv::cvtColor(bgr, dst, cv::COLOR_BGR2RGB);
        return true;
      };
      seqs.push_back(std::move(s));
    }
    Progress bar(quiet);
    opt.progress = [&bar](const std::string &st, double f) { bar(st, f); };
    TrainSummary summary;
    TrainReport rep;
    Model m = train_model(seqs, opt, &summary, args.has("--report") ? &rep : nullptr);
    summary.frames_no_face -= missing;  // those were empty slots, not frames without a face
    summary.frames_missing = missing;
    save_model(m, out);
    const report::Verdict verdict = report::assess(summary, landmarked, landmark_frames, double(opt.fps_n) / opt.fps_d);
    if (!quiet) {
      std::printf("%s", summary.to_string().c_str());
      for (const auto &l : verdict.lines) std::printf("%s\n", l.c_str());
      std::printf("wrote %s\n", out.c_str());
    }
    if (args.has("--report")) {
      report::write(args.get("--report"), rep, summary, verdict, notes);
      if (!quiet) std::printf("wrote %s/index.html\n", args.get("--report").c_str());
    }
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
