// speechface-batch: offline transcoding of many speech files into face
// videos, on one machine (workers) or as a Slurm job array, resumable and
// atomic (docs/batch.md).
//
// Each job runs as its own speechface-render or speechface-resync process,
// so that its output is that tool's to the byte and a job that fails or
// crashes takes nothing else with it.
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include <fcntl.h>
#include <sched.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gst/gst.h>
#include <gst/pbutils/pbutils.h>
#include <json-glib/json-glib.h>

#include "batch.h"
#include "json_out.h"
#include "cli.h"
#include "media.h"
#include "speechface/error.h"

namespace {

using batch::Job;
using speechface::Error;

const char *kUsage =
    "usage: speechface-batch COMMAND ...\n"
    "\n"
    "Transcodes many speech files into face videos (docs/batch.md):\n"
    "\n"
    "  speechface-batch run MANIFEST|FOLDER [options]     render the jobs here, N at a time\n"
    "  speechface-batch status MANIFEST|FOLDER [options]  what is done, failed and missing\n"
    "  speechface-batch submit --slurm MANIFEST|FOLDER [options]  the same jobs as a Slurm job array\n"
    "  speechface-batch manifest FOLDER [options]         print a folder's jobs as a manifest\n"
    "\n"
    "MANIFEST is JSON Lines, one job a line:\n"
    "  {\"audio\": \"a.wav\", \"output\": \"a.mp4\", \"model\": \"m.sfm\", \"size\": \"256x256\", \"fps\": 25,\n"
    "   \"options\": {\"smoothing\": 5, \"feather\": false}}\n"
    "  {\"video\": \"footage.mp4\", \"audio\": \"new.wav\", \"output\": \"resynced.mp4\"}   (a re-sync)\n"
    "Relative paths are the manifest's folder's; outputs, --out-dir's. A FOLDER makes a job of\n"
    "every speech file in it: FOLDER/NAME.wav -> OUT/NAME.mp4 (--out-dir is then required).\n"
    "\n"
    "'speechface-batch COMMAND --help' gives each command's options.\n";

const char *kRunUsage =
    "usage: speechface-batch run MANIFEST|FOLDER [options]\n"
    "\n"
    "Renders every job that is not done yet, each as speechface-render (or speechface-resync,\n"
    "for a job with \"video\") renders it alone, to the byte. A job writes under a temporary name\n"
    "and is renamed into place when whole; then a record OUTPUT.job.json is written beside it\n"
    "(inputs' sizes and times, the job, the output's SHA-256). A rerun skips jobs whose record,\n"
    "inputs and output agree and redoes the rest. A job that fails leaves a record with its\n"
    "error; the others go on.\n"
    "\n"
    "  --out-dir D, -o D  relative outputs are D's (default: the manifest's folder)\n"
    "  --model M.sfm      the model of jobs that name none (default: the installed default model;\n"
    "                     a re-sync job without one trains one on its footage)\n"
    "  --workers N        jobs at a time (default: one a core this process may use)\n"
    "  --job-timeout S    stop a job that runs longer than S seconds (default 0 = never)\n"
    "  --summary F.json   every job's outcome and timing (default: MANIFEST.summary.json, or\n"
    "                     OUT/speechface-batch-summary.json for a folder)\n"
    "  --force            redo every job, done or not\n"
    "  --quick            a done job's output is checked by size and time, not checksum\n"
    "  --shard I/N        only the jobs whose place in the list is I modulo N (from 0)\n"
    "  --jobs-from F      only the jobs whose places (from 0) F lists, one a line\n"
    "  --quiet            no progress bar and no line per job\n"
    "\n"
    "Exit status: 0 when every job is done, 1 when any failed, 2 for a bad manifest or\n"
    "arguments, 130/143 when interrupted (SIGINT/SIGTERM: running jobs are stopped and\n"
    "leave nothing).\n";

const char *kStatusUsage =
    "usage: speechface-batch status MANIFEST|FOLDER [options]\n"
    "\n"
    "What is done, failed, stale (done once, but an input, the job or the output has changed\n"
    "since) and missing, from the records beside the outputs alone.\n"
    "\n"
    "  --out-dir D  --model M.sfm   as for run\n"
    "  --verify           check each done output's checksum too (reads every output)\n"
    "  --json             the per-job states as JSON on stdout\n"
    "\n"
    "Exit status: 0 when every job is done, 1 otherwise.\n";

const char *kSubmitUsage =
    "usage: speechface-batch submit --slurm MANIFEST|FOLDER [options]\n"
    "\n"
    "Submits the jobs that are not done as a Slurm job array. Each task runs\n"
    "'speechface-batch run' on its share, with the same atomic outputs and records, in the\n"
    "shared output folder (this program, the models and the files must be at the same paths\n"
    "on every node). A task that dies is requeued when its node fails; anything a cancelled,\n"
    "timed-out or out-of-memory task left undone is picked up by the next submit.\n"
    "\n"
    "  --out-dir D  --model M.sfm  --job-timeout S  --force  --quick   as for run\n"
    "  --tasks N          array tasks (default: one a pending job, at most 1000)\n"
    "  --cpus-per-task C  workers in each task (default 1)\n"
    "  --partition P  --time T  --mem M    sbatch's --partition, --time, --mem\n"
    "  --max-running K    at most K tasks at once (sbatch --array=...%K)\n"
    "  --sbatch-arg A     any other sbatch option, as one argument (repeatable)\n"
    "  --wait             wait for the array to finish (sbatch --wait); exit 1 if a task failed\n"
    "  --dry-run          print the batch script instead of submitting it\n"
    "\n"
    "The pending jobs (a snapshot: later edits of the manifest change nothing), the script, the\n"
    "tasks' logs and summaries go to .MANIFEST.batch/ beside\n"
    "the manifest (OUT/.speechface-batch/ for a folder).\n";

const char *kManifestUsage =
    "usage: speechface-batch manifest FOLDER --out-dir D [--model M.sfm]\n"
    "\n"
    "Prints the jobs 'speechface-batch run FOLDER' would make, one JSON line each, to\n"
    "edit and run as a manifest.\n";

volatile sig_atomic_t g_stop = 0;
void on_signal(int sig) { g_stop = sig; }

double now_s() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

bool is_dir(const std::string &p) {
  struct stat st;
  return ::stat(p.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

int usable_cpus() {
  cpu_set_t set;
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1u, std::thread::hardware_concurrency());
}

// This program's own path; the tools it runs sit beside it.
std::string self_path() {
  char b[4096];
  const ssize_t n = ::readlink("/proc/self/exe", b, sizeof b - 1);
  if (n <= 0) return "speechface-batch";
  b[n] = 0;
  return b;
}

// The program `name` on $PATH; empty when it is not there.
std::string on_path(const std::string &name) {
  const char *path = std::getenv("PATH");
  std::stringstream ss(path ? path : "");
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    const std::string p = (dir.empty() ? "." : dir) + "/" + name;
    if (::access(p.c_str(), X_OK) == 0) return p;
  }
  return "";
}

// The tool's path: beside this program, else on $PATH; empty when neither.
std::string find_tool(const std::string &name) {
  const std::string here = batch::folder_of(self_path()) + "/" + name;
  return ::access(here.c_str(), X_OK) == 0 ? here : on_path(name);
}

std::string absolute(const std::string &p) {
  if (p.empty() || p[0] == '/') return p;
  char b[4096];
  if (!::getcwd(b, sizeof b)) return p;
  return batch::resolve(b, p);
}

// The manifest (or folder) and its jobs, as every command reads them.
struct Plan {
  std::string source;        // the manifest or folder as given
  bool folder = false;
  std::string state_dir;     // submit's script, lists, logs and summaries
  std::string summary;       // run's default summary
  std::vector<Job> jobs;
};

Plan make_plan(const cli::Args &a, const std::string &source) {
  Plan p;
  p.source = source;
  p.folder = is_dir(source);
  batch::Defaults d;
  if (a.has("--model")) d.model = absolute(a.get("--model"));
  const std::string out_dir = a.get("--out-dir", a.get("-o"));
  if (p.folder) {
    if (out_dir.empty()) a.fail(source + " is a folder: give the videos' folder with --out-dir");
    d.out_dir = absolute(out_dir);
    p.jobs = batch::jobs_from_folder(absolute(source), d);
    p.state_dir = d.out_dir + "/.speechface-batch";
    p.summary = d.out_dir + "/speechface-batch-summary.json";
  } else {
    const std::string m = absolute(source);
    d.base_dir = batch::folder_of(m);
    d.out_dir = out_dir.empty() ? d.base_dir : absolute(out_dir);
    p.jobs = batch::read_manifest(m, d);
    std::string base = m.substr(m.find_last_of('/') + 1);
    p.state_dir = d.base_dir + "/." + base + ".batch";
    const size_t dot = base.find_last_of('.');
    p.summary = d.base_dir + "/" + (dot == std::string::npos || dot == 0 ? base : base.substr(0, dot)) +
                ".summary.json";
  }
  return p;
}

// mkdir -p; throws Error naming the folder that cannot be made.
void make_folders(const std::string &dir) {
  if (dir.empty() || is_dir(dir)) return;
  make_folders(batch::folder_of(dir));
  if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST)
    throw Error(dir + ": cannot make the output folder (" + std::strerror(errno) + ")");
}

