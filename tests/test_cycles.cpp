// NULL -> PLAYING -> NULL, a thousand times, for each element: the heap must
// not grow (issues 8 and 10). Each cycle streams a little audio to EOS, so
// start, negotiation, synthesis, EOS and stop all run every time.
//
// The measure is glibc's count of heap bytes in use (mallinfo2().uordblks),
// with glibc's per-thread caches (tcache) off, taken after a warm-up (GLib and GStreamer allocate type classes, quarks and
// caches once) and then every 100 cycles; the growth is the median over those
// stretches. A leak of one small allocation per cycle
// (a GstCaps, a std::string) is 50-200 bytes. GStreamer itself grows by some
// tens of bytes a cycle, so each element is compared with a control pipeline
// without our elements, and may add at most 32 bytes a cycle to it; a planted
// 64-byte leak proves the measure sees that much.
//
// Why tcache off: a chunk freed into a thread's tcache still counts as in use,
// and the caches of the streaming and main threads fill over hundreds of
// cycles (up to 7 chunks of each of 64 sizes a thread), which read as 10-45
// bytes a cycle of growth with no allocation left live: an mtrace of 270
// cycles of `speechface` found 176 bytes live at the end against 11 KB read
// from mallinfo2. With tcache off every figure here reads 0.0-0.2 bytes. So
// main() runs the test again under GLIBC_TUNABLES=glibc.malloc.tcache_count=0
// when it was started without it.
//
// CYCLES overrides the count (1000).
#include <gst/gst.h>
#include <malloc.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cerrno>
#include <cstring>
#include <string>
#include <vector>

#include "check.h"
#include "gst_bus.h"

static std::string g_model;

#if defined(__SANITIZE_ADDRESS__)
// Under ASan (-Dsanitize=true) malloc is ASan's, and mallinfo2 sees nothing.
// (Declared here: GCC installs no allocator_interface.h; libasan exports it.)
extern "C" size_t __sanitizer_get_current_allocated_bytes();
static long heap_in_use() { return long(__sanitizer_get_current_allocated_bytes()); }
#else
static long heap_in_use() { return long(mallinfo2().uordblks); }
#endif

static GstPadProbeReturn leak_64_bytes(GstPad *, GstPadProbeInfo *info, gpointer) {
  if (GST_EVENT_TYPE(GST_PAD_PROBE_INFO_EVENT(info)) == GST_EVENT_EOS) {
    void *leak = g_malloc(64);  // the planted leak: once a cycle, never freed
    static_cast<char *>(leak)[0] = 1;
  }
  return GST_PAD_PROBE_OK;
}

// Builds the pipeline once and runs `cycles` NULL -> PLAYING -> NULL cycles
// of it, each to EOS; returns the heap growth per cycle after the warm-up, in
// bytes. (A new pipeline per cycle would measure gst_parse_launch too, which
// keeps about 100 bytes a pipeline with none of our elements in it.)
static double cycle(const std::string &desc, int cycles, int *reached_eos, bool plant_leak = false) {
  const int warm = std::max(1, cycles / 10);
  const int step = std::max(1, (cycles - warm) / 9);
  std::vector<long> heap;  // at the warm-up's end, then every `step` cycles
  *reached_eos = 0;
  GError *err = nullptr;
  GstElement *p = gst_parse_launch(desc.c_str(), &err);
  if (!p) {
    std::printf("    cannot build '%s': %s\n", desc.c_str(), err ? err->message : "?");
    g_clear_error(&err);
    return 1e9;
  }
  if (plant_leak) {
    GstElement *sink = gst_bin_get_by_name(GST_BIN(p), "out");
    GstPad *pad = gst_element_get_static_pad(sink, "sink");
    gst_pad_add_probe(pad, GST_PAD_PROBE_TYPE_EVENT_DOWNSTREAM, leak_64_bytes, nullptr, nullptr);
    gst_object_unref(pad);
    gst_object_unref(sink);
  }
  for (int k = 0; k < cycles; ++k) {
    if (k >= warm && (k - warm) % step == 0) heap.push_back(heap_in_use());
    gst_element_set_state(p, GST_STATE_PLAYING);
    const std::string outcome = bus_outcome(p, 10 * GST_SECOND);
    *reached_eos += outcome == "eos";
    if (outcome != "eos" && *reached_eos == k) std::printf("    cycle %d: %s\n", k, outcome.c_str());
    gst_element_set_state(p, GST_STATE_NULL);
  }
  gst_object_unref(p);
  // The median of the growth per cycle over each stretch of `step` cycles: a
  // leak grows every stretch alike, while GLib's and GStreamer's caches grow
  // in one-off steps that would dominate a single end-to-end difference.
  std::vector<double> rates;
  for (size_t i = 1; i < heap.size(); ++i) rates.push_back(double(heap[i] - heap[i - 1]) / step);
  if (rates.empty()) return 0;
  std::sort(rates.begin(), rates.end());
  return rates.size() % 2 ? rates[rates.size() / 2] : 0.5 * (rates[rates.size() / 2 - 1] + rates[rates.size() / 2]);
}

