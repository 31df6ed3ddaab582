// speechface-info: what a model holds and the settings it was trained with,
// the "model's setting" that the tools' and elements' defaults refer to.
#include <cstdio>
#include <string>

#include <sys/stat.h>

#include "cli.h"
#include "speechface/error.h"
#include "speechface/model/model.h"
#include "speechface/options.h"
#include "synth_args.h"

static const char *kUsage =
    "usage: speechface-info [M.sfm] [--summary]\n"
    "\n"
    "Prints what a model holds: its frame size and rate, the speech features and\n"
    "silence settings it was trained with (what 'the model's setting' means in the\n"
    "tools' and elements' options), each node's modes and clusters, and whether it\n"
    "has the speaker's own mouth frames and the shared motion stage.\n"
    "\n"
    "  M.sfm       the model (default: the installed default model)\n"
    "  --summary   also the training summary kept in the model\n";

namespace {

using namespace speechface;

std::string mb(double bytes) {
  char b[32];
  std::snprintf(b, sizeof b, "%.1f MB", bytes / 1e6);
  return b;
}

}  // namespace

int main(int argc, char **argv) {
  std::string path;
  std::vector<char *> rest = {argv[0]};
  for (int i = 1; i < argc; ++i) {
    if (argv[i][0] != '-' && path.empty()) path = argv[i];
    else rest.push_back(argv[i]);
  }
  cli::Args args(int(rest.size()), rest.data(), {}, {"--summary"}, kUsage, true);
  if (path.empty()) path = default_model_path();
  try {
    const auto m = load_model(path);
    struct stat st;
    const double bytes = ::stat(path.c_str(), &st) == 0 ? double(st.st_size) : 0.0;
    const FeatureOptions &f = m->speech.features;
    std::printf("model        %s (%s)\n", path.c_str(), mb(bytes).c_str());
    for (const char *k : {"generator", "recipe"})
      if (m->meta.count(k)) std::printf("%-12s %s\n", k, m->meta.at(k).c_str());
    std::printf("landmarks    %s, %d points\n", m->scheme_name.c_str(), m->scheme().n_points);
    std::printf("frame        %dx%d at %d/%d fps (the default --size and --fps)\n", m->frame_width, m->frame_height,
                m->fps_n, m->fps_d);
    if (m->meta.count("frames")) std::printf("trained on   %s frames\n", m->meta.at("frames").c_str());
    std::printf("smoothing    %d frames (--smoothing 0 / smoothing=0 means this)\n", m->smoothing);
    std::printf("speech       %d MFCCs from %d mel filters, %.0f ms windows, %.0f-%.0f Hz at %d Hz; %s normalisation; "
                "context %d; %d speech modes\n",
                f.mfcc.n_ceps, f.mfcc.n_mels, f.mfcc.window_s * 1000, f.mfcc.fmin_hz, f.mfcc.fmax_hz,
                f.mfcc.analysis_rate, to_string(f.norm), f.context, int(m->speech.pca.lambda.size()));
    std::printf("silence      gate %g dB below the speech peak (--gate-db), noise margin %g dB (--noise-margin-db),\n"
                "             speech hold %g s (--speech-hold-s), voice activity gate %d (--vad; 0 = off)%s\n",
                f.gate_db, f.noise_margin_db, f.speech_hold_s, f.vad, f.level_norm ? ", level normalised" : "");
    if (m->meta.count("speech_offset"))
      std::printf("speech sync  %s s taken out of the training speech, a value a video (positive: it was late\n"
                  "             against the picture; speechface-train --speech-offset)\n",
                  m->meta.at("speech_offset").c_str());
    for (size_t i = 0; i < m->nodes.size(); ++i) {
      const NodeModel &n = m->nodes[i];
      std::printf("node %-7s %s%zu points; modes: shape %zu, texture %zu, combined %zu; %zu clusters; %s; %s\n",
                  n.name.c_str(), n.parent < 0 ? "root, " : ("in " + m->nodes[size_t(n.parent)].name + ", ").c_str(),
                  n.points.size(), size_t(n.shape.lambda.size()), size_t(n.texture.lambda.size()),
                  size_t(n.combined.lambda.size()), n.clusters.size(),
                  n.rest_c.size() ? "a rest pose" : "no rest pose",
                  n.frames.count ? (std::to_string(n.frames.count) + " of the speaker's own frames (texture=frames)").c_str()
                                 : "texture PCA only");
    }
    if (m->shared.stage) {
      std::printf("shared motion yes: the speaker-independent mouth stage (shared-motion, motion-range apply)\n");
      if (m->shared.voice_pitch_hz > 0)
        std::printf("voice        told by its spectrum and its pitch, %.0f Hz (%llu frames of training voice)\n",
                    m->shared.voice_pitch_hz, (unsigned long long)m->shared.voice_pitch_frames);
      else
        std::printf("voice        told by its spectrum (the model knows no pitch of its speaker's)\n");
    } else
      std::printf("shared motion none: the model follows its own speaker's voice (shared-motion has no effect)\n");
    if (args.flag("--summary")) {
      if (m->meta.count("summary")) std::printf("\ntraining summary:\n%s", m->meta.at("summary").c_str());
      else std::printf("\n(no training summary in this model)\n");
    }
  } catch (const std::exception &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
  return 0;
}
