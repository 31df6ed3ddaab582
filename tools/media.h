// speechface tools: media input and output through GStreamer (the library
// itself never touches GStreamer).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "speechface/train/footage.h"

namespace media {

// The rate the tools analyse speech at: every input is resampled to it.
constexpr int kAnalysisRate = 16000;

// How decode_audio placed the speech against the picture.
struct AudioTiming {
  double start_s = 0;        // how far after the first frame the speech started (negative: before; 0 without video)
  int gaps = 0;              // holes in the audio's timestamps longer than kAudioGapS (lost packets, or false stamps)
  double gap_s = 0;          // their total length
  bool gaps_filled = false;  // filled with silence (true), or the samples kept in order (false)
  bool backwards = false;    // some audio stamped before the end of the audio before it
  double picture_s = -1;     // the picture's length by its frame count, when gaps made it matter
  bool picture_jumps = false;  // ... and its timestamps span more than its frames (by two frames or more)
};

// A hole in the audio's timestamps this long or longer counts as a gap.
constexpr double kAudioGapS = 0.02;

// Decodes the audio track of any file GStreamer can read to mono float at
// `rate`. Throws speechface::Error naming the file when it cannot be read or
// has no audio track.
//
// When the file also has video, sample 0 is the time of its first frame (the
// frame OpenCV calls frame 0), whatever the container says about where each
// stream starts: speech that starts later than the picture is preceded by
// silence, speech before the first frame is cut.
//
// Gaps in the audio's timestamps (packets lost in a recording or a stream)
// are filled with silence, so that the speech after a gap stays in step with
// the picture, but only when the file has a picture whose own timestamps run
// on without a jump (they span its frame count over its frame rate, within
// two frames) and the filled speech still ends within two frames (at least
// 0.1 s) of the picture's end. Timestamps lie as often as audio goes
// missing: the GRID corpus's MPEG program streams jump by 0.16-0.68 s in
// both streams while their samples and frames run on unbroken, and filling
// that jump would put the speech that much late. Such a jump, one in a file
// without a picture, and audio whose timestamps run backwards are played in
// order, the samples concatenated. *timing (if given) says what was done.
// advice: what to do when the file has no audio track, for the tool at hand
// ("give the speech with --audio FILE"); empty = none.
std::vector<float> decode_audio(const std::string &path, int rate = kAnalysisRate, AudioTiming *timing = nullptr,
                                const std::string &advice = "");

// What decode_audio did that a user should know, one line each: where the
// speech starts against the picture (when not within half a millisecond of
// its first frame), and the gaps it filled or ignored. Empty when nothing.
std::vector<std::string> audio_timing_notes(const AudioTiming &timing);

// Footage options for the tools: GStreamer decodes the speech at
// kAnalysisRate; what was found goes to stdout and a progress bar to stderr,
// unless quiet.
// no_audio_advice: decode_audio's advice for footage without speech.
speechface::FootageOptions footage_options(bool quiet, const std::string &no_audio_advice = "");
// The mouth frames a model trained on footage keeps (TrainOptions::mouth_frames).
inline constexpr int kFootageMouthFrames = 3000;
// The silence gate of a model trained on footage (FeatureOptions::gate_db):
// frames 30 dB below the running speech peak are silence. The library's 35
// stays the virtual speaker's (the default model's recipe); on real voices a
// footage model gated at 30 closed its mouth in more pauses without losing
// the speech (docs/quality.md, "The opening the frame lacks").
inline constexpr double kFootageGateDb = 30.0;
// The shared motion stage for training on footage (TrainOptions::motion_stage):
// the default model's (speechface::default_model_path()) speech -> shape
// stage. When it cannot be loaded, says so (unless quiet) and gives null: the
// model then follows only its own speaker's voice.
std::shared_ptr<const speechface::Model> motion_stage(bool quiet);

// An output file written under a temporary name beside it
// (".NAME" + partial_infix() + "PID", the host and the process that writes it)
// and renamed into place by commit(), so that a run that fails, or is killed
// (SIGINT, SIGTERM, SIGHUP: the temporary is removed), leaves nothing under
// the final name. The constructor checks, before any work, that the path can
// be written: its folder exists and is writable, and it is not a folder. A
// device or FIFO (/dev/null) is written as it is.
class Output {
public:
  explicit Output(const std::string &path);  // throws Error saying why it cannot be written
  ~Output();                                 // removes the temporary unless committed
  Output(const Output &) = delete;
  Output &operator=(const Output &) = delete;
  const std::string &path() const { return path_; }
  const std::string &write_to() const { return tmp_.empty() ? path_ : tmp_; }
  void commit();                             // renames into place; throws Error on failure

private:
  std::string path_, tmp_;
  int slot_ = -1;
};
// ".partial-HOST-": what a temporary's name holds between the final name
// and the writer's process id, HOST being this machine's name (dots and
// slashes as "_"), so that a batch on a shared folder can tell its own
// host's dead writers' leftovers from another machine's live ones.
std::string partial_infix();
// The folder a path's file is in: "." for a bare name, "/" for one at the root.
std::string folder_of(const std::string &path);
// Throws Error saying why `path` cannot be written (no such folder, a folder,
// permission denied); for outputs written by the library itself (models).
void check_writable(const std::string &path);

// Writes an MP4 (H.264 video, AAC audio) from RGB frames pushed one by one.
// The same frames and audio give the same bytes, on any machine and at any
// time: the encoder runs on one thread (x264's frame threads change its
// output from run to run here), and finish() clears the muxer's wall-clock
// creation and modification times (clear_mp4_times), so that a batch can
// check its outputs by checksum.
class Mp4Writer {
public:
  Mp4Writer(const std::string &path, int width, int height, int fps_n, int fps_d, const std::vector<float> &audio,
            int audio_rate);
  ~Mp4Writer();
  void push(const uint8_t *rgb);  // width * height * 3, the next frame at the nominal rate
  void push(const uint8_t *rgb, double t_s);  // ... at time t_s (variable frame rate)
  void finish();                  // waits until the file is complete; throws Error on failure

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Sets the creation and modification times of an MP4's movie, track and
// media headers (mvhd, tkhd, mdhd) to 0, "not set", in place. A file that is
// not a regular file is left alone; boxes it cannot parse end the walk.
void clear_mp4_times(const std::string &path);

void init();  // gst_init once

}  // namespace media