static int cycles() { return std::getenv("CYCLES") ? std::atoi(std::getenv("CYCLES")) : 1000; }

static const char *kAudio = "audiotestsrc num-buffers=4 samplesperbuffer=1600 wave=pink-noise ! "
                            "audio/x-raw,format=F32LE,rate=16000,channels=1";

// Heap growth per cycle of the control, the same audio into fakesink with
// none of our elements: GStreamer's own (about 40-55 bytes a cycle here).
static double control_growth() {
  static const double g = [] {
    int eos = 0;
    const double growth = cycle(std::string(kAudio) + " ! fakesink name=out", cycles(), &eos);
    std::printf("    control (audiotestsrc ! fakesink): heap growth %.1f bytes a cycle\n", growth);
    return growth;
  }();
  return g;
}

// Our elements may add at most this much to the control's growth.
static const double kMaxExtraBytes = 32;

// The proof that the measure sees a leak: 64 bytes leaked once a cycle.
TEST(a_planted_leak_of_64_bytes_a_cycle_is_seen) {
  int eos = 0;
  const double growth = cycle(std::string(kAudio) + " ! fakesink name=out", cycles(), &eos, true);
  std::printf("    control with a planted 64-byte leak: %.1f bytes a cycle (control %.1f)\n", growth, control_growth());
  CHECK(growth - control_growth() > kMaxExtraBytes);
}

TEST(speechface_cycles_do_not_grow_the_heap) {
  const int n = cycles();
  int eos = 0;
  const double growth = cycle(std::string(kAudio) + " ! speechface model=" + g_model + " ! fakesink", n, &eos);
  std::printf("    speechface: %d cycles, %d reached EOS, heap growth %.1f bytes a cycle (control %.1f)\n", n, eos,
              growth, control_growth());
  CHECK(eos == n);
  CHECK(growth - control_growth() < kMaxExtraBytes);
}

// The pair's control: a live audio source and a clock-synced live video
// source, as the pair's pipeline has, with none of our elements.
static double live_control_growth() {
  static const double g = [] {
    int eos = 0;
    const double growth =
        cycle("audiotestsrc is-live=true num-buffers=1 samplesperbuffer=1600 ! fakesink sync=true "
              "videotestsrc is-live=true num-buffers=1 ! video/x-raw,width=320,height=320,framerate=25/1 ! "
              "fakesink sync=true",
              cycles(), &eos);
    std::printf("    live control (live audio and video sources, synced sinks): heap growth %.1f bytes a cycle\n",
                growth);
    return growth;
  }();
  return g;
}

