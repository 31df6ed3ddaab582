// speechface-batch: manifests, jobs and records (batch.h).
#include "batch.h"

#include <algorithm>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <set>

#include <dirent.h>
#include <sys/stat.h>
#include <unistd.h>

#include <glib.h>
#include "json_out.h"
#include "media.h"
#include "speechface/error.h"
#include "speechface/options.h"
#include "speechface/synth/synth_options.h"
#include "synth_args.h"

namespace batch {

using speechface::Error;

namespace {

using jsonout::Ref;

// A JSON scalar as a command-line value: strings as they are, numbers in
// their shortest exact form.
bool scalar_text(JsonNode *n, std::string *out) {
  if (!JSON_NODE_HOLDS_VALUE(n)) return false;
  const GType t = json_node_get_value_type(n);
  if (t == G_TYPE_STRING) { *out = json_node_get_string(n); return true; }
  if (t == G_TYPE_INT64) { *out = std::to_string(json_node_get_int(n)); return true; }
  if (t == G_TYPE_DOUBLE) {
    char b[G_ASCII_DTOSTR_BUF_SIZE];
    *out = g_ascii_dtostr(b, sizeof b, json_node_get_double(n));
    return true;
  }
  return false;
}

std::string type_of(JsonNode *n) {
  if (JSON_NODE_HOLDS_OBJECT(n)) return "an object";
  if (JSON_NODE_HOLDS_ARRAY(n)) return "a list";
  if (JSON_NODE_HOLDS_NULL(n)) return "null";
  const GType t = json_node_get_value_type(n);
  if (t == G_TYPE_BOOLEAN) return "true/false";
  if (t == G_TYPE_STRING) return "text";
  return "a number";
}

const std::set<std::string> kAudioExtensions = {".wav", ".flac", ".mp3", ".ogg", ".oga", ".opus", ".m4a",
                                                ".aac", ".wma", ".mka", ".webm", ".aif", ".aiff"};

std::string lower(std::string s) {
  for (char &c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

void check_job(const Job &j, const std::string &where) {
  for (const std::string &in : j.inputs())
    if (in == j.output) throw Error(where + ": the output " + j.output + " is one of the job's inputs");
  if (j.output.size() < 4 || lower(j.output.substr(j.output.size() - 4)) != ".mp4")
    throw Error(where + ": the output must be an .mp4 file, not " + j.output);
}

}  // namespace

std::string resolve(const std::string &base, const std::string &p) {
  std::string q = p;
  while (q.rfind("./", 0) == 0) q.erase(0, 2);
  if (q.empty() || q[0] == '/' || base.empty() || base == ".") return q;
  return base + (base.back() == '/' ? "" : "/") + q;
}

std::string hostname() {
  char host[256] = {};
  if (::gethostname(host, sizeof host - 1) != 0 || !host[0]) return "localhost";
  return host;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

std::vector<std::string> Job::arguments() const {
  std::vector<std::string> a = {"--quiet"};
  if (resync()) { a.push_back("--video"); a.push_back(video); }
  a.push_back("--audio"); a.push_back(audio);
  if (!model.empty()) { a.push_back("--model"); a.push_back(model); }
  a.push_back("-o"); a.push_back(output);
  if (!size.empty()) { a.push_back("--size"); a.push_back(size); }
  if (fps > 0) { a.push_back("--fps"); a.push_back(std::to_string(fps)); }
  for (const auto &[k, v] : options) {
    a.push_back(k);
    if (!v.empty()) a.push_back(v);
  }
  return a;
}

std::vector<std::string> Job::inputs() const {
  std::vector<std::string> in = {audio};
  if (resync()) in.push_back(video);
  if (!model.empty()) in.push_back(model);
  return in;
}

std::string Job::spec_json() const {
  Ref<JsonBuilder> b(json_builder_new());
  json_builder_begin_object(b.p);
  put(b.p, "tool", std::string(tool()));
  for (const auto &[k, v] : std::vector<std::pair<const char *, std::string>>{
           {"audio", audio}, {"video", video}, {"model", model}, {"output", output}, {"size", size}})
    put(b.p, k, v);
  put(b.p, "fps", int64_t(fps));
  json_builder_set_member_name(b.p, "options");
  json_builder_begin_array(b.p);
  for (const auto &[k, v] : options) {
    json_builder_add_string_value(b.p, k.c_str());
    json_builder_add_string_value(b.p, v.c_str());
  }
  json_builder_end_array(b.p);
  json_builder_end_object(b.p);
  return jsonout::text(b.p, false);
}

std::string Job::name() const {
  const std::string base = audio.substr(audio.find_last_of('/') + 1);
  return line > 0 ? "line " + std::to_string(line) + " (" + base + ")" : base;
}

std::string manifest_line(const Job &j) {
  Ref<JsonBuilder> b(json_builder_new());
  json_builder_begin_object(b.p);
  auto member = [&](const char *k, const std::string &v) {
    if (!v.empty()) put(b.p, k, v);
  };
  member("audio", j.audio);
  member("output", j.output);
  member("video", j.video);
  member("model", j.model);
  member("size", j.size);
  if (j.fps > 0) put(b.p, "fps", int64_t(j.fps));
  if (!j.options.empty()) {
    json_builder_set_member_name(b.p, "options");
    json_builder_begin_object(b.p);
    for (const auto &[k, v] : j.options) {
      const speechface::SynthOptionSpec *spec = speechface::find_synth_option(k.substr(2));
      if (v.empty() || (spec && spec->type == speechface::OptionType::Bool)) {  // the switch, or true/false
        json_builder_set_member_name(b.p, k.c_str() + 2);
        json_builder_add_boolean_value(b.p, v.empty() || v == "true");
      } else {
        put(b.p, k.c_str() + 2, v);
      }
    }
    json_builder_end_object(b.p);
  }
  json_builder_end_object(b.p);
  return jsonout::text(b.p, false);
}

std::vector<Job> read_manifest(const std::string &path, const Defaults &d) {
  std::ifstream in(path);
  if (!in) throw Error(path + ": cannot open the manifest (" + std::strerror(errno) + ")");
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw Error(path + ": is a folder, not a manifest");
  std::vector<Job> jobs;
  std::map<std::string, int> output_line;
  std::string text;
  for (int line = 1; std::getline(in, text); ++line) {
    const std::string where = path + ":" + std::to_string(line);
    const size_t first = text.find_first_not_of(" \t\r");
    if (first == std::string::npos || text[first] == '#') continue;
    if (text.find('\0') != std::string::npos) throw Error(where + ": not text (a NUL byte)");
    Ref<JsonParser> parser(json_parser_new());
    GError *err = nullptr;
    if (!json_parser_load_from_data(parser.p, text.c_str(), gssize(text.size()), &err)) {
      const std::string m = err ? err->message : "?";
      g_clear_error(&err);
      throw Error(where + ": not a JSON object (" + m + ")");
    }
    JsonNode *root = json_parser_get_root(parser.p);
    if (!root || !JSON_NODE_HOLDS_OBJECT(root))
      throw Error(where + ": not a JSON object but " + (root ? type_of(root) : "nothing"));
    JsonObject *o = json_node_get_object(root);
    Job j;
    j.line = line;
    j.index = jobs.size();
    std::string audio, output, video, model;
    bool has_model = false;
    GList *members = json_object_get_members(o);
    for (GList *m = members; m; m = m->next) {
      const std::string key = static_cast<const char *>(m->data);
      JsonNode *v = json_object_get_member(o, key.c_str());
      auto text_of = [&](std::string *out) {
        if (!JSON_NODE_HOLDS_VALUE(v) || json_node_get_value_type(v) != G_TYPE_STRING || !*json_node_get_string(v)) {
          g_list_free(members);
          throw Error(where + ": \"" + key + "\" must be a non-empty text, not " + type_of(v));
        }
        *out = json_node_get_string(v);
      };
      if (key == "audio") text_of(&audio);
      else if (key == "output") text_of(&output);
      else if (key == "video") text_of(&video);
      else if (key == "model") { text_of(&model); has_model = true; }
      else if (key == "size") text_of(&j.size);
      else if (key == "fps") {
        if (!JSON_NODE_HOLDS_VALUE(v) || json_node_get_value_type(v) != G_TYPE_INT64 || json_node_get_int(v) < 1 ||
            json_node_get_int(v) > 120) {
          g_list_free(members);
          throw Error(where + ": \"fps\" must be a whole number in [1, 120]");
        }
        j.fps = int(json_node_get_int(v));
      } else if (key == "options") {
        if (!JSON_NODE_HOLDS_OBJECT(v)) {
          g_list_free(members);
          throw Error(where + ": \"options\" must be an object of synthesis options, not " + type_of(v));
        }
        JsonObject *opts = json_node_get_object(v);
        GList *names = json_object_get_members(opts);
        for (GList *n = names; n; n = n->next) {
          std::string name = static_cast<const char *>(n->data);
          JsonNode *ov = json_object_get_member(opts, name.c_str());
          while (!name.empty() && name[0] == '-') name.erase(0, 1);
          const std::string flag = "--" + name;
          std::string problem;
          const speechface::SynthOptionSpec *spec = speechface::find_synth_option(name);
          const bool is_bool = JSON_NODE_HOLDS_VALUE(ov) && json_node_get_value_type(ov) == G_TYPE_BOOLEAN;
          if (kSynthFlags.count(flag)) {
            if (!is_bool)
              problem = "option \"" + name + "\" is a switch: true or false, not " + type_of(ov);
            else if (json_node_get_boolean(ov))
              j.options.emplace_back(flag, "");
          } else if (spec && spec->type == speechface::OptionType::Bool) {
            if (!is_bool)
              problem = "option \"" + name + "\" is true or false, not " + type_of(ov);
            else
              j.options.emplace_back(flag, json_node_get_boolean(ov) ? "true" : "false");
          } else if (kSynthOptions.count(flag)) {
            std::string value;
            if (!scalar_text(ov, &value) || value.empty())
              problem = "option \"" + name + "\" takes a number or a text, not " + type_of(ov);
            else
              j.options.emplace_back(flag, value);
          } else if (cli::Args::renamed().count(flag)) {
            const std::string now = cli::Args::renamed().at(flag).substr(2);  // "feather=false", "clamp-sd"
            const size_t eq = now.find('=');
            problem = "option \"" + name + "\" is now \"" + now.substr(0, eq) + "\"" +
                      (eq == std::string::npos ? "" : ": " + now.substr(eq + 1));
          } else {
            problem = "unknown synthesis option \"" + name + "\" (speechface-render --help lists them)";
          }
          if (!problem.empty()) {
            g_list_free(names);
            g_list_free(members);
            throw Error(where + ": " + problem);
          }
        }
        g_list_free(names);
      } else {
        g_list_free(members);
        throw Error(where + ": unknown key \"" + key +
                    "\" (a job has audio, output, and optionally video, model, size, fps, options)");
      }
    }
    g_list_free(members);
    if (audio.empty()) throw Error(where + ": no \"audio\": the speech to render");
    if (output.empty()) throw Error(where + ": no \"output\": the MP4 to write");
    std::sort(j.options.begin(), j.options.end());
    j.audio = resolve(d.base_dir, audio);
    j.output = resolve(d.out_dir, output);
    if (!video.empty()) j.video = resolve(d.base_dir, video);
    if (has_model) j.model = resolve(d.base_dir, model);
    else if (!d.model.empty()) j.model = d.model;
    else if (!j.resync()) j.model = speechface::default_model_path();
    if (j.resync()) {
      if (!j.size.empty() || j.fps) throw Error(where + ": a re-sync job keeps its footage's size and frame rate: no \"size\" or \"fps\"");
      for (const auto &o : j.options)
        if (o.first == "--eyes" || o.first == "--blink-seed")
          throw Error(where + ": a re-sync keeps the footage's own eyes: no \"" + o.first.substr(2) + "\"");
    }
    if (!j.size.empty()) {
      int w = 0, h = 0;
      char rest = 0;
      if (std::sscanf(j.size.c_str(), "%dx%d%c", &w, &h, &rest) != 2 || w < 16 || h < 16 || w > 8192 || h > 8192)
        throw Error(where + ": \"size\" must be WxH with sides in [16, 8192], not \"" + j.size + "\"");
    }
    check_job(j, where);
    auto [it, fresh] = output_line.emplace(j.output, line);
    if (!fresh)
      throw Error(where + ": the output " + j.output + " is also line " + std::to_string(it->second) +
                  "'s: two jobs cannot write one file");
    jobs.push_back(std::move(j));
  }
  if (in.bad()) throw Error(path + ": cannot read the manifest");
  return jobs;
}

std::vector<Job> jobs_from_folder(const std::string &dir, const Defaults &d) {
  DIR *dp = ::opendir(dir.c_str());
  if (!dp) throw Error(dir + ": cannot open the folder (" + std::strerror(errno) + ")");
  std::vector<std::string> names;
  while (dirent *e = ::readdir(dp)) {
    const std::string n = e->d_name;
    const size_t dot = n.find_last_of('.');
    if (n[0] == '.' || dot == std::string::npos || !kAudioExtensions.count(lower(n.substr(dot)))) continue;
    names.push_back(n);
  }
  ::closedir(dp);
  std::sort(names.begin(), names.end());
  std::vector<Job> jobs;
  std::map<std::string, std::string> seen;
  for (const std::string &n : names) {
    Job j;
    j.index = jobs.size();
    j.audio = resolve(dir, n);
    j.output = resolve(d.out_dir, n.substr(0, n.find_last_of('.')) + ".mp4");
    j.model = d.model.empty() ? speechface::default_model_path() : d.model;
    auto [it, fresh] = seen.emplace(j.output, n);
    if (!fresh) throw Error(dir + ": " + it->second + " and " + n + " would both make " + j.output);
    check_job(j, dir + "/" + n);
    jobs.push_back(std::move(j));
  }
  return jobs;
}

std::string record_path(const Job &j) { return j.output + ".job.json"; }

Stamp stamp(const std::string &path) {
  Stamp s;
  s.path = path;
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return s;
  s.size = int64_t(st.st_size);
  s.mtime_ns = int64_t(st.st_mtim.tv_sec) * 1000000000 + st.st_mtim.tv_nsec;
  return s;
}

std::string sha256_file(const std::string &path) {
  std::FILE *f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path + ": cannot read (" + std::strerror(errno) + ")");
  GChecksum *c = g_checksum_new(G_CHECKSUM_SHA256);
  std::vector<unsigned char> buf(1 << 20);
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), f)) > 0) g_checksum_update(c, buf.data(), gssize(n));
  const bool bad = std::ferror(f);
  std::fclose(f);
  std::string hex = g_checksum_get_string(c);
  g_checksum_free(c);
  if (bad) throw Error(path + ": cannot read");
  return hex;
}