// Every output folder made and writable, before any job starts.
void check_outputs(const std::vector<Job> &jobs) {
  std::set<std::string> dirs;
  for (const Job &j : jobs) dirs.insert(batch::folder_of(j.output));
  for (const std::string &d : dirs) {
    make_folders(d);
    if (::access(d.c_str(), W_OK) != 0)
      throw Error(d + ": the output folder is not writable (" + std::strerror(errno) + ")");
  }
}

// The jobs of this shard and list, in manifest order.
std::vector<size_t> select_jobs(const cli::Args &a, const Plan &p) {
  std::vector<size_t> chosen;
  if (a.has("--jobs-from")) {
    std::ifstream in(a.get("--jobs-from"));
    if (!in) a.fail("--jobs-from " + a.get("--jobs-from") + ": cannot open");
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      if (line.empty()) continue;
      char *end = nullptr;
      const long k = std::strtol(line.c_str(), &end, 10);
      if (*end || k < 0 || size_t(k) >= p.jobs.size())
        a.fail("--jobs-from " + a.get("--jobs-from") + ":" + std::to_string(n) + ": not a job's place: '" + line + "'");
      chosen.push_back(size_t(k));
    }
  } else {
    for (size_t k = 0; k < p.jobs.size(); ++k) chosen.push_back(k);
  }
  if (a.has("--shard")) {
    unsigned i = 0, n = 0;
    char rest = 0;
    if (std::sscanf(a.get("--shard").c_str(), "%u/%u%c", &i, &n, &rest) != 2 || n == 0 || i >= n)
      a.fail("--shard must be I/N with 0 <= I < N, got '" + a.get("--shard") + "'");
    std::vector<size_t> mine;
    for (size_t k = 0; k < chosen.size(); ++k)
      if (k % n == i) mine.push_back(chosen[k]);
    chosen.swap(mine);
  }
  return chosen;
}

