// speechface-resync: lip re-sync. The speaker's own video comes back with
// only the mouth changed, following new speech.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "cli.h"
#include "speechface/train/footage.h"
#include "media.h"
#include "progress.h"
#include "speechface/error.h"
#include "speechface/eval/lipsync.h"
#include "speechface/geometry/landmark_io.h"
#include "speechface/resync/resync.h"
#include "speechface/video/frozen.h"
#include "speechface/video/open.h"
#include "synth_args.h"
#include "speechface/numerics.h"

// The usage, with the synthesis options but the eyes' (synth_usage(false)):
// a re-sync keeps the footage's eyes.
static std::string usage() {
  return std::string(
             "usage: speechface-resync --video IN --audio NEW [--model M.sfm] -o OUT.mp4 [options]\n"
             "\n"
             "Lip re-sync: gives back the video IN with only the mouth changed, following the\n"
             "speech in NEW (any speaker, any language; WAV or anything GStreamer decodes),\n"
             "and NEW muxed in. Every other pixel, the head's motion, blinks and background\n"
             "are IN's own. The output has IN's frames, one for one: speech shorter than the\n"
             "video leaves the mouth closed at the end, longer speech is cut.\n"
             "\n"
             "  --video IN         the speaker's footage\n"
             "  --audio NEW        the new speech\n"
             "  --model M.sfm      a model of this speaker (speechface-train). Without it, one is\n"
             "                     trained on IN first (its own face and speech; best with 30 s or more)\n"
             "  --save-model M     with no --model: keep the model trained on IN\n"
             "  -o OUT.mp4         H.264 MP4 with NEW muxed in\n"
             "  --landmarks F.csv  the output's landmarks: the tracked face with the re-synced mouth\n"
             "  --stats            measure the re-sync and print the figures (docs/quality.md): PSNR over\n"
             "                     the mouth against IN (the truth when NEW is IN's own speech), pixels\n"
             "                     changed outside the mouth, the mouth's sharpness, contrast, colour\n"
             "                     and flicker against IN's, the seam's gradient ratio, the mouth\n"
             "                     corners against IN's, the mouth's openness (tracked on the output)\n"
             "                     against IN's and against --truth's, and the speed\n"
             "  --truth V          with --stats: a video whose real mouth the re-synced one should follow\n"
             "                     (the video NEW was taken from)\n"
             "  --fits N           shape fits a frame the face tracker averages to place the mouth (1-5,\n"
             "                     default 1); --stats reads the output and --truth with 5, as speechface-eval\n") +
         synth_usage(false) + "  --quiet            no progress bar\n";
}