namespace {
void add_stamp(JsonBuilder *b, const Stamp &s) {
  json_builder_begin_object(b);
  put(b, "path", s.path);
  put(b, "size", s.size);
  put(b, "mtime_ns", s.mtime_ns);
  json_builder_end_object(b);
}
bool get_stamp(JsonNode *n, Stamp *s) {
  if (!n || !JSON_NODE_HOLDS_OBJECT(n)) return false;
  JsonObject *o = json_node_get_object(n);
  if (!json_object_has_member(o, "path") || !json_object_has_member(o, "size") || !json_object_has_member(o, "mtime_ns"))
    return false;
  s->path = json_object_get_string_member(o, "path");
  s->size = json_object_get_int_member(o, "size");
  s->mtime_ns = json_object_get_int_member(o, "mtime_ns");
  return true;
}
}  // namespace

void write_record(const std::string &path, const Record &r) {
  Ref<JsonBuilder> b(json_builder_new());
  json_builder_begin_object(b.p);
  auto str = [&](const char *k, const std::string &v) { put(b.p, k, v); };
  str("format", "speechface-batch record 1");
  str("status", r.status);
  json_builder_set_member_name(b.p, "job");
  {
    Ref<JsonParser> p(json_parser_new());
    if (!json_parser_load_from_data(p.p, r.spec.c_str(), -1, nullptr)) throw Error("internal: a job's spec is not JSON");
    json_builder_add_value(b.p, json_node_copy(json_parser_get_root(p.p)));
  }
  json_builder_set_member_name(b.p, "inputs");
  json_builder_begin_array(b.p);
  for (const Stamp &s : r.inputs) add_stamp(b.p, s);
  json_builder_end_array(b.p);
  if (r.status == "done") {
    json_builder_set_member_name(b.p, "output");
    add_stamp(b.p, r.output);
    str("sha256", r.sha256);
  } else {
    str("error", r.error);
  }
  put(b.p, "seconds", r.seconds);
  put(b.p, "audio_seconds", r.audio_seconds);
  str("host", r.host);
  str("finished", r.finished);
  str("speechface", r.version);
  json_builder_end_object(b.p);
  const std::string text = jsonout::text(b.p, true) + "\n";
  const std::string tmp = folder_of(path) + "/." + path.substr(path.find_last_of('/') + 1) + media::partial_infix() +
                          std::to_string(::getpid());
  std::FILE *f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(path + ": cannot write the job's record (" + std::strerror(errno) + ")");
  const bool ok = std::fwrite(text.data(), 1, text.size(), f) == text.size() && std::fflush(f) == 0 &&
                  ::fsync(fileno(f)) == 0;
  std::fclose(f);
  if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string e = std::strerror(errno);
    ::unlink(tmp.c_str());
    throw Error(path + ": cannot write the job's record (" + e + ")");
  }
}