// Seconds of audio in each file, for the progress bar's hours and ETA (0
// when GStreamer cannot tell: the job itself then says why).
double audio_seconds(GstDiscoverer *disc, const std::string &path) {
  gchar *uri = gst_filename_to_uri(path.c_str(), nullptr);
  if (!uri) return 0;
  GstDiscovererInfo *info = gst_discoverer_discover_uri(disc, uri, nullptr);
  g_free(uri);
  if (!info) return 0;
  const GstClockTime d = gst_discoverer_info_get_duration(info);
  g_object_unref(info);
  return GST_CLOCK_TIME_IS_VALID(d) ? double(d) / GST_SECOND : 0.0;
}

std::string clock_text(double s) {
  if (!(s >= 0) || s > 1e7) return "--:--";
  const long t = long(s + 0.5);
  char b[32];
  if (t >= 3600) std::snprintf(b, sizeof b, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(b, sizeof b, "%ld:%02ld", t / 60, t % 60);
  return b;
}

// The last "error: ..." line a tool wrote, else its last line.
std::string error_of(const std::string &log) {
  std::ifstream in(log);
  std::string line, last, err;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") == std::string::npos) continue;
    last = line;
    if (line.rfind("error: ", 0) == 0) err = line.substr(7);
  }
  return err.empty() ? last : err;
}

struct Outcome {
  std::string status;  // done, skipped (done before), failed, interrupted
  std::string error;
  double seconds = 0, audio_seconds = 0;
};

struct Worker {
  pid_t pid = -1;
  size_t job = 0;
  double started = 0, term_at = 0;
  std::string log;
};

// A job's place, line and output, as the summary and status name it.
void put_job(JsonBuilder *b, const Job &j) {
  batch::put(b, "index", int64_t(j.index));
  batch::put(b, "line", int64_t(j.line));
  batch::put(b, "output", j.output);
}

