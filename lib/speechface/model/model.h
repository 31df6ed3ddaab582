// speechface: the hierarchical non-linear speech-appearance model.
//
// What it represents: for one speaker, a hierarchy of facial areas (node 0 =
// the whole face, node 1 = the mouth), each with
//   - an appearance model: shape PCA, shape-free texture PCA, combined PCA
//     (paper eqs. (1)-(3));
//   - clusters of its appearance parameters (a Gaussian mixture initialised
//     by k-means, section 4.2), each with a joint PCA of [W_c c; s]
//     (eqs. (6)-(7));
// plus one speech model shared by the nodes (MFCC features -> s, eqs. (4)-(5)),
// the background plate and mean pose used to composite the face.
//
// Thread safety: a Model is immutable once built or loaded; share it as
// std::shared_ptr<const Model> between any number of Synthesizers on any
// threads.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "speechface/audio/mfcc.h"
#include "speechface/options.h"
#include "speechface/geometry/landmarks.h"
#include "speechface/geometry/procrustes.h"
#include "speechface/geometry/warp.h"
#include "speechface/simd/simd.h"

namespace speechface {

using MatF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic>;
using VecF = Eigen::Matrix<float, Eigen::Dynamic, 1>;

enum class FeatureNorm : uint32_t {
  None = 0,     // the paper: raw MFCCs
  Cmvn = 1,     // running cepstral mean/variance normalisation (speaker independence)
  SpeechCmvn = 2,  // the same, starting from the training speech's statistics and updated on
                   // speech frames only, so pauses neither move it nor look like speech
};
const OptionTable &feature_norm_names();  // the names users type (--norm, recipes)
const char *to_string(FeatureNorm n);

struct FeatureOptions {
  MfccOptions mfcc;
  FeatureNorm norm = FeatureNorm::None;  // the paper; Cmvn is the option (docs/quality.md compares them)
  double cmvn_time_constant_s = 2.0;     // running statistics' time constant
  int context = 0;                       // frames stacked on each side: a = [f(n-k) .. f(n+k)]; 0 = the paper
  // Level and silence (departures from the paper, which had one microphone and
  // silent pauses): the log energy c0 is measured against a running speech
  // peak (which decays by level_decay_db_s), shifted so that peak sits at the
  // training's level, and frames more than gate_db below the peak become the
  // features of digital silence. gate_db = 0 and level_norm = false: the paper.
  bool level_norm = true;
  double gate_db = 35.0;
  double level_decay_db_s = 6.0;
  // ... and frames within noise_margin_db of the noise floor (the quietest
  // frame of the last noise_window_s, tracked on c0 averaged over 0.2 s;
  // speech.cpp) too, when that floor is above digital silence.
  double noise_margin_db = 4.0;
  double noise_window_s = 2.0;
  // ... and, over such a floor, frames below speech_margin_db above it that
  // come more than speech_hold_s after the last frame above it: breaths, room
  // noise and reverberation in a pause, which the narrow noise margin lets
  // through, but not the quiet consonants next to a vowel. Off (0) by
  // default: in continuous speech the floor window holds quiet speech, not
  // noise, and the hold gates speech. Models written before it have none.
  double speech_margin_db = 15.0;
  double speech_hold_s = 0.0;
  // ... and frames in which WebRTC's voice activity detector hears no voice
  // (audio/vad.h; level 1-4, its likelihood very low to high; 0 = off, the
  // paper). Level 2 keeps the quiet consonants and calls breaths, clicks
  // and rustle in pauses silence. Models written before it have 0.
  int vad = 2;
  // The detector's level where it can gate anything: vad, or 0 (none) when
  // the gate is off.
  int gating_vad() const { return gate_db > 0 ? vad : 0; }
  std::string to_string() const;
};

enum class Photometric : uint32_t {
  None = 0,           // raw RGB
  MeanVariance = 1,   // each texture's channels scaled to zero mean, unit variance (Cootes et al.)
};
const OptionTable &photometric_names();  // the names users type (--photometric, recipes)

struct PcaF {
  VecF mean;
  MatF P;       // d x k
  VecF lambda;  // k
  double total_variance = 0.0;
};

struct Cluster {
  uint32_t size = 0;   // training frames
  VecF mean;           // M̄_i = [c̄_i; s̄_i], n_c + n_s  (c̄_i in W_c-scaled units)
  MatF R;              // eigenvectors of the cluster's joint PCA, (n_c + n_s) x m, eq. (7)
  VecF lambda;         // their variances
  VecF c_sd;           // s.d. of the cluster's appearance parameters c (unscaled), for the +-3 s.d. clamp
};

struct NodeModel {
  std::string name;
  int parent = -1;
  std::vector<int> points;      // landmark indices
  TextureFrame frame;           // shape-free texture frame (mean shape, triangles)
  double px_per_unit = 1.0;     // texture frame pixels per aligned-shape unit
  Photometric photometric = Photometric::MeanVariance;
  float tex_mean[3] = {0, 0, 0};  // average per-channel mean of the training textures
  float tex_sd[3] = {1, 1, 1};    // average per-channel s.d.
  PcaF shape;                   // x = x̄ + P_s b_s (aligned coordinates)
  PcaF texture;                 // g = ḡ + P_g b_g
  double ws = 1.0;              // W_s = ws I: sqrt(total texture variance / total shape variance)
  PcaF combined;                // b = [W_s b_s; b_g] = Q c, eq. (3): P = Q, lambda = var(c)
  double wc = 1.0;              // W_c = wc I: sqrt(total speech variance / total appearance variance)
  std::vector<Cluster> clusters;
  // The rest pose: appearance parameters c (eq. (3)) of the face at rest with
  // the lips together, shown for frames the silence gate marks silent. Empty:
  // none (models from before it; silence then goes through the clusters).
  VecF rest_c;
  // The speaker's own training frames of this node (child nodes of footage
  // models; texture=frames): each frame's shape-free texture as sampled, in
  // a texture frame of its own at the footage's resolution (the PCA's is
  // coarser), and where the frame is in appearance space. Empty: none (the
  // paper's PCA texture only; models from before them).
  struct Frames {
    int count = 0;
    TextureFrame frame;          // the node's mean shape at about the footage's own pixel size
    std::vector<float> c;        // count x n_c: each frame's appearance parameters, eq. (3)
    std::vector<float> stats;    // count x 6: its texture's per-channel mean (3), then s.d. (3)
    std::vector<int32_t> seq, index;  // its sequence and frame number in the footage (continuity)
    std::vector<uint8_t> tex;    // count x 3 * frame.samples(): RGB per sample, 0-255
  } frames;

