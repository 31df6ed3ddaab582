// speechface: the virtual speaker, a deterministic generator of training and
// test data with exact ground truth.
//
// Speech comes from espeak-ng (through its library, with phoneme events and
// their sample positions), from flite's voices or from festival's US English
// voices, made from recordings of real people (with their segment times; their
// CMU phones renamed to espeak-ng's); the face is a procedural, shaded human face whose
// mouth (jaw opening, lip width and rounding, protrusion, upper and lower lip,
// teeth, tongue and mouth interior) follows viseme targets per phoneme with
// coarticulation (dominance blending in the manner of Cohen and Massaro),
// plus blinks and slight head motion. The 68 iBUG landmarks of every frame are
// the very points the renderer draws with, so they are exact.
//
// Determinism: the same options give the same audio, landmarks and pixels.
// espeak-ng is not re-entrant: make_corpus runs it (and flite) in a child process, fresh for every corpus;
// festival runs as the festival program, once a corpus, into a private temporary directory.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace speechface {
namespace corpus {

struct Phone {
  std::string name;      // espeak-ng phoneme mnemonic ("p", "u:", "_:" ...)
  double start = 0, end = 0;
  bool pause = false;    // silence
};

// Articulatory state of the virtual face at one instant.
struct FaceState {
  double jaw = 0;       // jaw opening, 0 closed .. 1 wide
  double spread = 0;    // lip width: -1 rounded and protruded .. +1 spread
  double upper = 0;     // upper lip raise, 0 .. 1
  double tuck = 0;      // lower lip tucked under the upper teeth (f, v), 0 .. 1
  double closure = 0;   // lip closure (p, b, m), 0 .. 1
  double teeth = 0;     // teeth showing, 0 .. 1
  double tongue = 0;    // tongue tip showing (th, l), 0 .. 1
  double blink = 0;     // 0 open .. 1 closed
  double rot = 0, tx = 0, ty = 0, scale = 1;  // head pose (radians, pixels, factor)
};

// The virtual speaker's camera frame, in pixels: below 64 its face has too
// few pixels to train a model on, and 4096 keeps a corpus's frames in memory
// (the synthesised frames of a model go from 16 to 8192: kMinFrameSide).
inline constexpr int kMinCorpusSide = 64, kMaxCorpusSide = 4096;

struct CorpusOptions {
  // espeak-ng voice name ("en-us", "en-us+f3", ...), flite voice (flite:slt,
  // flite:rms, flite:awb, flite:kal16) or festival voice (festival:ked_diphone,
  // any installed US English one); "VOICE*F" plays it F times as fast
  // (0.7-1.4: speed perturbation, pitch, formants and tempo together).
  std::string voice = "en-us";
  std::vector<std::string> sentences;
  int width = 320, height = 320;
  int fps_n = 25, fps_d = 1;
  double lead_s = 0.5, tail_s = 0.6; // silence before the first and after the last sentence
  uint64_t seed = 7;                 // pauses between sentences, blinks, head motion
  double eye_px = 88.0;              // eye-corner distance in pixels
};

struct Corpus {
  CorpusOptions options;
  int sample_rate = 0;
  std::vector<float> audio;          // mono, +-1
  std::vector<Phone> phones;         // in time order, covering the whole audio
  std::vector<FaceState> states;     // per video frame
  std::vector<Eigen::VectorXd> shapes;  // per video frame: 68 landmarks, pixels (x0, y0, ...)
  int frames() const { return int(states.size()); }
  double duration() const { return double(audio.size()) / sample_rate; }
  // True when frame n lies in silence at least margin_s away from any speech phone.
  bool silent(int n, double margin_s = 0.12) const;
};

// Throws speechface::Error when espeak-ng cannot speak (voice unknown, data missing).
Corpus make_corpus(const CorpusOptions &opt);

// Landmarks (68, pixels) of a face state in a width x height frame.
Eigen::VectorXd face_landmarks(const FaceState &s, int width, int height, double eye_px);

// Renders frame n of the corpus as RGB8 (width * height * 3).
class FaceRenderer {
public:
  FaceRenderer(int width, int height, double eye_px, uint64_t seed);
  ~FaceRenderer();
  void render(const FaceState &state, const Eigen::VectorXd &shape, std::vector<uint8_t> &rgb) const;

private:
  struct Impl;
  Impl *impl_;
};

// The sentence sets: a viseme-rich training script (> 30 s at espeak's default
// rate) and different held-out sentences.
const std::vector<std::string> &training_sentences();
const std::vector<std::string> &heldout_sentences();

struct Voice {
  std::string name;     // espeak-ng voice
  std::string label;    // "US male (training voice)" ...
};
// voices()[0] is the training voice; the others are never heard in training
// by the default model.
const std::vector<Voice> &voices();
// A separate validation set (sentences and voices used neither in training nor
// in the held-out tests), for choosing settings without looking at the tests.
const std::vector<std::string> &validation_sentences();
const std::vector<Voice> &validation_voices();

// Writes the corpus as DIR/video.avi (MJPG), DIR/audio.wav (16-bit PCM),
// DIR/landmarks.csv and DIR/phones.csv. Throws Error on I/O failure.
void write_corpus(const Corpus &c, const std::string &dir);

// Writes 16-bit PCM mono WAV.
void write_wav(const std::string &path, const std::vector<float> &audio, int rate);

}  // namespace corpus
}  // namespace speechface