void write_summary(const std::string &path, const Plan &p, const std::vector<size_t> &chosen,
                   const std::map<size_t, Outcome> &out, int workers, double seconds) {
  JsonBuilder *b = json_builder_new();
  json_builder_begin_object(b);
  batch::put(b, "source", absolute(p.source));
  batch::put(b, "host", batch::hostname());
  batch::put(b, "finished", batch::utc_now());
  batch::put(b, "workers", int64_t(workers));
  batch::put(b, "seconds", seconds);
  std::map<std::string, int> counts;
  json_builder_set_member_name(b, "jobs");
  json_builder_begin_array(b);
  for (size_t k : chosen) {
    const Job &j = p.jobs[k];
    auto it = out.find(k);
    const Outcome o = it == out.end() ? Outcome{"not started", "", 0, 0} : it->second;
    ++counts[o.status];
    json_builder_begin_object(b);
    put_job(b, j);
    batch::put(b, "audio", j.audio);
    batch::put(b, "status", o.status);
    if (!o.error.empty()) batch::put(b, "error", o.error);
    batch::put(b, "seconds", o.seconds);
    batch::put(b, "audio_seconds", o.audio_seconds);
    json_builder_end_object(b);
  }
  json_builder_end_array(b);
  json_builder_set_member_name(b, "counts");
  json_builder_begin_object(b);
  for (const auto &[k, v] : counts) batch::put(b, k.c_str(), int64_t(v));
  json_builder_end_object(b);
  json_builder_end_object(b);
  const std::string json = jsonout::text(b, true) + "\n";
  const std::string tmp = path + media::partial_infix() + std::to_string(::getpid());
  FILE *f = std::fopen(tmp.c_str(), "wb");
  bool ok = f && std::fwrite(json.data(), 1, json.size(), f) == json.size();
  if (f && std::fclose(f) != 0) ok = false;
  ok = ok && std::rename(tmp.c_str(), path.c_str()) == 0;
  if (!ok) {
    std::fprintf(stderr, "speechface-batch: %s: cannot write the summary (%s)\n", path.c_str(), std::strerror(errno));
    ::unlink(tmp.c_str());
  }
  g_object_unref(b);
}

// Starts one job's tool with its output and error going to `log`; the child
// gets SIGTERM if this process dies, so that no orphan writes on.
pid_t start_job(const std::string &tool, const Job &j, const std::string &log) {
  std::vector<std::string> args = j.arguments();
  args.insert(args.begin(), tool);
  std::vector<char *> argv;
  for (std::string &s : args) argv.push_back(s.data());
  argv.push_back(nullptr);
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) throw Error(std::string("cannot start a job (fork: ") + std::strerror(errno) + ")");
  if (pid == 0) {
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) { ::dup2(fd, 1); ::dup2(fd, 2); ::close(fd); }
    const int null = ::open("/dev/null", O_RDONLY);
    if (null >= 0) { ::dup2(null, 0); ::close(null); }
    for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, SIG_DFL);
    ::execv(argv[0], argv.data());
    std::fprintf(stderr, "error: cannot run %s (%s)\n", argv[0], std::strerror(errno));
    ::_exit(127);
  }
  return pid;
}

std::string signal_text(int sig) {
  const char *n = sigabbrev_np(sig);
  return "killed by signal " + std::to_string(sig) + (n ? std::string(" (SIG") + n + ")" : "");
}

// A record of job j as it ends now: the job, its inputs as they are, this
// host and version; the caller adds the outcome.
batch::Record record_of(const Job &j) {
  batch::Record r;
  r.spec = j.spec_json();
  for (const std::string &in : j.inputs()) r.inputs.push_back(batch::stamp(in));
  r.host = batch::hostname();
  r.finished = batch::utc_now();
  r.version = SPEECHFACE_VERSION;
  return r;
}

