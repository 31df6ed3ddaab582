// speechface: lip re-sync into the speaker's own footage.
//
// Resyncer takes the frames of a video of the model's speaker and new speech,
// and gives back the same frames with only the mouth changed: each frame's
// face is tracked (FaceTracker: a full detection every few frames, a local
// search between), the mouth node is synthesised from the speech at that
// frame's time and drawn in at the tracked pose with intensity matching and a
// feathered seam (MouthCompositor). Frames without a face pass
// through untouched. No look-ahead beyond the synthesiser's own latency.
#pragma once

#include <memory>
#include <vector>

#include "speechface/detect/face_tracker.h"
#include "speechface/resync/compositor.h"
#include "speechface/synth/synthesizer.h"

namespace speechface {

struct ResyncResult {
  bool face = false;           // a face was tracked and the mouth re-synced
  FitStatus status = FitStatus::NoFace;
  float fit_error = 0;         // FrameInfo::fit_error
  float openness = 0;          // the re-synced mouth's openness
};

class Resyncer {
public:
  // The synthesiser runs at the video's frame rate; frame n of the speech
  // stream goes with video frame n. Throws Error (model, options, predictor).
  Resyncer(std::shared_ptr<const Model> model, const SynthOptions &synth, const TrackerOptions &tracker,
           int sample_rate, int fps_n, int fps_d);

  Synthesizer &synth() { return *syn_; }
  // Re-syncs the next frame in place: RGB, 3 channels (the tracker reads RGB).
  // Requires synth().frames_ready() > 0.
  ResyncResult process(const ImageView &frame, FrameInfo *info = nullptr);
  // Once 25 faces have been seen: true when the tracked face is not one the
  // model knows (the median over them of the residual of the tracked points
  // outside the mouth from the model's shape modes, over the eye distance, is
  // above kMisfit): the model is of another person, or of this one at a very
  // different pose.
  bool misfit() const;
  // The last frame's tracked landmarks (136 values, frame pixels), as found on
  // the input, before the mouth was changed.
  const std::vector<float> &tracked() const { return face_; }
  float median_fit_error() const;
  static constexpr float kMisfit = 0.02f;
  void reset();

private:
  float shape_misfit() const;
  std::unique_ptr<Synthesizer> syn_;
  std::unique_ptr<MouthCompositor> compositor_;
  FaceTracker tracker_;
  std::vector<float> face_;
  std::vector<float> errors_;   // fit errors of the first faces (bounded)
  FrameInfo info_;
};

}  // namespace speechface
