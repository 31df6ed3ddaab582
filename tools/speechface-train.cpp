// speechface-train: learns a speaker's hierarchical speech-appearance model
// from a video of them talking: the landmarks of each frame come from a file
// or are found automatically (dlib).
#include <algorithm>
#include <cmath>
#include <chrono>
#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include <glib.h>

#include "cli.h"
#include "speechface/train/footage.h"
#include "media.h"
#include "progress.h"
#include "report.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"
#include "speechface/train/trainer.h"
#ifdef SPEECHFACE_HAVE_LANDMARKS
#include "speechface/detect/face_tracker.h"
#include "speechface/numerics.h"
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
    "  --landmark-fits N  shape fits a frame the face tracker averages: steadier landmarks (default 5,\n"
    "                     1-5; 1 takes about 40 % of the landmarking time)\n"
    "  --report DIR       write DIR/index.html: plots of what was learned and whether the footage was good enough\n"
    "  -o MODEL.sfm       the model to write\n"
    "  --clusters K       mixture components per node (default 60; fewer when frames are few)\n"
    "  --norm N           speech feature normalisation: none (default, the paper), cmvn, or speech-cmvn\n"
    "                     (running statistics updated on speech frames only)\n"
    "  --context K        MFCC frames stacked each side (default 0, the paper)\n"
    "  --smoothing N      default synthesis smoothing window in frames, odd (default 3)\n"
    "  --gate-db D        frames more than D dB below the running speech peak count as silence (default 30; 0 = off)\n"
    "  --speech-hold-s S  over a noise floor, frames under 15 dB above it that come S seconds after the\n"
    "                     last louder one count as silence (default 0 = off; docs/quality.md)\n"
    "  --vad L            frames WebRTC's voice activity detector hears no voice in count as silence:\n"
    "                     1-4 (very low to high likelihood of calling sound voice; default 2), 0 = off\n"
    "  --no-level-norm    keep absolute speech levels (the paper) instead of measuring them against the running peak\n"
    "  --photometric P    texture normalisation: meanvar (default) or none\n"
    "  --texture-scale S  texture resolution against the default (0.1-4, default 1): smaller models\n"
    "                     load and synthesise faster and show less detail\n"
    "  --mouth-frames N   keep up to N of the footage's frames of the mouth (evenly spaced), so that\n"
    "                     synthesis can take the mouth's texture from the speaker's own frames\n"
    "                     (texture=frames; default 3000, about 2 minutes at 25 fps; 0 = none, the\n"
    "                     paper's texture PCA only). Each frame adds 3 bytes a mouth texture sample\n"
    "  --no-shared-motion train without the shared motion stage: the model then follows only this\n"
    "                     speaker's own voice (the paper). With it (the default) the model also\n"
    "                     carries the default model's mapping from any voice to the mouth's\n"
    "                     shape, mapped onto this speaker's range (docs/training.md)\n"
    "  --speech-offset S  where the speech sits against the picture: auto (default) measures it in each\n"
    "                     video and takes out a clear offset (printed); S seconds (positive: the\n"
    "                     speech is late) takes S out of every video's speech; 0 trains as recorded\n"
    "  --seed N           k-means seed (default 1)\n"
    "  --quiet            no progress bar or summary\n";

