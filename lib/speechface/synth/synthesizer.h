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

namespace speechface {

// The sides of a synthesised frame, in pixels, everywhere: the tools' --size,
// the elements' caps (gst/, which spell the same numbers), SynthOptions.
inline constexpr int kMinFrameSide = 16, kMaxFrameSide = 8192;

// Names and descriptions of these options: speechface/options.h.
enum class Mapping { Paper, Conditional };      // d = R_s^T (s - s̄) (eq. 11) | E[d | s] under the cluster's Gaussian
enum class Selection { Hard, Soft };            // nearest cluster (eq. 8) | blend by p(cluster | s)
// Eyes: Speech = the paper (the root node's clusters drive the lids like the
// rest of the face, so speech can half-close them); Open = the lids at the
// model's mean aperture relative to the eye corners, the eye texture at the
// mean; Blink = Open plus natural blinks, seeded (docs/how-it-works.md).
enum class Eyes { Speech, Open, Blink };
const char *to_string(Eyes e);
// A child node's (the mouth's) texture: Pca = the paper's eq. (2); Frames =
// the speaker's own training frame nearest in appearance space, where the
// model has them (footage models), else Pca (synth/node_texture.h).
enum class MouthTexture { Pca, Frames };
// Shared motion's range (synth/motion.h): Speaker = the stage's mouth mapped
// through the quantiles onto the speaker's own range in training; Voice = the
// stage's departures from its closed (openness) and median (width) mouth,
// in eye-corner distances, added to the speaker's: the voice's own range.
enum class MotionRange { Speaker, Voice };

// The product's defaults, used by the tools and the elements alike; the
// paper's settings are Mapping::Paper, Selection::Hard, feather = false,
// rest_pose = false, energy_drive = 0, quiet_rest = 0, vad = 0, Eyes::Speech,
// MouthTexture::Pca (the tools' --paper).
struct SynthOptions {
  int smoothing = 0;              // local averaging window in frames (odd); 0 = the model's default; 1 = off
  Mapping mapping = Mapping::Conditional;
  Selection selection = Selection::Soft;
  double soft_temperature = 1.0;  // Selection::Soft: weights p(i | s)^(1/T) under each cluster's speech Gaussian
  // Selection::Soft: the share w of eq. (8)'s distance in each cluster's log
  // weight, (1 - w) log p(i | s) + w (-D_i / 2), D_i under the speech's shared
  // diagonal covariance. 0 = the posterior alone; 1 = a Gaussian kernel over
  // the paper's distance, which is Selection::Hard as T -> 0. The posterior
  // trusts each cluster's own covariance, learnt from the training voices;
  // the shared one carries better to voices unlike them (docs/quality.md).
  double distance_weight = 0.0;
  double clamp_sd = 3.0;          // clamp c to +- this many s.d. of its cluster (section 4.4); 0 = off
  bool feather = true;            // feathered mouth seam; false = the paper's direct substitution
  bool intensity_match = true;    // mean/variance matching of the mouth patch (section 5)
  bool mouth_node = true;         // false: render the root node only
  bool rest_pose = true;          // frames the silence gate marks silent show the model's rest pose
                                  // (lips together), where the model has one; false: the paper
                                  // (silence goes through the clusters like any speech)
  // Silence gate overrides (docs/how-it-works.md); negative = the model's own
  // setting. Lower gate_db / raise noise_margin_db when background noise opens
  // the mouth; the reverse when quiet speech is lost. gate_db = 0 turns the
  // gate off altogether (the paper).
  double gate_db = -1.0;
  double noise_margin_db = -1.0;
  // Over a noise floor, frames below the model's speech margin that come this
  // long (seconds) after the last frame above it are silence; 0 = off.
  double speech_hold_s = -1.0;
  // Frames in which the voice activity detector hears no voice are silence:
  // level 1-4 (very low to high likelihood of calling sound voice), 0 = off
  // (the paper), -1 = the model's setting (2 for the default model).
  int vad = -1;
  // The drive band's envelope added to the mouth's opening: each speech frame's
  // drive_low_hz-3000 Hz amplitude over its running peak (decaying 6 dB/s), times this,
  // in openness (inner-lip gap over eye-corner distance), along the direction
  // in c that opens the mouth (docs/how-it-works.md). 0 = off (the paper);
  // 0.04 chosen on the real-speech tuning part (docs/quality.md).
  double energy_drive = 0.04;
  // The drive band's low edge in Hz: energy_drive takes the amplitude of
  // [drive_low_hz, 3000 Hz]. 1000 (the default) leaves out the voicing and
  // nasal murmur below it, loud while the lips are shut (m, b), and keeps the
  // band open vowels fill; 300 is the earlier default, the whole voice band
  // (docs/quality.md, "The drive band and voices recorded from real people"). In [50, 3000).
  double drive_low_hz = 1000.0;
  // Quiet speech eased toward the rest pose: a speech frame keeps
  // min(1, a / quiet_rest) of its departure from the rest pose, where a is the
  // largest voice-band (300-3000 Hz) amplitude over its running peak
  // in the last kQuietRestHoldS seconds. Quiet stretches of continuous speech
  // (the sounds in its pauses that pass the silence gate) relax the mouth;
  // the dips between syllables, shorter than the hold, do not. 0 = off (the
  // paper); 0.25 chosen on the real-speech tuning part (docs/quality.md).
  double quiet_rest = 0.25;
  MouthTexture texture = MouthTexture::Frames;
  // texture=frames: how far the texture PCA may move the chosen frame's
  // texture toward the synthesised opening, as a share of the range of
  // openings (and widths) the frames span (synth/node_texture.h,
  // frames_pca_correction). 0 = the frame as filmed. 0.2 chosen on the
  // real-speech tuning part; at 0.3 and beyond, another voice's wide openings
  // turn the inside of the mouth black (docs/quality.md).
  double frame_correction = 0.2;
  // Motion from any voice (synth/motion.h), where the model has a shared
  // stage: the share w of the mouth's openness and width taken from the
  // speaker-independent stage, against the speaker's own mapping (1 - w).
  // 0 = the speaker's own only (the paper); -1 = by whose voice it is
  // (VoiceMatch): the speaker's own voice keeps the own mapping, another's
  // takes the stage's.
  double shared_motion = -1.0;
  MotionRange motion_range = MotionRange::Voice;
  Eyes eyes = Eyes::Blink;
  uint64_t blink_seed = 1;        // Eyes::Blink: the same seed gives the same blinks
  int width = 0, height = 0;      // output size; 0 = the model's frame size. Another aspect
                                  // ratio keeps the face's: the frame is scaled to fit and
                                  // centred, with black borders (as videoscale add-borders)
  int channels = 3;               // 3 = RGB/BGR, 4 = RGBx/BGRx/RGBA/BGRA
  bool bgr = false;
  // A frame whose parameters are bit for bit those of a frame already drawn
  // (the rest pose held through a pause) is copied from it: the same pixels,
  // without drawing. false draws every frame (for tests and benchmarks).
  bool reuse_frames = true;
  std::string to_string() const;
};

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
