// speechface-batch: the manifest, the jobs it lists, and the record each
// finished job leaves beside its output (docs/batch.md). No processes here:
// speechface-batch.cpp runs the jobs.
#pragma once

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <json-glib/json-glib.h>

#include "json_out.h"
#include "media.h"

namespace batch {

using jsonout::put;  // one member of the JSON object being built: "key": value

// One line of the manifest: a video to make.
struct Job {
  size_t index = 0;         // its place among the manifest's jobs, from 0 (shards and pending lists count these)
  int line = 0;             // its line in the manifest, from 1 (0: made from a folder)
  std::string audio;        // the speech (absolute or relative to the working folder)
  std::string output;       // the MP4 to write
  std::string model;        // the model; empty: a re-sync trains one on the footage
  std::string video;        // the footage of a re-sync job; empty: a render job
  std::string size;         // "WxH" or empty (render only)
  int fps = 0;              // 0: the model's (render only)
  // Synthesis options as the tools take them: ("--smoothing", "5"),
  // ("--feather", "false"), ("--paper", ""), sorted by name.
  std::vector<std::pair<std::string, std::string>> options;

  bool resync() const { return !video.empty(); }
  const char *tool() const { return resync() ? "speechface-resync" : "speechface-render"; }
  // The tool's arguments after its name, --quiet first.
  std::vector<std::string> arguments() const;
  // The inputs whose change makes the output stale: audio, video, model.
  std::vector<std::string> inputs() const;
  // The job as the record keeps it (a JSON object, members in a fixed order),
  // for telling whether a record was made by this very job.
  std::string spec_json() const;
  // "line 7 (speech.wav)", or "speech.wav" for a folder's job.
  std::string name() const;
};

// How a manifest's paths are resolved and what a job without a model gets.
struct Defaults {
  std::string base_dir;     // relative audio, video and model paths: the manifest's folder
  std::string out_dir;      // relative outputs: --out-dir, else the manifest's folder
  std::string model;        // jobs without "model": --model, else (render jobs) the default model
};

// Reads a JSON Lines manifest (docs/batch.md): one JSON object a line; blank
// lines and lines starting with '#' are skipped. Throws speechface::Error
// naming the file and line of the first problem: not JSON, not an object, an
// unknown key or option, a value of the wrong type, a missing "audio" or
// "output", two jobs writing one output, an output that is one of its inputs.
std::vector<Job> read_manifest(const std::string &path, const Defaults &d);
// The jobs for every speech file in a folder (by extension, sorted by name):
// DIR/NAME.EXT -> OUT/NAME.mp4.
std::vector<Job> jobs_from_folder(const std::string &dir, const Defaults &d);
// One manifest line for a job, as read_manifest takes it: its paths as
// resolved (so, read back from anywhere, the same job), its options too.
std::string manifest_line(const Job &j);

// The record beside an output: OUTPUT.job.json.
std::string record_path(const Job &j);

// A file's size and modification time (nanoseconds), as a record keeps them.
struct Stamp {
  std::string path;
  int64_t size = -1;        // -1: missing
  int64_t mtime_ns = 0;
  bool operator==(const Stamp &o) const { return path == o.path && size == o.size && mtime_ns == o.mtime_ns; }
};
Stamp stamp(const std::string &path);
// The SHA-256 of a file in hex; throws Error when it cannot be read.
std::string sha256_file(const std::string &path);

struct Record {
  std::string status;       // "done" or "failed"
  std::string spec;         // Job::spec_json() of the job that wrote it
  std::vector<Stamp> inputs;
  Stamp output;             // done: the output as written
  std::string sha256;       // done: the output's checksum
  std::string error;        // failed: the tool's one-line error
  double seconds = 0, audio_seconds = 0;
  std::string host, finished, version;
};
// Writes the record under a temporary name and renames it into place; throws
// Error on failure.
void write_record(const std::string &path, const Record &r);
// Reads a record; false (and *why) when it is missing or unreadable.
bool read_record(const std::string &path, Record *r, std::string *why);

// What a job's record says of it now.
enum class State { Missing, Done, Failed, Stale };
const char *state_name(State s);
// Missing: no record (or an unreadable one). Done: the record says done, it
// was made by this job, the inputs and the output have the size and time it
// saw, and (deep) the output's checksum is the one it wrote. Stale: a done
// record that fails any of these. Failed: the record says failed (its error
// in *rec). *why says what did not match.
State job_state(const Job &j, bool deep, Record *rec = nullptr, std::string *why = nullptr);

// The partial outputs beside j's output (".NAME.partial-HOST-PID"): a writer
// at work, or one that was killed before it could clean up.
std::vector<std::string> partials(const Job &j);
// Removes those of this host whose writer is no longer running; how many.
int remove_dead_partials(const Job &j);

// Resolves `p` against `base` unless absolute; removes "./" prefixes.
std::string resolve(const std::string &base, const std::string &p);
using media::folder_of;
std::string utc_now();      // 2026-12-24T14:00:00Z
std::string hostname();

}  // namespace batch