bool read_record(const std::string &path, Record *r, std::string *why) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) { *why = "no record"; return false; }
  Ref<JsonParser> p(json_parser_new());
  GError *err = nullptr;
  if (!json_parser_load_from_file(p.p, path.c_str(), &err)) {
    *why = std::string("unreadable record (") + (err ? err->message : "?") + ")";
    g_clear_error(&err);
    return false;
  }
  JsonNode *root = json_parser_get_root(p.p);
  if (!root || !JSON_NODE_HOLDS_OBJECT(root)) { *why = "the record is not a JSON object"; return false; }
  JsonObject *o = json_node_get_object(root);
  auto s = [&](const char *k) -> std::string {
    JsonNode *n = json_object_get_member(o, k);
    return n && JSON_NODE_HOLDS_VALUE(n) && json_node_get_value_type(n) == G_TYPE_STRING ? json_node_get_string(n) : "";
  };
  auto d = [&](const char *k) -> double {
    JsonNode *n = json_object_get_member(o, k);
    return n && JSON_NODE_HOLDS_VALUE(n) ? json_node_get_double(n) : 0.0;
  };
  if (s("format") != "speechface-batch record 1") { *why = "not a speechface-batch record"; return false; }
  r->status = s("status");
  JsonNode *job = json_object_get_member(o, "job");
  if (!job || !JSON_NODE_HOLDS_OBJECT(job)) { *why = "the record has no job"; return false; }
  gchar *spec = json_to_string(job, FALSE);
  r->spec = spec;
  g_free(spec);
  r->inputs.clear();
  JsonNode *inputs = json_object_get_member(o, "inputs");
  if (!inputs || !JSON_NODE_HOLDS_ARRAY(inputs)) { *why = "the record has no inputs"; return false; }
  JsonArray *a = json_node_get_array(inputs);
  for (guint i = 0; i < json_array_get_length(a); ++i) {
    Stamp st2;
    if (!get_stamp(json_array_get_element(a, i), &st2)) { *why = "a bad input in the record"; return false; }
    r->inputs.push_back(st2);
  }
  if (r->status == "done") {
    if (!get_stamp(json_object_get_member(o, "output"), &r->output)) { *why = "the record has no output"; return false; }
    r->sha256 = s("sha256");
  } else if (r->status == "failed") {
    r->error = s("error");
  } else {
    *why = "the record's status is neither done nor failed";
    return false;
  }
  r->seconds = d("seconds");
  r->audio_seconds = d("audio_seconds");
  r->host = s("host");
  r->finished = s("finished");
  r->version = s("speechface");
  return true;
}