TEST(pair_cycles_do_not_grow_the_heap) {
  const int n = cycles();
  int eos = 0;
  const std::string live = "audiotestsrc is-live=true num-buffers=1 samplesperbuffer=1600 wave=pink-noise ! "
                           "audio/x-raw,format=F32LE,rate=16000,channels=1";
  const double growth = cycle(live + " ! speechfacesink channel=cycles speechfacesrc channel=cycles "
                                     "is-live=false num-buffers=1 model=" + g_model + " ! fakesink",
                              n, &eos);
  std::printf("    speechfacesink + speechfacesrc: %d cycles, %d reached EOS, heap growth %.1f bytes a cycle "
              "(live control %.1f)\n", n, eos, growth, live_control_growth());
  CHECK(eos == n);
  CHECK(growth - live_control_growth() < kMaxExtraBytes);
}

// The re-sync element: a talking-head stream (here a test picture, no face:
// the frames pass through) and speech into speechfaceresync. Its control: the
// same two sources into two fakesinks.
static const char *kResyncVideo = "videotestsrc num-buffers=8 ! video/x-raw,format=RGB,width=96,height=64,framerate=25/1";
static const char *kResyncAudio = "audiotestsrc num-buffers=6 samplesperbuffer=1600 wave=pink-noise ! "
                                  "audio/x-raw,format=F32LE,channels=1,rate=16000";

TEST(resync_cycles_do_not_grow_the_heap) {
  const int n = cycles();
  int eos = 0;
  const double control = cycle(std::string(kResyncVideo) + " ! fakesink " + kResyncAudio + " ! fakesink", n, &eos);
  std::printf("    resync control (video and audio test sources, two fakesinks): heap growth %.1f bytes a cycle\n",
              control);
  const double growth = cycle(std::string(kResyncVideo) + " ! speechfaceresync name=r model=" + g_model +
                                  " ! fakesink " + kResyncAudio + " ! r.audio",
                              n, &eos);
  std::printf("    speechfaceresync: %d cycles, %d reached EOS, heap growth %.1f bytes a cycle (control %.1f)\n", n,
              eos, growth, control);
  CHECK(eos == n);
  CHECK(growth - control < kMaxExtraBytes);
}

static const char *kNoTcache = "glibc.malloc.tcache_count=0";

int main(int argc, char **argv) {
  // Run again with tcache off (see the top of this file), once: the variable
  // is set before the exec, so the second run goes on.
  const char *tun = std::getenv("GLIBC_TUNABLES");
  if (!tun || !std::strstr(tun, kNoTcache)) {
    const std::string v = tun && *tun ? std::string(tun) + ":" + kNoTcache : std::string(kNoTcache);
    setenv("GLIBC_TUNABLES", v.c_str(), 1);
    execv("/proc/self/exe", argv);
    std::printf("cannot run again with %s: %s\n", kNoTcache, std::strerror(errno));
    return 1;
  }
  gst_init(&argc, &argv);
  const char *m = std::getenv("SPEECHFACE_MODEL");
  if (!m) { std::printf("SPEECHFACE_MODEL must name the model to test with\n"); return 1; }
  g_model = m;
  // An element held in READY keeps the model loaded (the elements share one
  // copy per file), so the cycles measure the elements, not 1000 loads of a
  // 22 MB model; the loader has its own tests and fuzzer.
  GstElement *keeper = gst_element_factory_make("speechface", nullptr);
  if (!keeper) { std::printf("no speechface element\n"); return 1; }
  g_object_set(keeper, "model", m, nullptr);
  gst_element_set_state(keeper, GST_STATE_READY);
  // The re-sync element loads the face tracker's landmark model (1-2 s) when
  // it starts, shared while any element holds it: one held in PAUSED, with no
  // speech linked (it waits for it), keeps it loaded.
  GstElement *resync_keeper = gst_parse_launch(
      ("videotestsrc num-buffers=1 ! video/x-raw,format=RGB,width=96,height=64 ! speechfaceresync model=" + g_model +
       " ! fakesink").c_str(), nullptr);
  if (resync_keeper) gst_element_set_state(resync_keeper, GST_STATE_PAUSED);
  const int r = check::run_all();
  if (resync_keeper) {
    gst_element_set_state(resync_keeper, GST_STATE_NULL);
    gst_object_unref(resync_keeper);
  }
  gst_element_set_state(keeper, GST_STATE_NULL);
  gst_object_unref(keeper);
  return r;
}