int cmd_run(int argc, char **argv) {
  const std::set<std::string> opts = {"--out-dir", "-o", "--model", "--workers", "--job-timeout", "--summary", "--shard",
                                      "--jobs-from"};
  const std::set<std::string> flags = {"--force", "--quick", "--quiet"};
  if (argc < 2 || argv[1][0] == '-') {
    cli::Args help(argc, argv, opts, flags, kRunUsage);
    help.fail("give the manifest (or a folder of speech files) first");
  }
  cli::Args a(argc - 1, argv + 1, opts, flags, kRunUsage, true);
  const int workers = a.get_int("--workers", usable_cpus(), 1, 1024);
  const double timeout = a.get_double("--job-timeout", 0, 0, 1e7);
  const bool quiet = a.flag("--quiet");
  Plan p;
  std::vector<size_t> chosen;
  try {
    p = make_plan(a, argv[1]);
    chosen = select_jobs(a, p);
    std::vector<Job> mine;
    for (size_t k : chosen) mine.push_back(p.jobs[k]);
    check_outputs(mine);
  } catch (const Error &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  const std::string summary = a.get("--summary", p.summary);
  try {
    media::check_writable(summary);
  } catch (const Error &e) {
    std::fprintf(stderr, "error: --summary: %s\n", e.what());
    return 2;
  }
  std::map<std::string, std::string> tools;
  for (const char *t : {"speechface-render", "speechface-resync"}) tools[t] = find_tool(t);

  for (int s : {SIGINT, SIGTERM, SIGHUP}) std::signal(s, on_signal);
  const double t0 = now_s();
  std::map<size_t, Outcome> out;
  std::vector<size_t> queue;  // in order; skipped ones never enter it
  int skipped = 0;
  for (size_t k : chosen) {
    const Job &j = p.jobs[k];
    batch::Record r;
    if (!a.flag("--force") && batch::job_state(j, !a.flag("--quick"), &r) == batch::State::Done) {
      out[k] = Outcome{"skipped", "", 0, r.audio_seconds};
      ++skipped;
      continue;
    }
    queue.push_back(k);
  }
  // The audio's length of each job to do: the bar's hours and its ETA.
  media::init();
  std::map<size_t, double> length;
  double total_audio = 0;
  if (!queue.empty()) {
    GstDiscoverer *disc = gst_discoverer_new(10 * GST_SECOND, nullptr);
    for (size_t k : queue) total_audio += length[k] = disc ? audio_seconds(disc, p.jobs[k].audio) : 0.0;
    if (disc) g_object_unref(disc);
  }
  const char *pe = std::getenv("SPEECHFACE_PROGRESS");
  const bool bar = !quiet && (isatty(2) || (pe && std::string(pe) == "1"));
  char tmpl[] = "/tmp/speechface-batch-XXXXXX";
  const std::string logs = ::mkdtemp(tmpl) ? tmpl : "/tmp";
  std::vector<Worker> running;
  size_t next = 0;
  int done = 0, failed = 0;
  double audio_done = 0;
  double last_bar = 0;
  bool forwarded = false;
  auto draw = [&](bool force) {
    if (!bar) return;
    const double t = now_s();
    if (!force && t - last_bar < 0.5) return;
    last_bar = t;
    const size_t finished = size_t(done + failed);
    const double f = total_audio > 0 ? audio_done / total_audio : queue.empty() ? 1.0 : double(finished) / queue.size();
    const int n = int(std::min(1.0, f) * 25 + 0.5);
    const double rate = audio_done / std::max(1e-9, t - t0);
    const double eta = finished == queue.size() ? 0 : rate > 0 ? (total_audio - audio_done) / rate : -1;
    std::fprintf(stderr, "\r[%-25s] %zu/%zu jobs  %.2f/%.2f h audio  %d failed  ETA %s ",
                 std::string(size_t(n), '#').c_str(), finished, queue.size(), audio_done / 3600, total_audio / 3600,
                 failed, clock_text(eta).c_str());
    std::fflush(stderr);
  };
  auto say = [&](const std::string &line) {
    if (quiet) return;
    if (bar) std::fprintf(stderr, "\r\033[K");
    std::printf("%s\n", line.c_str());
    std::fflush(stdout);
    draw(true);
  };
  if (!quiet && skipped)
    say(std::to_string(skipped) + " of " + std::to_string(chosen.size()) + " jobs already done");
  auto finish = [&](Worker &w, int status) {
    const Job &j = p.jobs[w.job];
    Outcome o;
    o.seconds = now_s() - w.started;
    o.audio_seconds = length[w.job];
    batch::Record r = record_of(j);
    r.seconds = o.seconds;
    r.audio_seconds = o.audio_seconds;
    const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
    if (ok) {
      r.status = "done";
      r.output = batch::stamp(j.output);
      try {
        if (r.output.size <= 0) throw Error(j.output + ": the tool succeeded but wrote nothing");
        r.sha256 = batch::sha256_file(j.output);
      } catch (const Error &e) {
        r.status = "failed";
        r.error = e.what();
      }
    } else if (g_stop && (w.term_at == 0)) {
      o.status = "interrupted";
    } else if (WIFSIGNALED(status)) {
      r.status = "failed";
      r.error = (w.term_at > 0 ? "stopped after --job-timeout " + cli::Args::num(timeout) + " s: " : std::string()) +
                signal_text(WTERMSIG(status));
    } else {
      r.status = "failed";
      r.error = error_of(w.log);
      if (w.term_at > 0) r.error = "stopped after --job-timeout " + cli::Args::num(timeout) + " s";
      if (r.error.empty()) r.error = std::string(j.tool()) + " exited with status " + std::to_string(WEXITSTATUS(status));
    }
    ::unlink(w.log.c_str());
    if (o.status != "interrupted") {
      try {
        batch::write_record(batch::record_path(j), r);
      } catch (const Error &e) {
        r.status = "failed";
        r.error = e.what();
      }
      o.status = r.status;
      o.error = r.error;
      if (r.status == "done") ++done; else ++failed;
      audio_done += o.audio_seconds;
      const std::string n = "[" + std::to_string(done + failed) + "/" + std::to_string(queue.size()) + "] ";
      if (r.status == "done") {
        char b[64];
        std::snprintf(b, sizeof b, " in %.1f s", o.seconds);
        say(n + "done   " + j.name() + " -> " + j.output + b);
      } else {
        say(n + "FAILED " + j.name() + ": " + r.error);
      }
    }
    out[w.job] = o;
  };
  while (next < queue.size() || !running.empty()) {
    if (g_stop && !forwarded) {
      forwarded = true;
      for (Worker &w : running) ::kill(w.pid, SIGTERM);
    }
    while (!g_stop && running.size() < size_t(workers) && next < queue.size()) {
      const size_t k = queue[next++];
      const Job &j = p.jobs[k];
      Worker w;
      w.job = k;
      w.started = now_s();
      w.log = logs + "/job-" + std::to_string(k) + ".log";
      batch::remove_dead_partials(j);
      const std::string tool = tools[j.tool()];
      if (tool.empty()) {
        batch::Record r = record_of(j);
        r.status = "failed";
        r.error = std::string(j.tool()) + " is not installed beside speechface-batch or on $PATH";
        try { batch::write_record(batch::record_path(j), r); } catch (const Error &) {}
        out[k] = Outcome{"failed", r.error, 0, length[k]};
        ++failed;
        say("[" + std::to_string(done + failed) + "/" + std::to_string(queue.size()) + "] FAILED " + j.name() + ": " +
            r.error);
        continue;
      }
      try {
        w.pid = start_job(tool, j, w.log);
      } catch (const Error &e) {
        std::fprintf(stderr, "error: %s\n", e.what());
        g_stop = SIGTERM;
        break;
      }
      running.push_back(w);
    }
    if (next >= queue.size() && running.empty()) break;
    if (g_stop && running.empty()) break;
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      auto it = std::find_if(running.begin(), running.end(), [&](const Worker &w) { return w.pid == pid; });
      if (it != running.end()) {
        finish(*it, status);
        running.erase(it);
      }
      continue;
    }
    const double t = now_s();
    for (Worker &w : running) {
      if (timeout > 0 && w.term_at == 0 && t - w.started > timeout) {
        w.term_at = t;
        ::kill(w.pid, SIGTERM);
      } else if (w.term_at > 0 && t - w.term_at > 10) {
        ::kill(w.pid, SIGKILL);
      }
    }
    draw(false);
    ::usleep(20000);
  }
  for (size_t k = next; k < queue.size(); ++k) out[queue[k]] = Outcome{"interrupted", "not started", 0, length[queue[k]]};
  ::rmdir(logs.c_str());
  draw(true);
  if (bar) std::fprintf(stderr, "\n");
  const double secs = now_s() - t0;
  write_summary(summary, p, chosen, out, workers, secs);
  int interrupted = 0;
  for (const auto &[k, o] : out) interrupted += o.status == "interrupted";
  char line[256];
  std::snprintf(line, sizeof line, "%zu jobs: %d done, %d already done, %d failed%s%s in %.1f s", chosen.size(), done,
                skipped, failed, interrupted ? (", " + std::to_string(interrupted) + " interrupted").c_str() : "",
                audio_done > 0 ? (", " + std::to_string(int(audio_done / std::max(1e-9, secs) + 0.5)) +
                                  "x real time").c_str() : "",
                secs);
  std::printf("%s; summary: %s\n", line, summary.c_str());
  if (failed) {
    std::printf("failed:\n");
    for (size_t k : chosen) {
      auto it = out.find(k);
      if (it != out.end() && it->second.status == "failed")
        std::printf("  %s: %s\n", p.jobs[k].name().c_str(), it->second.error.c_str());
    }
  }
  if (g_stop) return 128 + int(g_stop);
  return failed ? 1 : 0;
}