  int n_shape() const { return int(shape.P.cols()); }
  int n_tex() const { return int(texture.P.cols()); }
  int n_c() const { return int(combined.P.cols()); }
};

struct SpeechModel {
  FeatureOptions features;
  VecF feat_mean, feat_sd;  // per-coefficient statistics of the training MFCCs (CMVN's starting point)
  float speech_level = 0;   // training speech peak level: 95th percentile of c0 (log mean-square energy)
  PcaF pca;                 // a = ā + P_a s, eq. (4); lambda = diag(Σ) for eq. (8)
  int frame_dim() const { return features.mfcc.n_ceps; }
  int input_dim() const { return frame_dim() * (2 * features.context + 1); }
  int n_s() const { return int(pca.P.cols()); }
};

struct Plate {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;  // width * height * 3
};

struct Model;

// Motion from any voice (synth/motion.h): a speaker-independent stage, the
// default model's speech -> mouth-shape mapping learned from many voices
// (without its textures), and how its mouth's features map onto this
// speaker's: per feature (openness, width), kQuantiles quantiles of the
// stage's output over this speaker's training speech and of the speaker's own
// tracked mouth over the same frames. Empty (no stage): the paper's coupling
// of one voice with one face only (models from before it; virtual-speaker models).
struct SharedMotion {
  static constexpr int kFeatures = 2;    // openness, width (over the eye-corner distance)
  static constexpr int kQuantiles = 65;  // 0, 1/64, ..., 1
  static constexpr int kVoiceWindow = 75;  // frames of voice VoiceMatch averages: 3 s at 25 fps
  std::shared_ptr<const Model> stage;
  std::vector<float> q_stage, q_own;     // kFeatures x kQuantiles each, ascending per feature
  // Whose voice it is (VoiceMatch): the speaker's voiced MFCC frames' mean and
  // s.d. per coefficient, and the 95th percentile of VoiceMatch's distance
  // over the training speech itself after n = 1 .. VoiceMatch::kWindow frames
  // of voice (the last: n >= kWindow).
  VecF voice_mean, voice_sd;
  VecF voice_ref;
  // The training voice's pitch (audio/pitch.h): the geometric mean F0 in Hz
  // of its voiced frames with a clear period, and how many there were. 0:
  // not known (models trained before 2026-12-25, or too few such frames);
  // then the spectrum alone tells whose voice it is.
  double voice_pitch_hz = 0;
  uint64_t voice_pitch_frames = 0;
  bool empty() const { return !stage; }
};

struct Model {
  uint32_t format_version = 1;
  std::map<std::string, std::string> meta;  // scheme, fps, summary, ...
  std::string scheme_name = "ibug68";
  int frame_width = 0, frame_height = 0;   // training frame size
  int fps_n = 25, fps_d = 1;               // training frame rate
  SpeechModel speech;
  std::vector<NodeModel> nodes;            // nodes[0] = root
  Similarity pose;                         // root aligned coordinates -> training image pixels
  Plate plate;
  SharedMotion shared;                     // motion from any voice; empty: none
  // Synthesis defaults recorded at training (the synthesiser may override).
  int smoothing = 3;                       // local averaging window, frames (section 4.5)