const char *state_name(State s) {
  switch (s) {
  case State::Missing: return "missing";
  case State::Done: return "done";
  case State::Failed: return "failed";
  case State::Stale: return "stale";
  }
  return "?";
}

State job_state(const Job &j, bool deep, Record *rec, std::string *why) {
  Record local;
  std::string w;
  Record &r = rec ? *rec : local;
  std::string &reason = why ? *why : w;
  if (!read_record(record_path(j), &r, &reason)) return State::Missing;
  if (r.status == "failed") { reason = r.error; return State::Failed; }
  if (r.spec != j.spec_json()) { reason = "the manifest's job has changed since"; return State::Stale; }
  const std::vector<std::string> in = j.inputs();
  if (in.size() != r.inputs.size()) { reason = "the job's inputs have changed since"; return State::Stale; }
  for (size_t k = 0; k < in.size(); ++k)
    if (!(stamp(in[k]) == r.inputs[k])) { reason = in[k] + " has changed since"; return State::Stale; }
  const Stamp out = stamp(j.output);
  if (out.size < 0) { reason = j.output + " is gone"; return State::Stale; }
  if (!(out == r.output)) { reason = j.output + " has changed since it was written"; return State::Stale; }
  if (deep) {
    std::string sum;
    try { sum = sha256_file(j.output); } catch (const std::exception &e) { reason = e.what(); return State::Stale; }
    if (sum != r.sha256) { reason = j.output + ": its checksum is not the one written"; return State::Stale; }
  }
  return State::Done;
}

std::vector<std::string> partials(const Job &j) {
  const std::string dir = folder_of(j.output);
  const std::string prefix = "." + j.output.substr(j.output.find_last_of('/') + 1) + ".partial-";
  std::vector<std::string> out;
  DIR *dp = ::opendir(dir.c_str());
  if (!dp) return out;
  while (dirent *e = ::readdir(dp))
    if (std::string(e->d_name).rfind(prefix, 0) == 0) out.push_back(dir + "/" + e->d_name);
  ::closedir(dp);
  std::sort(out.begin(), out.end());
  return out;
}

int remove_dead_partials(const Job &j) {
  std::string mine = media::partial_infix();  // ".partial-HOST-"
  int n = 0;
  for (const std::string &p : partials(j)) {
    const size_t at = p.rfind(mine);
    if (at == std::string::npos) continue;  // another host's: it may be at work
    const std::string pid = p.substr(at + mine.size());
    if (pid.empty() || pid.find_first_not_of("0123456789") != std::string::npos) continue;
    if (::kill(pid_t(std::stol(pid)), 0) == 0 || errno == EPERM) continue;  // still running
    if (::unlink(p.c_str()) == 0) ++n;
  }
  return n;
}

}  // namespace batch
