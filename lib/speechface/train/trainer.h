// speechface: learning a hierarchical speech-appearance model from footage.
//
// in:  one or more training sequences of one speaker's face: frames (read in
//      order through a callback, so footage never has to fit in memory),
//      landmarks per frame (image pixels; frames without a face are skipped)
//      and the speech of the sequence.
// out: a Model (paper sections 4.1-4.3) and a summary of what was learned.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "speechface/model/model.h"
#include "speechface/train/speech_offset.h"

namespace speechface {

// Reads frame `index` (called with increasing indices) into rgb (width*height*3,
// RGB8). Returns false when the frame cannot be read.
using FrameReader = std::function<bool(int index, std::vector<uint8_t> &rgb)>;

struct TrainingSequence {
  std::string name;
  int width = 0, height = 0;
  std::vector<Eigen::VectorXd> shapes;  // per frame, 2N image pixels; size 0 = no face in that frame
  FrameReader read_frame;
  std::vector<float> audio;             // mono, full scale +-1
  int sample_rate = 0;
};

struct TrainOptions {
  FeatureOptions features;
  int fps_n = 25, fps_d = 1;
  std::string scheme = "ibug68";
  int clusters = 60;                 // k (section 4.2); reduced when frames are few
  bool clusters_given = false;       // k was the user's choice, not the default (the summary's wording)
  int min_frames_per_cluster = 8;    // k <= frames / this
  double shape_keep = 0.98;          // variance kept by each PCA
  double texture_keep = 0.98;
  double appearance_keep = 0.98;
  double speech_keep = 0.95;
  double cluster_keep = 0.98;
  int max_texture_modes = 80;
  // Texture frame resolution relative to the landmark scheme's (1 = an
  // eye-corner distance of 100 px for the face, 120 for the mouth). Smaller
  // models synthesise faster and show less detail.
  double texture_scale = 1.0;
  int max_pca_frames = 1200;         // texture PCA basis from at most this many frames (0 = all)
  // When every frame's shape-free texture would take more than this (long
  // footage: about 2 min of it at the default texture scale), they are not
  // all kept: a first pass over the footage fits the texture PCA on the
  // max_pca_frames frames, a second projects every frame onto it. Memory
  // then stays bounded whatever the footage's length.
  double keep_textures_mb = 1024;
  int max_speech_modes = 24;
  // Keep up to this many of the footage's frames of each child node (the
  // mouth), as sampled, for texture=frames (synth/node_texture.h): evenly
  // spaced when there are more. 0 = none: the paper's PCA texture only. The
  // model grows by 3 bytes a texture sample a frame.
  int mouth_frames = 0;
 // Motion from any voice (synth/motion.h): the speaker-independent stage
  // (motion_stage() of the default model) whose output over the training
  // speech is mapped onto this speaker's tracked mouth. Null: none (the
  // paper's coupling of one voice with one face only).
  std::shared_ptr<const Model> motion_stage;
  // Where the speech sits against the picture (train/speech_offset.h). Auto:
  // each sequence's offset is measured, and a clear one is taken out of its
  // speech before training. Otherwise speech_offset_s (seconds; positive:
  // the speech is late against the picture) is taken out of every
  // sequence's speech, and 0 trains on the speech as recorded.
  bool speech_offset_auto = true;
  double speech_offset_s = 0;
  // How far the speech follows its mouth in step (SpeechOffset::kNaturalLagS,
  // a real mouth's; the virtual speaker's moves with its sound: 0).
  double speech_natural_lag_s = SpeechOffset::kNaturalLagS;
  Photometric photometric = Photometric::MeanVariance;
  int smoothing = 3;                 // default synthesis window stored in the model
  uint64_t seed = 1;
  std::function<void(const std::string &stage, double fraction)> progress;
};

struct NodeSummary {
  std::string name;
  int shape_modes = 0, texture_modes = 0, appearance_modes = 0;
  double shape_kept = 0, texture_kept = 0, appearance_kept = 0;
  int texture_samples = 0;
  std::vector<int> cluster_sizes;
  double shape_fit_px = 0;      // RMS landmark error of the appearance model's reconstruction (image pixels)
  double texture_fit = 0;       // RMS texture error of the reconstruction (0-255 units)
};

struct TrainSummary {
  int frames_total = 0, frames_used = 0, frames_no_face = 0, frames_unreadable = 0;
  int frames_missing = 0;  // set by the caller: timeline slots with no source frame (variable frame rate)
  int speech_modes = 0;
  double speech_kept = 0;
  std::vector<NodeSummary> nodes;
  std::vector<std::string> warnings;
  std::string rest_pose;  // how the rest pose (lips together) was found
  std::string shared_motion;  // how the shared stage's mouth maps onto this speaker's; empty: none
  // Per sequence: where its speech sat against its picture, and what was done.
  std::vector<std::string> speech_offset;
  std::vector<double> speech_shift_s;  // per sequence: the offset taken out (seconds; positive: the speech was late)
  double seconds = 0;
  std::string to_string() const;
};

// What a training report shows (docs/training.md): filled when train_model
// is given one.
struct NodeReport {
  std::string name;
  std::vector<double> shape_lambda, texture_lambda, appearance_lambda;  // the kept modes' variances
  double shape_total = 0, texture_total = 0, appearance_total = 0;      // all modes' variance
  Eigen::MatrixXd c2;        // per used frame: its first two appearance parameters (eq. (3))
  std::vector<int> labels;   // per used frame: its cluster (section 4.2)
};
struct ReportFrame {
  int seq = 0, frame = 0;
  std::vector<uint8_t> original;        // RGB8, the footage's frame size
  std::vector<uint8_t> reconstruction;  // the same frame with the root node's appearance-model
                                        // reconstruction (eqs. (1)-(3)) warped onto it
  Eigen::VectorXd landmarks;            // the frame's landmarks (pixels)
};
struct TrainReport {
  int width = 0, height = 0;
  std::vector<NodeReport> nodes;
  std::vector<ReportFrame> frames;  // a few training frames, evenly spaced
  int plate_seq = 0, plate_frame = 0;
};

// Throws Error when the data cannot make a model (too few frames, sizes that
// differ, landmark count mismatch, no audio).
Model train_model(const std::vector<TrainingSequence> &seqs, const TrainOptions &opt, TrainSummary *summary,
                  TrainReport *report = nullptr);

// The number of frames below which training refuses to run.
constexpr int kMinTrainingFrames = 20;
// Lips "together" for the rest pose: inner-lip openness (gap / eye-corner
// distance) below this; the closed mouth of docs/quality.md.
constexpr double kRestOpenness = 0.03;

}  // namespace speechface
