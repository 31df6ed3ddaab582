// The elements' audio timeline (gst/synth_core.h, AudioTimeline): where
// audio stamped at a time goes, against the audio received so far.
#include "../gst/synth_core.h"
#include "check.h"

using speechface::AudioTimeline;
using Kind = AudioTimeline::Kind;

TEST(audio_is_placed_by_its_time) {
  AudioTimeline a;
  CHECK(!a.started());
  a.start(10 * GST_SECOND, 16000);
  CHECK(a.started() && a.samples() == 0 && a.end() == 10 * GST_SECOND);
  a.advance(16000);  // one second
  CHECK(a.end() == 11 * GST_SECOND);
  const GstClockTime e = a.end();
  // Within the tolerance either way: it follows.
  CHECK(a.place(e).kind == Kind::Follows);
  CHECK(a.place(e + AudioTimeline::kTolerance).kind == Kind::Follows);
  CHECK(a.place(e - AudioTimeline::kTolerance).kind == Kind::Follows);
  // Beyond it: a hole of exactly that much silence.
  const AudioTimeline::Place hole = a.place(e + 500 * GST_MSECOND);
  CHECK(hole.kind == Kind::Hole && hole.samples == 8000);
  // A GAP's end is exact: placed with no tolerance, 5 ms is a hole.
  const AudioTimeline::Place gap = a.place(e + 5 * GST_MSECOND, 0);
  CHECK(gap.kind == Kind::Hole && gap.samples == 80);
  // Further on than kMaxFill: a jump, not a pause.
  CHECK(a.place(e + AudioTimeline::kMaxFill).kind == Kind::Hole);
  CHECK(a.place(e + AudioTimeline::kMaxFill + GST_MSECOND).kind == Kind::Jump);
  CHECK(a.place(e + 3600 * GST_SECOND).kind == Kind::Jump);
  // Before the end: the samples already covered, to drop (also from before the base).
  const AudioTimeline::Place over = a.place(e - 250 * GST_MSECOND);
  CHECK(over.kind == Kind::Overlap && over.samples == 4000);
  const AudioTimeline::Place early = a.place(9 * GST_SECOND);
  CHECK(early.kind == Kind::Overlap && early.samples == 32000);
  a.clear();
  CHECK(!a.started() && a.samples() == 0);
}

TEST(an_hour_of_samples_ends_on_the_nanosecond) {
  AudioTimeline a;
  a.start(0, 44100);
  for (int i = 0; i < 3600 * 10; ++i) a.advance(4410);  // 0.1 s at a time
  CHECK(a.end() == 3600 * GST_SECOND);
  CHECK(a.place(3600 * GST_SECOND).kind == Kind::Follows);
}

TEST(the_video_jump_limit_is_the_fill_limit_in_frames) {
  CHECK(AudioTimeline::max_fill_frames(25, 1) == 250);
  CHECK(AudioTimeline::max_fill_frames(30000, 1001) == 299);
  CHECK(AudioTimeline::max_fill_frames(120, 1) == 1200);
}

int main() { return check::run_all(); }