int main(int argc, char **argv) {
  speechface::portable_numerics();  // the same model bytes on every machine
  cli::Args args(argc, argv,
                 {"--video", "--audio", "--landmarks", "-o", "--clusters", "--norm", "--context", "--smoothing",
                  "--photometric", "--seed", "--gate-db", "--speech-hold-s", "--vad", "--save-landmarks", "--report",
                  "--landmark-smoothing", "--landmark-fits", "--texture-scale", "--mouth-frames", "--speech-offset"},
                 {"--quiet", "--no-level-norm", "--no-shared-motion"}, kUsage);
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
  opt.clusters_given = args.has("--clusters");
  opt.smoothing = args.get_int("--smoothing", 3, 1, 25);
  if (opt.smoothing % 2 == 0)
    args.fail("--smoothing must be odd (a window centred on the frame); got " + std::to_string(opt.smoothing));
  opt.seed = uint64_t(args.get_int("--seed", 1, 0, 1 << 30));
  opt.features.context = args.get_int("--context", 0, 0, 10);
  opt.features.gate_db = args.get_double("--gate-db", media::kFootageGateDb, 0.0, 120.0);
  opt.features.speech_hold_s = args.get_double("--speech-hold-s", opt.features.speech_hold_s, 0.0, 10.0);
  opt.features.vad = args.get_int("--vad", opt.features.vad, 0, 4);
  opt.features.level_norm = !args.flag("--no-level-norm");
  opt.texture_scale = args.get_double("--texture-scale", 1.0, 0.1, 4.0);
  opt.mouth_frames = args.get_int("--mouth-frames", media::kFootageMouthFrames, 0, 100000);
  if (args.has("--speech-offset") && args.get("--speech-offset") != "auto") {
    const std::string text = args.get("--speech-offset");
    char *end = nullptr;
    const double v = std::strtod(text.c_str(), &end);
    if (text.empty() || !end || *end || !(v >= -2.0 && v <= 2.0))
      args.fail("--speech-offset must be auto or seconds in [-2, 2], got '" + text + "'");
    opt.speech_offset_auto = false;
    opt.speech_offset_s = v;
  }
  const bool quiet = args.flag("--quiet");
  const auto started = std::chrono::steady_clock::now();
  try {
    media::check_writable(out);  // before the footage is read, not after it is trained on
    opt.features.norm = cli::named(args, "--norm", feature_norm_names(), FeatureNorm::None);
    opt.photometric = cli::named(args, "--photometric", photometric_names(), opt.photometric);

    FootageOptions fo = media::footage_options(quiet, "give the speech with --audio FILE");
#ifdef SPEECHFACE_HAVE_LANDMARKS
    fo.landmarks_hint = "Or give the landmarks with --landmarks.";
#endif
    fo.videos = videos;
    fo.audios = audios;
    fo.landmarks = marks;
    fo.save_landmarks = args.get("--save-landmarks");
    fo.fits = args.get_int("--landmark-fits", fo.fits, 1, 5);
    if (args.has("--landmark-smoothing") &&
        (std::sscanf(args.get("--landmark-smoothing").c_str(), "%d,%d", &fo.mouth_window, &fo.rigid_window) != 2 ||
         fo.mouth_window < 1 || fo.rigid_window < 1 || fo.mouth_window > 99 || fo.rigid_window > 99 ||
         fo.mouth_window % 2 == 0 || fo.rigid_window % 2 == 0))
      args.fail("--landmark-smoothing must be two odd window lengths, e.g. 5,9");
    if (!args.flag("--no-shared-motion")) opt.motion_stage = media::motion_stage(quiet);
    Footage footage(fo);
    opt.fps_n = footage.fps_n;
    opt.fps_d = footage.fps_d;
    std::vector<TrainingSequence> &seqs = footage.seqs;
    const int missing = footage.missing, landmarked = footage.landmarked, landmark_frames = footage.landmark_frames;
    const std::vector<std::string> &notes = footage.notes;
    Progress bar(quiet);
    opt.progress = [&bar](const std::string &st, double f) { bar(st, f); };
    TrainSummary summary;
    TrainReport rep;
    Model m = train_model(seqs, opt, &summary, args.has("--report") ? &rep : nullptr);
    summary.frames_no_face -= missing;  // those were empty slots, not frames without a face
    summary.frames_missing = missing;
    save_model(m, out);
    const report::Verdict verdict = report::assess(summary, landmarked, landmark_frames, footage.frozen, double(opt.fps_n) / opt.fps_d);
    if (!quiet) {
      std::printf("%s", summary.to_string().c_str());
      for (const auto &l : verdict.lines) std::printf("%s\n", l.c_str());
      std::printf("wrote %s\n", out.c_str());
      std::printf("in all %.1f s, with reading the footage%s\n",
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count(),
                  landmarked ? " and finding its landmarks" : "");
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
