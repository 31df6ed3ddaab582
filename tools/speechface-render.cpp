// speechface-render: renders video of the model's speaker from any speech.
#include <cstdio>
#include <sys/stat.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "cli.h"
#include "media.h"
#include "progress.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"
#include "synth_args.h"

static std::string usage() {
  return std::string(
             "usage: speechface-render [--model M.sfm] --audio A [-o OUT.mp4] [--frames DIR] [--landmarks OUT.csv]\n"
             "                         [--fps N] [--size WxH] [options]\n"
             "\n"
             "Synthesises the model's speaker saying the speech in A (any speaker, any\n"
             "language; WAV or anything GStreamer decodes).\n"
             "\n"
             "  --model M.sfm      the model (default: the installed default model)\n"
             "  --audio A          the speech\n"
             "  -o OUT.mp4         H.264 MP4 with the speech muxed in\n"
             "  --frames DIR       PNG frames DIR/000000.png ...\n"
             "  --landmarks F.csv  the synthesised landmarks per frame\n"
             "  --fps N            output frame rate (default: the model's)\n"
             "  --size WxH         output size (default: the model's frame size)\n") +
         synth_usage() + "  --quiet            no progress bar\n";
}

int main(int argc, char **argv) {
  static const std::string u = usage();
  std::set<std::string> opts = {"--model", "--audio", "-o", "--frames", "--landmarks", "--fps", "--size"};
  opts.insert(kSynthOptions.begin(), kSynthOptions.end());
  std::set<std::string> flags = {"--quiet"};
  flags.insert(kSynthFlags.begin(), kSynthFlags.end());
  cli::Args args(argc, argv, opts, flags, u.c_str());
  using namespace speechface;
  const std::string audio_path = args.require("--audio");
  if (!args.has("-o") && !args.has("--frames") && !args.has("--landmarks"))
    args.fail("nothing to write: give -o OUT.mp4, --frames DIR or --landmarks OUT.csv");
  SynthOptions so = synth_options(args);
  size_option(args, so);
  const int fps = args.get_int("--fps", 0, 1, 120);
  try {
    // Every output checked before any work; each written under a temporary
    // name and moved into place only when all of them are done.
    std::unique_ptr<media::Output> out_mp4, out_csv;
    if (args.has("-o")) out_mp4 = std::make_unique<media::Output>(args.get("-o"));
    if (args.has("--landmarks")) out_csv = std::make_unique<media::Output>(args.get("--landmarks"));
    const std::string model_path = args.get("--model", default_model_path());
    auto model = load_model(model_path);
    media::AudioTiming timing;
    const std::vector<float> audio =
        media::decode_audio(audio_path, media::kAnalysisRate, &timing, "--audio must be a file with speech in it");
    if (!args.flag("--quiet"))
      for (const std::string &note : media::audio_timing_notes(timing)) std::printf("%s: %s\n", audio_path.c_str(), note.c_str());
    Synthesizer syn(model, so, media::kAnalysisRate, fps, fps > 0 ? 1 : 0);
    const int W = syn.width(), H = syn.height();
    std::unique_ptr<media::Mp4Writer> mp4;
    if (out_mp4)
      mp4 = std::make_unique<media::Mp4Writer>(out_mp4->write_to(), W, H, syn.fps_n(), syn.fps_d(), audio,
                                               media::kAnalysisRate);
    const std::string frames = args.get("--frames");
    if (!frames.empty()) {
      ::mkdir(frames.c_str(), 0755);
      struct stat sb;
      if (::stat(frames.c_str(), &sb) != 0 || !S_ISDIR(sb.st_mode)) throw Error(frames + ": cannot create directory");
    }
    LandmarkTrack track;
    track.n_points = model->scheme().n_points;
    std::vector<uint8_t> rgb(size_t(W) * H * 3);
    ImageView view{rgb.data(), W, H, size_t(W) * 3, 3, false};
    FrameInfo info;
    Progress bar(args.flag("--quiet"));
    cv::Mat bgr;
    auto drain = [&]() {
      while (syn.frames_ready() > 0) {
        syn.render(view, &info);
        if (mp4) mp4->push(rgb.data());
        if (!frames.empty()) {
          char name[32];
          std::snprintf(name, sizeof name, "/%06ld.png", info.index);
          cv::cvtColor(cv::Mat(H, W, CV_8UC3, rgb.data()), bgr, cv::COLOR_RGB2BGR);
          if (!cv::imwrite(frames + name, bgr)) throw Error(frames + name + ": cannot write");
        }
        track.times.push_back(double(info.index) * syn.fps_d() / syn.fps_n());
        Eigen::VectorXd s(long(info.landmarks.size()));
        for (size_t k = 0; k < info.landmarks.size(); ++k) s(long(k)) = info.landmarks[k];
        track.shapes.push_back(s);
      }
    };
    const size_t chunk = 1600;
    for (size_t i = 0; i < audio.size(); i += chunk) {
      syn.push(audio.data() + i, std::min(chunk, audio.size() - i));
      drain();
      bar("rendering", double(i) / audio.size());
    }
    syn.finish();
    drain();
    bar("rendering", 1.0);
    if (mp4) mp4->finish();
    if (out_csv) write_landmarks_csv(out_csv->write_to(), track);
    if (out_mp4) out_mp4->commit();
    if (out_csv) out_csv->commit();
    if (!args.flag("--quiet"))
      std::printf("%zu frames (%.2f s at %d/%d fps, %dx%d) from %s\n", track.shapes.size(),
                  double(audio.size()) / media::kAnalysisRate, syn.fps_n(), syn.fps_d(), W, H, model_path.c_str());
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
