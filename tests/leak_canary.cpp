// The planted leak that proves the valgrind suppressions hide nothing of ours:
// it runs the speechface element under GstHarness, then loses one output frame
// and one g_malloc block on purpose. memcheck_canary.sh runs it under valgrind
// with exactly the element-memcheck settings and fails unless both leaks are
// reported as definitely lost.
#include <gst/check/gstharness.h>
#include <gst/gst.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

// noinline so that the leak report names these functions.
__attribute__((noinline)) static void plant_leaked_frame(GstHarness *h) {
  GstBuffer *frame = gst_harness_pull(h);
  if (!frame) std::printf("no frame to leak\n");
  // deliberately never unreffed
}

__attribute__((noinline)) static void plant_leaked_block() {
  volatile char *p = static_cast<char *>(g_malloc(12345));
  p[0] = 1;
  // deliberately never freed
}

int main(int argc, char **argv) {
  gst_init(&argc, &argv);
  const char *model = std::getenv("SPEECHFACE_MODEL");
  GstHarness *h = gst_harness_new_parse(model ? (std::string("speechface model=") + model).c_str() : "speechface");
  gst_harness_set_sink_caps_str(h, "video/x-raw,format=RGB,width=64,height=64,framerate=25/1");
  gst_harness_set_src_caps_str(h, "audio/x-raw,format=F32LE,rate=16000,channels=1,layout=interleaved");
  const int n = 16000;
  GstBuffer *b = gst_buffer_new_allocate(nullptr, n * sizeof(float), nullptr);
  GstMapInfo mi;
  gst_buffer_map(b, &mi, GST_MAP_WRITE);
  float *f = reinterpret_cast<float *>(mi.data);
  for (int i = 0; i < n; ++i) f[i] = float(0.3 * std::sin(2 * M_PI * 180.0 * i / 16000));
  gst_buffer_unmap(b, &mi);
  GST_BUFFER_PTS(b) = 0;
  gst_harness_push(h, b);
  gst_harness_push_event(h, gst_event_new_eos());
  plant_leaked_frame(h);
  plant_leaked_block();
  gst_harness_teardown(h);
  gst_deinit();
  return 0;
}