namespace {

using namespace speechface;

// Seam and region measures of one frame: the mouth patch is the region the
// re-sync drew (the convex hull of the placed mouth points).
struct FrameStats {
  double se = 0;             // squared error inside the patch, summed over channels
  long inside = 0;           // patch pixels
  long changed_outside = 0;  // pixels changed outside the patch (dilated by 1 px)
  double grad_out = 0, grad_in = 0;  // mean gradient magnitude on the patch border: output, input
};

FrameStats frame_stats(const cv::Mat &in, const cv::Mat &out, const std::vector<float> &lm,
                       const std::vector<int> &mouth_points) {
  FrameStats fs;
  std::vector<cv::Point> pts, hull;
  for (int p : mouth_points) pts.emplace_back(int(std::lround(lm[2 * size_t(p)])), int(std::lround(lm[2 * size_t(p) + 1])));
  cv::convexHull(pts, hull);
  cv::Mat mask(in.size(), CV_8U, cv::Scalar(0));
  cv::fillConvexPoly(mask, hull, cv::Scalar(255));
  cv::Mat grown;
  cv::dilate(mask, grown, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  cv::Mat diff;
  cv::absdiff(in, out, diff);
  for (int y = 0; y < in.rows; ++y) {
    const uint8_t *d = diff.ptr<uint8_t>(y), *m = mask.ptr<uint8_t>(y), *g = grown.ptr<uint8_t>(y);
    for (int x = 0; x < in.cols; ++x) {
      const int e = d[3 * x] + d[3 * x + 1] + d[3 * x + 2];
      if (m[x]) {
        fs.se += double(d[3 * x]) * d[3 * x] + double(d[3 * x + 1]) * d[3 * x + 1] + double(d[3 * x + 2]) * d[3 * x + 2];
        ++fs.inside;
      } else if (!g[x] && e) {
        ++fs.changed_outside;
      }
    }
  }
  // The blend boundary: a 5-pixel band along the hull's edge.
  cv::Mat inner, band;
  cv::erode(mask, inner, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(5, 5)));
  cv::subtract(grown, inner, band);
  auto grad = [&](const cv::Mat &rgb) {
    cv::Mat grey, gx, gy, mag;
    cv::cvtColor(rgb, grey, cv::COLOR_RGB2GRAY);
    cv::Sobel(grey, gx, CV_32F, 1, 0);
    cv::Sobel(grey, gy, CV_32F, 0, 1);
    cv::magnitude(gx, gy, mag);
    return cv::mean(mag, band)[0];
  };
  fs.grad_out = grad(out);
  fs.grad_in = grad(in);
  return fs;
}

// The mouth box: the lips' (48-67) bounding box on IN's tracked face, grown by
// a quarter of its width on every side, clipped to the frame.
cv::Rect mouth_box(const std::vector<float> &face, int W, int H) {
  float x0 = 1e9f, y0 = 1e9f, x1 = -1e9f, y1 = -1e9f;
  for (int p = 48; p < 68; ++p) {
    x0 = std::min(x0, face[2 * size_t(p)]); x1 = std::max(x1, face[2 * size_t(p)]);
    y0 = std::min(y0, face[2 * size_t(p) + 1]); y1 = std::max(y1, face[2 * size_t(p) + 1]);
  }
  const float m = 0.25f * (x1 - x0);
  const cv::Rect r(cv::Point(int(std::floor(x0 - m)), int(std::floor(y0 - m))),
                   cv::Point(int(std::ceil(x1 + m)), int(std::ceil(y1 + m))));
  return r & cv::Rect(0, 0, W, H);
}

// Detail inside a box: the variance of the grey image's Laplacian.
double laplacian_variance(const cv::Mat &rgb, const cv::Rect &box) {
  cv::Mat grey, lap;
  cv::cvtColor(rgb(box), grey, cv::COLOR_RGB2GRAY);
  cv::Laplacian(grey, lap, CV_64F);
  cv::Scalar mu, sd;
  cv::meanStdDev(lap, mu, sd);
  return sd[0] * sd[0];
}

// Mean absolute change of the grey level inside a box between two frames.
double frame_change(const cv::Mat &a, const cv::Mat &b, const cv::Rect &box) {
  cv::Mat ga, gb, d;
  cv::cvtColor(a(box), ga, cv::COLOR_RGB2GRAY);
  cv::cvtColor(b(box), gb, cv::COLOR_RGB2GRAY);
  cv::absdiff(ga, gb, d);
  return cv::mean(d)[0];
}

double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return std::isnan(x); }), v.end());
  if (v.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(v.begin(), v.begin() + long(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char **argv) {
  static const std::string u = usage();
  std::set<std::string> opts = {"--video", "--audio", "--model", "--save-model", "-o", "--landmarks", "--truth",
                                "--fits"};
  opts.insert(kSynthOptions.begin(), kSynthOptions.end());
  std::set<std::string> flags = {"--quiet", "--stats"};
  flags.insert(kSynthFlags.begin(), kSynthFlags.end());
  cli::Args args(argc, argv, opts, flags, u.c_str());
  const std::string video = args.require("--video"), speech = args.require("--audio");
  if (!args.has("-o") && !args.has("--landmarks") && !args.flag("--stats"))
    args.fail("nothing to write: give -o OUT.mp4, --landmarks OUT.csv or --stats");
  if (args.has("--save-model") && args.has("--model")) args.fail("--save-model keeps a model trained on IN; --model gives one");
  if (args.has("--truth") && !args.flag("--stats")) args.fail("--truth is for --stats");
  // The eyes and their blinks are the footage's own: only the mouth is drawn.
  for (const char *eyes : {"--eyes", "--blink-seed"})
    if (args.has(eyes)) args.fail(std::string(eyes) + " is not for a re-sync: the eyes are the footage's own");
  const SynthOptions so = synth_options(args);
  const bool quiet = args.flag("--quiet"), stats = args.flag("--stats");
  TrackerOptions place;  // the tracker that places the mouth
  place.fits = args.get_int("--fits", 1, 1, 5);
  TrackerOptions measure;  // --stats' readings, as speechface-eval's
  measure.fits = kSteadyFits;
  try {
    // Every output checked before any work (training can take a minute);
    // each written under a temporary name and moved into place only when all
    // of them are done.
    std::unique_ptr<media::Output> out_mp4, out_csv;
    if (args.has("-o")) out_mp4 = std::make_unique<media::Output>(args.get("-o"));
    if (args.has("--landmarks")) out_csv = std::make_unique<media::Output>(args.get("--landmarks"));
    if (args.has("--save-model")) media::check_writable(args.get("--save-model"));
    cv::VideoCapture cap;
    if (!open_video(cap, video)) throw Error(cannot_open_video(video));
    const int W = int(cap.get(cv::CAP_PROP_FRAME_WIDTH)), H = int(cap.get(cv::CAP_PROP_FRAME_HEIGHT));
    const double fps = cap.get(cv::CAP_PROP_FPS);
    if (!(fps > 0 && fps < 1000)) throw Error(video + ": unknown frame rate");
    if (W < 16 || H < 16) throw Error(video + ": the video has no usable frames");
    int fps_n = 25, fps_d = 1;
    fps_fraction(fps, fps_n, fps_d);
    // The speech first: an unreadable NEW fails before any training.
    constexpr int kRate = 48000;
    media::AudioTiming timing;
    std::vector<float> audio = media::decode_audio(speech, kRate, &timing);
    if (!quiet)
      for (const std::string &note : media::audio_timing_notes(timing)) std::printf("%s: %s\n", speech.c_str(), note.c_str());
    std::shared_ptr<const Model> model;
    if (args.has("--model")) {
      model = load_model(args.get("--model"));
    } else {
      speechface::portable_numerics();  // the same model from the same footage on every machine
      if (!quiet) std::printf("no --model: training one on %s first\n", video.c_str());
      // No hint of --landmarks: here it names the output's landmark file.
      FootageOptions fo = media::footage_options(
          quiet, "it has no speech to train on: train a model with speechface-train --video IN --audio SPEECH, "
                 "then give it with --model");
      fo.videos = {video};
      Footage footage(fo);
      TrainOptions to;
      to.mouth_frames = media::kFootageMouthFrames;
      to.features.gate_db = media::kFootageGateDb;
      to.motion_stage = media::motion_stage(quiet);
      to.fps_n = footage.fps_n;
      to.fps_d = footage.fps_d;
      Progress tbar(quiet);
      to.progress = [&tbar](const std::string &st, double f) { tbar(st, f); };
      TrainSummary summary;
      auto m = std::make_shared<Model>(train_model(footage.seqs, to, &summary, nullptr));
      if (!quiet) std::printf("%s", summary.to_string().c_str());
      if (args.has("--save-model")) {
        save_model(*m, args.get("--save-model"));
        if (!quiet) std::printf("wrote %s\n", args.get("--save-model").c_str());
      }
      model = m;
    }
    if (model->frame_width != W || model->frame_height != H)
      if (!quiet)
        std::printf("note: the model was trained on %dx%d frames, the video is %dx%d\n", model->frame_width,
                    model->frame_height, W, H);
    // Frame count: the container's, checked by decoding (a count of 0 or a
    // wrong one is common); the speech is cut or padded with silence to it.
    long frames = long(cap.get(cv::CAP_PROP_FRAME_COUNT));
    Resyncer rs(model, so, place, kRate, fps_n, fps_d);
    std::unique_ptr<FaceTracker> out_tracker, truth_tracker;
    std::unique_ptr<cv::VideoCapture> truth_cap;
    if (stats) {
      out_tracker = std::make_unique<FaceTracker>(measure);
      if (args.has("--truth")) {
        truth_cap = std::make_unique<cv::VideoCapture>();
        if (!open_video(*truth_cap, args.get("--truth"))) throw Error(cannot_open_video(args.get("--truth")));
        truth_tracker = std::make_unique<FaceTracker>(measure);
      }
    }
    std::vector<float> mux = audio;
    const double samples_per_frame = double(kRate) * fps_d / fps_n;
    if (frames > 0) mux.resize(size_t(std::lround(frames * samples_per_frame)), 0.0f);
    std::unique_ptr<media::Mp4Writer> mp4;
    if (out_mp4) mp4 = std::make_unique<media::Mp4Writer>(out_mp4->write_to(), W, H, fps_n, fps_d, mux, kRate);
    LandmarkTrack track;
    track.n_points = 68;
    Progress bar(quiet);
    size_t pushed = 0;
    long n = 0, faces = 0;
    double t0 = 0, last_t = 0;
    double process_s = 0;
    std::vector<double> open_out, open_placed, open_in, open_truth, corner_err, psnr_frames, seam_ratio;
    // Sharpness and flicker over the mouth box, output and IN: Laplacian
    // variance per frame, and the change from the frame before.
    double lap_out = 0, lap_in = 0, change_out = 0, change_in = 0;
    // Contrast and colour over the mouth box, per channel (R, G, B): the sums
    // of the output's and IN's s.d., and of their means' difference. A
    // sharpness figure that moves with the contrast's square is contrast, not
    // detail (docs/quality.md).
    double sd_out[3] = {0, 0, 0}, sd_in[3] = {0, 0, 0}, mean_diff[3] = {0, 0, 0};
    long lap_frames = 0, change_frames = 0;
    // The same sharpness over the frames where the synthesised mouth rests
    // (FrameInfo::rest): a mouth at rest shows one training frame throughout.
    double lap_out_rest = 0, lap_in_rest = 0;
    long lap_frames_rest = 0;
    // Motion from any voice (synth/motion.h): the stage's share per frame.
    double shared_sum = 0;
    long shared_frames = 0;
    cv::Mat prev_in, prev_out;
    bool prev_face = false;
    long changed_outside = 0;
    cv::Mat bgr, rgb, before;
    // A picture repeated exactly for half a second: the video froze, or its
    // frame size changed and OpenCV's reader keeps giving the last frame.
    RepeatWatch watch(double(fps_n) / fps_d);
    long frozen = 0, frozen_from = -1;
    const std::vector<int> &mouth_points = model->nodes[1].points;
    for (;; ++n) {
      if (!cap.read(bgr)) break;
      if (bgr.cols != W || bgr.rows != H || bgr.type() != CV_8UC3)
        throw Error(video + ": frame " + std::to_string(n) + " changes size or format");
      const int repeats = watch.see(bgr);
      if (watch.became_frozen()) {
        frozen += repeats;
        if (frozen_from < 0) frozen_from = n - repeats + 1;
      } else if (watch.frozen()) {
        ++frozen;
      }
      cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
      if (stats) rgb.copyTo(before);
      // The frame's own time (variable-frame-rate footage keeps its timing);
      // a time that does not advance is taken as one nominal frame later.
      double t = cap.get(cv::CAP_PROP_POS_MSEC) / 1000.0;
      if (n == 0) t0 = t;
      t -= t0;
      if (n > 0 && !(t > last_t)) t = last_t + double(fps_d) / fps_n;
      last_t = t;
      const long target = std::max(rs.synth().next_frame(), long(std::lround(t * fps_n / fps_d)));
      // Speech up to this frame's time plus the latency (silence past NEW's end).
      const auto t0 = std::chrono::steady_clock::now();
      while (rs.synth().frames_ready() <= target - rs.synth().next_frame()) {
        const size_t chunk = size_t(samples_per_frame) + 1;
        if (pushed < audio.size()) {
          const size_t k = std::min(chunk, audio.size() - pushed);
          rs.synth().push(audio.data() + pushed, k);
          pushed += k;
        } else {
          static const std::vector<float> quiet_chunk(4096, 0.0f);
          rs.synth().push(quiet_chunk.data(), std::min(chunk, quiet_chunk.size()));
        }
      }
      while (rs.synth().next_frame() < target) rs.synth().skip(nullptr);
      FrameInfo info;
      ImageView view{rgb.data, W, H, size_t(rgb.step), 3, false};
      const ResyncResult r = rs.process(view, &info);
      process_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (r.face) ++faces;
      if (mp4) mp4->push(rgb.data, t);
      track.times.push_back(t);
      Eigen::VectorXd s;
      if (r.face) {
        s.resize(136);
        for (int k = 0; k < 136; ++k) s(k) = info.landmarks[size_t(k)];
      }
      track.shapes.push_back(s);
      if (stats) {
        shared_sum += info.shared;
        ++shared_frames;
        const double nan = std::numeric_limits<double>::quiet_NaN();
        const FitResult fo = out_tracker->track(rgb.data, W, H, size_t(rgb.step));
        open_out.push_back(fo.status == FitStatus::Ok ? lipsync::openness(fo.shape.data()) : nan);
        open_placed.push_back(r.face ? double(r.openness) : nan);
        open_in.push_back(r.face ? lipsync::openness(rs.tracked().data()) : nan);  // IN's mouth, as the re-sync tracked it
        if (r.face && fo.status == FitStatus::Ok) {
          // The mouth corners (48, 54) found on the output against those found on the input.
          const std::vector<float> &ti = rs.tracked();
          const double eye = std::hypot(ti[72] - ti[90], ti[73] - ti[91]);
          double e = 0;
          for (int p : {48, 54}) e = std::max(e, std::hypot(fo.shape(2 * p) - ti[2 * size_t(p)], fo.shape(2 * p + 1) - ti[2 * size_t(p) + 1]));
          corner_err.push_back(e / eye);
        }
        if (r.face) {
          FrameStats fs = frame_stats(before, rgb, info.landmarks, mouth_points);
          if (fs.inside > 0) {
            const double mse = fs.se / (3.0 * fs.inside);
            psnr_frames.push_back(mse > 0 ? 10 * std::log10(255.0 * 255.0 / mse) : 99.0);
          }
          changed_outside += fs.changed_outside;
          if (fs.grad_in > 0) seam_ratio.push_back(fs.grad_out / fs.grad_in);
          const cv::Rect box = mouth_box(rs.tracked(), W, H);
          if (box.width >= 4 && box.height >= 4) {
            const double lo = laplacian_variance(rgb, box), li = laplacian_variance(before, box);
            lap_out += lo;
            lap_in += li;
            if (info.rest) {
              lap_out_rest += lo;
              lap_in_rest += li;
              ++lap_frames_rest;
            }
            cv::Scalar mo, so, mi, si;
            cv::meanStdDev(rgb(box), mo, so);
            cv::meanStdDev(before(box), mi, si);
            for (int k = 0; k < 3; ++k) {
              sd_out[k] += so[k];
              sd_in[k] += si[k];
              mean_diff[k] += mo[k] - mi[k];
            }
            ++lap_frames;
            if (prev_face) {
              change_out += frame_change(prev_out, rgb, box);
              change_in += frame_change(prev_in, before, box);
              ++change_frames;
            }
          }
        }
        if (r.face) {
          before.copyTo(prev_in);
          rgb.copyTo(prev_out);
        }
        prev_face = r.face;
        if (truth_tracker) {
          cv::Mat tb, tr;
          double ot = nan;
          if (truth_cap->read(tb)) {
            cv::cvtColor(tb, tr, cv::COLOR_BGR2RGB);
            const FitResult ft = truth_tracker->track(tr.data, tr.cols, tr.rows, size_t(tr.step));
            if (ft.status == FitStatus::Ok) ot = lipsync::openness(ft.shape.data());
          }
          open_truth.push_back(ot);
        }
      }
      if (frames > 0) bar("re-syncing", double(n) / double(frames));
    }
    if (n == 0) throw Error(video + ": the video has no frames");
    bar("re-syncing", 1.0);
    if (frames != n && mp4) {
      // The container's count was wrong: the muxed speech was cut or padded to
      // it. Rare; say so rather than hide it.
      if (!quiet) std::printf("note: %s has %ld frames, its header said %ld\n", video.c_str(), n, frames);
    }
    if (faces == 0)
      throw Error(video + ": no face in any of its " + std::to_string(n) +
                  " frames: nothing was re-synced, and nothing was written");
    if (mp4) mp4->finish();
    if (out_csv) write_landmarks_csv(out_csv->write_to(), track);
    if (out_mp4) out_mp4->commit();
    if (out_csv) out_csv->commit();
    if (faces < n)
      std::fprintf(stderr, "warning: %ld of the %ld frames had no face the tracker could find: they are the footage's "
                           "own, not re-synced\n", n - faces, n);
    if (!quiet) {
      std::printf("%ld frames (%dx%d, %d/%d fps): the mouth re-synced in %ld, %ld without a face passed through\n", n,
                  W, H, fps_n, fps_d, faces, n - faces);
      std::printf("speech: %.2f s for %.2f s of video%s\n", double(audio.size()) / kRate, double(n) * fps_d / fps_n,
                  double(audio.size()) / kRate > double(n) * fps_d / fps_n + 0.05 ? " (cut at the video's end)" : "");
    }
    if (frozen > 0)
      std::fprintf(stderr,
                   "warning: %ld frames, the first from frame %ld, were one picture repeated: the video froze, or "
                   "its frame size changes mid-stream, which the reader cannot follow (re-encode it at one size "
                   "first). Their mouth moves on a still picture.\n",
                   frozen, frozen_from);
    if (rs.misfit())
      std::fprintf(stderr,
                   "warning: the model does not fit this face (median fit error %.3f of the eye distance, above "
                   "%.2f): it is probably a model of someone else. Train one on this person's footage "
                   "(speechface-train), or leave out --model to train on this video.\n",
                   rs.median_fit_error(), Resyncer::kMisfit);
    if (stats) {
      auto mean = [](const std::vector<double> &v) {
        double s = 0;
        int c = 0;
        for (double x : v) if (!std::isnan(x)) { s += x; ++c; }
        return c ? s / c : std::numeric_limits<double>::quiet_NaN();
      };
      std::printf("stats:\n");
      std::printf("  speed                       %.1f frames/s (tracking and re-sync, one thread; decode/encode not counted)\n",
                  double(n) / process_s);
      std::printf("  latency                     %.1f ms (the synthesiser's; the tracker adds none)\n",
                  rs.synth().latency_seconds() * 1000);
      std::printf("  fit error                   %.4f (median, of the eye distance)\n", rs.median_fit_error());
      if (!model->shared.empty() && shared_frames > 0) {
        const double share = shared_sum / double(shared_frames);
        std::printf("  motion from any voice       the stage's share %.2f (mean over frames; 0: the speaker's own mapping, "
                    "1: the stage's)\n", share);
        if (so.shared_motion < 0)
          std::printf("                              %s\n",
                      share < 0.05   ? "the voice was taken for the speaker's own (--shared-motion 1 if it is another's)"
                      : share > 0.95 ? "the voice was taken for another's"
                                     : "the voice was taken for another's in part of the frames, or heard to be "
                                       "another's only after a while (--shared-motion 1 if it is another's)");
      }
      std::printf("  PSNR over the mouth vs IN   %.2f dB (median over frames; mean %.2f)\n", median(psnr_frames),
                  mean(psnr_frames));
      std::printf("  pixels changed outside      %ld (over %ld frames)\n", changed_outside, n);
      std::printf("  sharpness over the mouth    %.3f (Laplacian variance in the mouth box, output over IN, %ld frames)\n",
                  lap_in > 0 ? lap_out / lap_in : std::numeric_limits<double>::quiet_NaN(), lap_frames);
      if (lap_frames_rest > 0 && lap_frames_rest < lap_frames && lap_in_rest > 0 && lap_in > lap_in_rest)
        std::printf("                              while the mouth speaks %.3f (%ld frames), while it rests %.3f (%ld)\n",
                    (lap_out - lap_out_rest) / (lap_in - lap_in_rest), lap_frames - lap_frames_rest,
                    lap_out_rest / lap_in_rest, lap_frames_rest);
      if (lap_frames > 0 && sd_in[0] > 0 && sd_in[1] > 0 && sd_in[2] > 0) {
        std::printf("  contrast over the mouth     R %.3f, G %.3f, B %.3f (s.d. in the mouth box, output over IN)\n",
                    sd_out[0] / sd_in[0], sd_out[1] / sd_in[1], sd_out[2] / sd_in[2]);
        std::printf("  colour over the mouth       R %+.1f, G %+.1f, B %+.1f (mean in the mouth box, output less IN, of 255)\n",
                    mean_diff[0] / double(lap_frames), mean_diff[1] / double(lap_frames), mean_diff[2] / double(lap_frames));
      }
      std::printf("  flicker over the mouth      %.3f (mean absolute change from the frame before in the mouth box,\n"
                  "                              output over IN, %ld frame pairs)\n",
                  change_in > 0 ? change_out / change_in : std::numeric_limits<double>::quiet_NaN(), change_frames);
      std::printf("  seam gradient ratio         %.3f (median; output over input on the patch border)\n",
                  median(seam_ratio));
      std::vector<double> ce = corner_err;
      std::sort(ce.begin(), ce.end());
      std::printf("  mouth corners vs IN's       median %.4f, 95th percentile %.4f of the eye distance (found on output and input)\n",
                  median(corner_err), ce.empty() ? 0.0 : ce[size_t(0.95 * double(ce.size() - 1))]);
      std::printf("  found on output vs placed   r %.3f (does the picture show the mouth the model meant?)\n",
                  lipsync::pearson(open_placed, open_out));
      std::printf("  openness vs IN's            r0 %.3f, r0_hp %.3f (found on the output, against IN's as the re-sync\n"
                  "                              tracked it: the truth when NEW is IN's own speech)\n",
                  lipsync::pearson(open_in, open_out),
                  lipsync::pearson(lipsync::highpass(open_in), lipsync::highpass(open_out)));
      if (!open_truth.empty()) {
        const double r0 = lipsync::pearson(open_truth, open_out);
        const double hp = lipsync::pearson(lipsync::highpass(open_truth), lipsync::highpass(open_out));
        const lipsync::Lag lag = lipsync::best_lag(open_truth, open_out);
        std::printf("  openness vs --truth         r0 %.3f, r0_hp %.3f, best lag %+d (r %.3f); found on the output\n", r0,
                    hp, lag.lag, lag.r);
        std::printf("                              r0 %.3f, r0_hp %.3f: the re-synced mouth's own landmarks\n",
                    lipsync::pearson(open_truth, open_placed),
                    lipsync::pearson(lipsync::highpass(open_truth), lipsync::highpass(open_placed)));
        std::printf("  openness s.d. over truth's  %.3f (found on the output)\n",
                    lipsync::stddev(open_out) / lipsync::stddev(open_truth));
      }
    }
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