int cmd_status(int argc, char **argv) {
  const std::set<std::string> opts = {"--out-dir", "-o", "--model"};
  const std::set<std::string> flags = {"--verify", "--json"};
  if (argc < 2 || argv[1][0] == '-') {
    cli::Args help(argc, argv, opts, flags, kStatusUsage);
    help.fail("give the manifest (or the folder of speech files) first");
  }
  cli::Args a(argc - 1, argv + 1, opts, flags, kStatusUsage, true);
  Plan p;
  try {
    p = make_plan(a, argv[1]);
  } catch (const Error &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  std::map<batch::State, std::vector<std::pair<size_t, std::string>>> by;
  int partial = 0;
  double audio_done = 0;
  JsonBuilder *b = json_builder_new();
  json_builder_begin_array(b);
  for (const Job &j : p.jobs) {
    batch::Record r;
    std::string why;
    const batch::State s = batch::job_state(j, a.flag("--verify"), &r, &why);
    by[s].emplace_back(j.index, why);
    if (s == batch::State::Done) audio_done += r.audio_seconds;
    const size_t np = batch::partials(j).size();
    partial += int(np);
    json_builder_begin_object(b);
    put_job(b, j);
    batch::put(b, "state", std::string(batch::state_name(s)));
    if (s != batch::State::Done && !why.empty()) batch::put(b, "why", why);
    batch::put(b, "partial_files", int64_t(np));
    json_builder_end_object(b);
  }
  json_builder_end_array(b);
  if (a.flag("--json")) {
    JsonNode *root = json_builder_get_root(b);
    gchar *text = json_to_string(root, TRUE);
    std::printf("%s\n", text);
    g_free(text);
    json_node_unref(root);
  } else {
    std::printf("%zu jobs: %zu done (%.2f h of audio), %zu failed, %zu stale, %zu missing\n", p.jobs.size(),
                by[batch::State::Done].size(), audio_done / 3600, by[batch::State::Failed].size(),
                by[batch::State::Stale].size(), by[batch::State::Missing].size());
    for (batch::State s : {batch::State::Failed, batch::State::Stale, batch::State::Missing}) {
      const auto &v = by[s];
      if (v.empty()) continue;
      std::printf("%s:\n", batch::state_name(s));
      for (size_t i = 0; i < v.size() && i < 50; ++i)
        std::printf("  %s -> %s%s%s\n", p.jobs[v[i].first].name().c_str(), p.jobs[v[i].first].output.c_str(),
                    v[i].second.empty() || s == batch::State::Missing ? "" : ": ", 
                    s == batch::State::Missing ? "" : v[i].second.c_str());
      if (v.size() > 50) std::printf("  ... and %zu more\n", v.size() - 50);
    }
    if (partial)
      std::printf("%d partial file%s beside the outputs: jobs at work, or left by writers that were killed "
                  "(the next run on their host removes them)\n", partial, partial == 1 ? "" : "s");
  }
  g_object_unref(b);
  return by[batch::State::Done].size() == p.jobs.size() ? 0 : 1;
}

std::string shell_quote(const std::string &s) {
  std::string q = "'";
  for (char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

int cmd_submit(int argc, char **argv) {
  const std::set<std::string> opts = {"--out-dir", "-o", "--model", "--job-timeout", "--tasks", "--cpus-per-task",
                                      "--partition", "--time", "--mem", "--max-running", "--sbatch-arg"};
  const std::set<std::string> flags = {"--slurm", "--force", "--quick", "--wait", "--dry-run"};
  // The operand is the first argument that is neither an option nor an option's value.
  std::vector<char *> rest = {argv[0]};
  std::string source;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    if (opts.count(s) && i + 1 < argc) { rest.push_back(argv[i]); rest.push_back(argv[++i]); continue; }
    if (source.empty() && !s.empty() && s[0] != '-') { source = s; continue; }
    rest.push_back(argv[i]);
  }
  cli::Args a(int(rest.size()), rest.data(), opts, flags, kSubmitUsage, true);
  if (source.empty()) a.fail("give the manifest (or a folder of speech files)");
  if (!a.flag("--slurm")) a.fail("submit needs a scheduler: --slurm (the only one so far)");
  Plan p;
  std::vector<size_t> pending;
  try {
    p = make_plan(a, source);
    check_outputs(p.jobs);
    for (const Job &j : p.jobs)
      if (a.flag("--force") || batch::job_state(j, !a.flag("--quick")) != batch::State::Done) pending.push_back(j.index);
  } catch (const Error &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  if (pending.empty()) {
    std::printf("all %zu jobs are done: nothing to submit\n", p.jobs.size());
    return 0;
  }
  const int tasks = a.get_int("--tasks", int(std::min<size_t>(pending.size(), 1000)), 1, 100000);
  const int cpus = a.get_int("--cpus-per-task", 1, 1, 1024);
  const int max_running = a.get_int("--max-running", 0, 0, 100000);
  const int n_tasks = std::min<int>(tasks, int(pending.size()));
  try {
    make_folders(p.state_dir);
  } catch (const Error &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  const std::string stamp = std::to_string(::time(nullptr)) + "-" + std::to_string(::getpid());
  // The pending jobs as they are now, every path absolute and every model
  // named: the tasks run this snapshot, so that a manifest edited or a folder
  // added to after the submit cannot shift which job a task's share holds.
  const std::string list = p.state_dir + "/pending-" + stamp + ".jsonl";
  const std::string script = p.state_dir + "/submit-" + stamp + ".sh";
  {
    std::ofstream l(list);
    l << "# speechface-batch submit: the pending jobs of " << absolute(source) << "\n";
    for (size_t k : pending) l << batch::manifest_line(p.jobs[k]) << "\n";
    if (!l) { std::fprintf(stderr, "error: %s: cannot write the pending jobs\n", list.c_str()); return 2; }
  }
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# speechface-batch submit: " << pending.size() << " pending jobs of " << shell_quote(absolute(source))
    << " in " << n_tasks << " tasks\n"
    << "#SBATCH --job-name=speechface-batch\n"
    << "#SBATCH --array=0-" << (n_tasks - 1) << (max_running > 0 ? "%" + std::to_string(max_running) : "") << "\n"
    << "#SBATCH --cpus-per-task=" << cpus << "\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --requeue\n"
    << "#SBATCH --open-mode=append\n"
    << "#SBATCH --output=" << p.state_dir << "/slurm-%A_%a.out\n";
  if (a.has("--partition")) s << "#SBATCH --partition=" << a.get("--partition") << "\n";
  if (a.has("--time")) s << "#SBATCH --time=" << a.get("--time") << "\n";
  if (a.has("--mem")) s << "#SBATCH --mem=" << a.get("--mem") << "\n";
  for (const std::string &x : a.get_all("--sbatch-arg")) s << "#SBATCH " << x << "\n";
  s << "exec " << shell_quote(self_path()) << " run " << shell_quote(list) << " --quiet"
    << " --shard \"$SLURM_ARRAY_TASK_ID/" << n_tasks << "\""
    << " --workers " << cpus << " --summary " << shell_quote(p.state_dir) << "/summary-\"$SLURM_ARRAY_JOB_ID\"_\"$SLURM_ARRAY_TASK_ID\".json";
  if (a.has("--job-timeout")) s << " --job-timeout " << shell_quote(a.get("--job-timeout"));
  if (a.flag("--force")) s << " --force";
  if (a.flag("--quick")) s << " --quick";
  s << "\n";
  {
    std::ofstream f(script);
    f << s.str();
    if (!f) { std::fprintf(stderr, "error: %s: cannot write the batch script\n", script.c_str()); return 2; }
  }
  ::chmod(script.c_str(), 0755);
  if (a.flag("--dry-run")) {
    std::fputs(s.str().c_str(), stdout);
    return 0;
  }
  const std::string sbatch = on_path("sbatch");
  if (sbatch.empty()) {
    std::fprintf(stderr, "error: sbatch is not on $PATH: is this a Slurm login node? (--dry-run prints the script)\n");
    return 2;
  }
  std::vector<std::string> args = {sbatch, "--parsable"};
  if (a.flag("--wait")) args.push_back("--wait");
  args.push_back(script);
  std::vector<char *> av;
  for (std::string &x : args) av.push_back(x.data());
  av.push_back(nullptr);
  std::printf("submitting %zu pending jobs of %zu as %d array tasks (%s)\n", pending.size(), p.jobs.size(), n_tasks,
              script.c_str());
  std::fflush(stdout);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::execv(av[0], av.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  if (!WIFEXITED(status)) return 1;
  if (WEXITSTATUS(status) != 0) {
    std::fprintf(stderr, "error: sbatch %s (exit %d)\n", a.flag("--wait") ? "reports a task failed or was cancelled"
                 : "refused the job array", WEXITSTATUS(status));
    return 1;
  }
  std::printf("'speechface-batch status %s' tells what is done\n", source.c_str());
  return 0;
}

int cmd_manifest(int argc, char **argv) {
  const std::set<std::string> opts = {"--out-dir", "-o", "--model"};
  if (argc < 2 || argv[1][0] == '-') {
    cli::Args help(argc, argv, opts, {}, kManifestUsage);
    help.fail("give the folder of speech files first");
  }
  cli::Args a(argc - 1, argv + 1, opts, {}, kManifestUsage, true);
  if (!is_dir(argv[1])) a.fail(std::string(argv[1]) + " is not a folder");
  try {
    const Plan p = make_plan(a, argv[1]);
    for (const Job &j : p.jobs) std::printf("%s\n", batch::manifest_line(j).c_str());
  } catch (const Error &e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 2;
  }
  return 0;
}

}  // namespace

int main(int argc, char **argv) {
  const std::string cmd = argc > 1 ? argv[1] : "";
  if (cmd == "run") return cmd_run(argc - 1, argv + 1);
  if (cmd == "status") return cmd_status(argc - 1, argv + 1);
  if (cmd == "submit") return cmd_submit(argc - 1, argv + 1);
  if (cmd == "manifest") return cmd_manifest(argc - 1, argv + 1);
  const bool asks = cmd == "-h" || cmd == "--help" || cmd == "--version";
  cli::Args a(asks ? 2 : 1, argv, {}, {}, kUsage, !cmd.empty());  // --help, --version, or nothing: the usage
  a.fail("unknown command '" + cmd + "' (run, status, submit or manifest)");
}