  // Derived, float, computed by prepare() (after training or loading):
  struct Derived {
    MatF Ax;   // P_s W_s^-1 Q_s: c -> shape offset, eq. (1)
    MatF Ag;   // P_g Q_g:        c -> texture offset, eq. (2)
    simd::BasisF16 Ag16;  // Ag in float16 for the AVX2 kernel; empty on CPUs without it
    // Per cluster, the mapping from speech to c (section 4.4), made once per
    // model and shared by every stream.
    struct ClusterMap {
      VecF o;      // c̄_i / W_c: the cluster's mean c
      VecF sbar;   // s̄_i: its mean speech
      MatF K;      // paper mapping, eqs. (11) then (9): c = o + K (s - s̄); zero for a one-frame cluster
      MatF D;      // conditional mapping: d = D (s - s̄) (E[d | s]); empty for a one-frame cluster
      MatF Rc;     // ... then c = o + Rc d, Rc = R_c / W_c
      VecF d_sd;   // s.d. of each d, sqrt(λ), for clamping d
      MatF Sinv;   // soft selection: log p(i | s) = logw - (s - s̄)^T Sinv (s - s̄) / 2 + const
      float logw = 0;
    };
    std::vector<ClusterMap> maps;
    // The direction in c that opens the mouth: + 1 of openness (inner-lip gap
    // over eye-corner distance) per unit, the most probable such change under
    // c's variances (Λ g / gᵀΛg, g = d openness / d c). Empty for a node
    // without the inner lips. Used by SynthOptions::energy_drive.
    VecF open_dir;
    // The mouth's features f = (openness, width) of the node's shape as
    // linear functions of c, f = f0 + G c (eq. (1); gaps over the root's mean
    // eye-corner distance), and the most probable change in c that moves them
    // by Δf: c += Dm Δf, Dm = Λ Gᵀ (G Λ Gᵀ)⁻¹ (synth/motion.h). Empty for a
    // node without the inner lips and mouth corners.
    VecF motion_f0;
    MatF motion_G, motion_D;
    // texture=frames: where each sample of the training frames' texture frame
    // lies in the PCA's (node.frame): four PCA samples and their bilinear
    // weights (0 for a neighbour outside the mesh, the rest renormalised).
    // Empty for a node without frames.
    std::vector<int32_t> frames_pca_idx;
    std::vector<float> frames_pca_w;
    // The range of G c (the mouth's features less f0) over the frames.
    Eigen::Matrix<float, SharedMotion::kFeatures, 1> frames_f_lo, frames_f_hi;
    // The mouth's width, corner to corner, in the frames' texture frame's
    // pixels (frame-shading's scale); the frame's width when the node lacks
    // the corners; 0 without frames.
    float frames_mouth_px = 0;
  };
  std::vector<Derived> derived;
  // Throws Error naming the first inconsistency (dimension mismatch, bad
  // index, empty node); builds derived data and the texture frames' tables.
  void prepare();
  const LandmarkScheme &scheme() const { return scheme_by_name(scheme_name); }
  double fps() const { return double(fps_n) / fps_d; }
};

// Model file (*.sfm): see docs/model-format.md. Throws Error naming the file
// and the problem; never allocates more than the file's own size implies.
std::shared_ptr<const Model> load_model(const std::string &path);
std::shared_ptr<const Model> load_model_from_memory(const std::vector<uint8_t> &bytes, const std::string &name);
std::vector<uint8_t> serialize_model(const Model &m);
// An older format version (1: the texture bases as f32, as every model
// before 2026-12-25 was written), for tests of the reader; or the current.
std::vector<uint8_t> serialize_model(const Model &m, uint32_t version);
// IEEE half precision, rounded to nearest, ties to even (the file's texture
// bases): and back. round_to_half rounds a matrix in place, as the file
// keeps it, so that a trained model is the one its file loads.
uint16_t float_to_half(float f);
float half_to_float(uint16_t h);
void round_to_half(MatF &m);
void save_model(const Model &m, const std::string &path);  // writes to a temporary then renames
// The default model: $SPEECHFACE_MODEL, else the build tree's (when this
// library was built in a tree that made one), else the installed
// $datadir/speechface/default.sfm. Used by the tools and the element alike.
std::string default_model_path();

uint32_t crc32(const uint8_t *data, size_t n, uint32_t crc = 0);

}  // namespace speechface
