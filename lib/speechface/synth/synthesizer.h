// speechface: streaming synthesis of the trained speaker's face from speech.
//
// Push audio samples in any amounts; pull finished frames. Frame n shows the
// face for the speech around t_n = n / fps and is ready once the audio up to
// t_n + latency is in. finish() at end of stream makes the remaining frames
// ready (one frame per started frame period of audio); reset() forgets the
// stream (after a seek or flush).
//
// Per frame (paper sections 4.4-4.5 and 5): MFCC -> s (eqs. (4)-(5)); per
// node: cluster by Mahalanobis distance (eq. (8)), d (eq. (11)), W_c c
// (eq. (9)), clamp to +-3 s.d.; local averaging over `smoothing` frames;
// x and g by eqs. (1)-(2); top-down recombination of the mouth into the face;
// composite onto the background plate.
//
// Thread safety: one Synthesizer per stream, used by one thread at a time;
// any number may share one Model. No heap allocation per frame once the first
// frame has been rendered (buffers are sized at construction).
#pragma once

#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include "speechface/model/model.h"
#include "speechface/model/speech.h"
#include "speechface/synth/estimator.h"
#include "speechface/synth/motion.h"
#include "speechface/synth/eyes.h"
#include "speechface/synth/node_texture.h"
#include "speechface/synth/renderer.h"
#include "speechface/synth/shaping.h"
#include "speechface/synth/synth_options.h"

namespace speechface {

struct FrameInfo {
  long index = 0;                 // frame number in the stream
  std::vector<float> landmarks;   // 2N, output pixels
  std::vector<int> cluster;       // chosen cluster per node (the nearest, also under soft selection)
  float openness = 0.0f;          // mean inner-lip gap / eye-corner distance
  float eye_openness = 0.0f;      // mean lid gap (37-41, 38-40, 43-47, 44-46) / eye-corner distance
  float blink = 0.0f;             // Eyes::Blink: how far the lids are closed, 0 open .. 1 shut
  float shared = 0.0f;            // the share of the mouth's motion from the shared stage (shared_motion's w;
                                  // by whose voice it is when that is -1); 0 without a stage
  float fit_error = 0.0f;         // re-sync (MouthCompositor): RMS distance of the tracked rigid points from the
                                  // model's after the fit, over the eye-corner distance
  bool rest = false;              // the mouth rests: rest_pose, and every frame of the smoothing window silent
};

class Synthesizer {
public:
  // Throws Error for an unusable option or audio rate.
  Synthesizer(std::shared_ptr<const Model> model, const SynthOptions &opt, int sample_rate, int fps_n = 0,
              int fps_d = 0);
  ~Synthesizer();

  const Model &model() const { return *model_; }
  const SynthOptions &options() const { return opt_; }
  int width() const { return w_; }
  int height() const { return h_; }
  int fps_n() const { return fps_n_; }
  int fps_d() const { return fps_d_; }

  // Algorithmic latency: how far past a frame's time the audio must reach
  // before the frame is ready.
  double latency_seconds() const;
  long long latency_samples() const;

  // Mono samples, full scale +-1. NaN/Inf become 0, values are clipped to
  // +-1. Returns how many samples needed sanitising.
  size_t push(const float *samples, size_t n);
  void finish();
  int frames_ready();
  long next_frame() const { return rendered_; }

  // Renders the next frame into dst (width() x height(), options' channel
  // layout). info may be null. Requires frames_ready() > 0.
  void render(const ImageView &dst, FrameInfo *info);
  // Parameters only (no pixels): fills info for the next frame and advances.
  void skip(FrameInfo *info);

  // The last frame shaped (by render() or skip()): the composite aligned
  // shape (2N, the model's aligned coordinates, before its pose) and each
  // node's smoothed appearance parameters c. For compositors that draw the
  // frame elsewhere (resync/compositor.h).
  const std::vector<float> &aligned_shape() const { return shape_; }
  const VecF &appearance(size_t node) const;
  // Whether node's texture comes from the speaker's frames, and the frames
  // chosen for the last frame shaped (meaningful only then).
  bool uses_frames(size_t node) const { return node < frames_on_.size() && frames_on_[node]; }
  const FrameChoice &frame_choice(size_t node) const;

  void reset();

  // Frames render() copied from an earlier one with the same parameters
  // (bit for bit: the rest pose held through a pause) instead of drawing them.
  long repeated_frames() const { return repeated_; }

  // Changes the smoothing window between frames (takes effect on the next frame).
  void set_smoothing(int frames);

private:
  struct NodeState;
  void pump();
  void shape_for(long n, FrameInfo *info);
  void frame_key(float *k) const;
  std::shared_ptr<const Model> model_;
  SynthOptions opt_;
  int rate_, fps_n_, fps_d_, w_, h_;
  std::unique_ptr<FrameFeatures> ff_;
  std::unique_ptr<SpeechPipeline> sp_;
  std::vector<NodeState> nodes_;
  std::unique_ptr<Shaping> shaping_;
  std::unique_ptr<EyeAnimator> eyes_;
  std::unique_ptr<Renderer> renderer_;
  std::vector<const VecF *> node_c_;  // each node's smoothed c, for the renderer
  std::vector<char> frames_on_;       // per node: texture=frames and the node has frames
  std::vector<std::unique_ptr<FrameChooser>> choosers_;  // per node with frames, else null
  std::vector<FrameChoice> choice_;   // per node: the last frame's
  std::vector<float> mfcc_, s_, a_;
  std::unique_ptr<MotionStage> stage_;  // shared_motion > 0 and the model has a stage, else null
  float target_[SharedMotion::kFeatures] = {};
  float shared_w_ = 0;  // the last frame's share of the stage
  long estimated_ = 0;  // frames whose raw c is known
  long rendered_ = 0;
  bool finished_ = false;
  int half_ = 1;        // smoothing half-width
  std::vector<float> shape_;    // composite aligned shape (2N)
  std::vector<float> img_shape_;
  float blink_ = 0;
  // The held frame: the pixels of the last frame whose parameters came twice
  // in a row, and those parameters (frame_key). key_ and last_key_ are scratch.
  std::vector<float> key_, last_key_, held_key_;
  std::vector<uint8_t> held_;
  bool held_valid_ = false, last_valid_ = false;
  long repeated_ = 0;
};

}  // namespace speechface
