// speechface-bench-element: the element's end-to-end real-time factor against
// the library alone on the same speech (prints, asserts nothing about time).
//
//   speechface-bench-element --model M.sfm [--seconds S] [--repeats N]
//
// The whole process is pinned to one core (both runs share it with every
// thread they start). Element: filesrc ! wavparse ! audioconvert !
// audioresample ! speechface ! video/x-raw,format=RGB,width=W,height=H !
// fakesink sync=false. Library: the same WAV's samples pushed into a
// Synthesizer in 1024-sample pieces, every frame rendered as RGB. Speech: the
// virtual speaker's held-out sentences in four voices never heard in
// training, repeated to S seconds (default 60). Medians of N runs (default 5),
// alternating library and element so drifts in machine load hit both.
#include <gst/gst.h>
#include <sched.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "../tools/cli.h"
#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/synth/synthesizer.h"

using namespace speechface;
using Clock = std::chrono::steady_clock;

static double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

static double library_seconds(std::shared_ptr<const Model> m, const std::vector<float> &audio, int rate, int w,
                              int h, long *frames) {
  SynthOptions o;  // the element's defaults
  o.width = w;
  o.height = h;
  const auto t0 = Clock::now();
  Synthesizer s(m, o, rate);
  std::vector<uint8_t> img(size_t(s.width()) * s.height() * 3);
  ImageView v{img.data(), s.width(), s.height(), size_t(s.width()) * 3, 3, false};
  FrameInfo info;
  *frames = 0;
  for (size_t i = 0; i < audio.size(); i += 1024) {
    s.push(audio.data() + i, std::min<size_t>(1024, audio.size() - i));
    while (s.frames_ready() > 0) { s.render(v, &info); ++*frames; }
  }
  s.finish();
  while (s.frames_ready() > 0) { s.render(v, &info); ++*frames; }
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

static double element_seconds(const std::string &wav, const std::string &model, int w, int h, long *frames) {
  const std::string desc = "filesrc location=" + wav + " ! wavparse ! audioconvert ! audioresample ! speechface model=" +
                           model + " ! video/x-raw,format=RGB,width=" + std::to_string(w) + ",height=" +
                           std::to_string(h) + " ! fakesink name=sink sync=false";
  GError *e = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &e);
  if (e) throw Error(std::string("pipeline: ") + e->message);
  GstElement *sink = gst_bin_get_by_name(GST_BIN(p), "sink");
  GstBus *bus = gst_element_get_bus(p);
  const auto t0 = Clock::now();
  gst_element_set_state(p, GST_STATE_PLAYING);
  GstMessage *msg = gst_bus_timed_pop_filtered(bus, 600 * GST_SECOND,
                                               GstMessageType(GST_MESSAGE_EOS | GST_MESSAGE_ERROR));
  const double sec = std::chrono::duration<double>(Clock::now() - t0).count();
  const bool ok = msg && GST_MESSAGE_TYPE(msg) == GST_MESSAGE_EOS;
  if (msg) gst_message_unref(msg);
  GstStructure *stats = nullptr;
  g_object_get(sink, "stats", &stats, nullptr);
  guint64 rendered = 0;
  if (stats) {
    gst_structure_get_uint64(stats, "rendered", &rendered);
    gst_structure_free(stats);
  }
  *frames = long(rendered);
  gst_element_set_state(p, GST_STATE_NULL);
  gst_object_unref(bus);
  gst_object_unref(sink);
  gst_object_unref(p);
  if (!ok) throw Error("the element pipeline did not reach EOS");
  return sec;
}

int main(int argc, char **argv) {
  cli::Args args(argc, argv, {"--model", "--seconds", "--repeats"}, {},
                 "usage: speechface-bench-element --model M.sfm [--seconds S] [--repeats N]\n");
  try {
    const std::string model = args.require("--model");
    const double seconds = args.get_double("--seconds", 60.0, 1.0, 3600.0);
    const int reps = args.get_int("--repeats", 5, 1, 100);
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(0, &one);
    if (sched_setaffinity(0, sizeof one, &one) != 0) std::printf("warning: could not pin to one core\n");
    gst_init(&argc, &argv);
    if (!gst_element_factory_find("speechface")) throw Error("the speechface element is not on GST_PLUGIN_PATH");

    std::vector<float> audio;
    int rate = 0;
    for (size_t v = 1; audio.size() < size_t(seconds * 22050); v = v % (corpus::voices().size() - 1) + 1) {
      corpus::CorpusOptions co;
      co.voice = corpus::voices()[v].name;
      co.sentences = corpus::heldout_sentences();
      const corpus::Corpus c = corpus::make_corpus(co);
      rate = c.sample_rate;
      audio.insert(audio.end(), c.audio.begin(), c.audio.end());
    }
    audio.resize(size_t(seconds * rate));
    char tmpl[] = "/tmp/speechface-bench-XXXXXX";
    const int fd = mkstemp(tmpl);
    if (fd < 0) throw Error("cannot create a scratch file");
    close(fd);
    const std::string wav = std::string(tmpl) + ".wav";
    std::rename(tmpl, wav.c_str());
    corpus::write_wav(wav, audio, rate);

    auto m = load_model(model);
    // Model loading (speechface-bench reports it) is left out of both: an
    // element held in READY keeps the model in the plugin's shared cache, as
    // a second instance in an application would.
    GstElement *holder = gst_element_factory_make("speechface", nullptr);
    g_object_set(holder, "model", model.c_str(), nullptr);
    if (gst_element_set_state(holder, GST_STATE_READY) != GST_STATE_CHANGE_SUCCESS)
      throw Error("cannot load " + model + " in the element");
    std::printf("%.1f s of speech at %d Hz; one core; medians of %d runs\n", seconds, rate, reps);
    std::printf("%-10s %12s %10s %12s %10s %10s\n", "output", "library s", "x RT", "element s", "x RT", "overhead");
    for (auto [w, h] : std::vector<std::pair<int, int>>{{m->frame_width, m->frame_height}, {1280, 720}}) {
      std::vector<double> lib, el;
      long lf = 0, ef = 0;
      for (int r = 0; r < reps; ++r) {
        lib.push_back(library_seconds(m, audio, rate, w, h, &lf));
        el.push_back(element_seconds(wav, model, w, h, &ef));
      }
      if (lf != ef) std::printf("warning: library made %ld frames, element %ld\n", lf, ef);
      const double l = median(lib), e = median(el);
      std::printf("%4dx%-5d %12.2f %10.1f %12.2f %10.1f %9.1f%%\n", w, h, l, seconds / l, e, seconds / e,
                  100.0 * (e / l - 1.0));
    }
    std::remove(wav.c_str());
    gst_element_set_state(holder, GST_STATE_NULL);
    gst_object_unref(holder);
    gst_deinit();
  } catch (const std::exception &e) {
    std::fprintf(stderr, "speechface-bench-element: %s\n", e.what());
    return 1;
  }
  return 0;
}
