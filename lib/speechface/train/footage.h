// speechface: real training footage (videos, their speech, their landmarks
// found or given) as the trainer's sequences, beside the virtual speaker's
// (corpus/corpus_train.h). Used by speechface-train and speechface-resync
// (which trains on its input when given no model).
//
// Variable-frame-rate video keeps its timing on a constant-rate timeline;
// landmarks (a CSV or .pts files, or found with the face tracker when the
// library is built with dlib) are put on that timeline's slots; frames are
// read from the videos on demand. No GStreamer here: the speech is decoded
// by the caller's function.
#pragma once

#include "speechface/video/fps.h"  // fps_fraction, for the footage's rate

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "speechface/detect/face_tracker.h"  // kSteadyFits (the header needs no dlib)
#include "speechface/train/trainer.h"

namespace speechface {

struct FootageOptions {
  std::vector<std::string> videos, audios, landmarks;  // audios/landmarks: empty or one per video
  std::string save_landmarks;                          // write found landmarks as CSV here (empty = no)
  int mouth_window = 5, rigid_window = 9;              // landmark smoothing windows (odd)
  int fits = kSteadyFits;  // shape fits a frame the face tracker averages (TrackerOptions::fits, 1-5)
  // The speech of a file (audios[i], else videos[i]) as mono float samples at
  // audio_rate; throws Error naming the file when it cannot. Required.
  std::function<std::vector<float>(const std::string &path, int rate)> decode_audio;
  int audio_rate = 16000;
  std::function<void(const std::string &stage, double fraction)> progress;  // optional
  std::function<void(const std::string &line)> say;  // what was found, a line at a time; optional
  // Added to the error when too few frames have a usable face: how the tool
  // at hand takes landmarks found elsewhere ("Or give the landmarks with
  // --landmarks."); empty = nothing (a tool that takes none).
  std::string landmarks_hint;
};

// Opens every video, decodes its speech, finds (or reads) its landmarks, and
// puts variable-frame-rate footage on a constant-rate timeline. The
// sequences read their frames from the videos on demand, so a Footage must
// outlive the training. Throws Error naming the file and the problem.
class Footage {
public:
  explicit Footage(const FootageOptions &o);
  ~Footage();
  Footage(const Footage &) = delete;
  Footage &operator=(const Footage &) = delete;

  std::vector<TrainingSequence> seqs;
  int fps_n = 25, fps_d = 1;
  int missing = 0;                       // timeline slots no frame fills
  int landmarked = 0, landmark_frames = 0;  // automatic landmarks: faces found, frames searched
  int frozen = 0;                         // of those, left out as one picture repeated
  std::vector<std::string> notes;        // one line per landmarked video, for the report

private:
  struct Reader;  // one video's decoder, its position and the last picture
  std::vector<std::unique_ptr<Reader>> readers_;
};

}  // namespace speechface
