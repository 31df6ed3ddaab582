#include "speechface/corpus/corpus.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>

#include <dirent.h>
#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>
#include <cerrno>

#include <espeak-ng/speak_lib.h>
#include <flite/flite.h>

// flite's voices (Debian: flite1-dev), each registered by its own library.
extern "C" {
cst_voice *register_cmu_us_slt(const char *);
cst_voice *register_cmu_us_rms(const char *);
cst_voice *register_cmu_us_awb(const char *);
cst_voice *register_cmu_us_kal16(const char *);
}

#include "speechface/error.h"
#include "speechface/stats/cluster.h"

namespace speechface {
namespace corpus {

const std::vector<std::string> &training_sentences() {
  static const std::vector<std::string> s = {
      "The quick brown fox jumps over the lazy dog.",
      "Peter Piper picked a peck of pickled peppers.",
      "She sells sea shells by the sea shore.",
      "We were away a year ago, while you were well.",
      "Five wives have very fine fur coats.",
      "Think of three thousand things that throb.",
      "Bobby bought a big blue balloon for Mom.",
      "Judge the church choir by its cheerful voice.",
      "How now brown cow, you look so cool.",
      "A large room at the top of the house is a lovely place to sleep.",
      "My mother made marmalade from ripe oranges.",
      "The yellow lorry rolled along the wet road.",
      "Kick the old grey cat gently out of the kitchen.",
      "Why would you choose the zoo on a hot Tuesday?",
      "Please open your mouth wide and say ah.",
      "Every evening we eat cheese and peas.",
  };
  return s;
}

const std::vector<std::string> &heldout_sentences() {
  static const std::vector<std::string> s = {
      "Glue the sheet to the dark blue background.",
      "The birch canoe slid on the smooth planks.",
      "Rice is often served in round bowls.",
      "Four hours of steady work faced us.",
      "The boy was there when the sun rose.",
      "A pot of tea helps to pass the evening.",
      "Smoky fires lack flame and heat.",
      "The soft cushion broke the man's fall.",
  };
  return s;
}

const std::vector<std::string> &validation_sentences() {
  static const std::vector<std::string> s = {
      "Bring me the big brown jug from the shelf.",
      "Oh, you should move the wheel a little to the left.",
      "Fresh thick milk is sold at the farm gate.",
      "Which way is the shortest path to the bridge?",
      "My aunt keeps seven sheep and a noisy goat.",
      "Pour the warm water slowly over the leaves.",
  };
  return s;
}

const std::vector<Voice> &validation_voices() {
  static const std::vector<Voice> v = {
      {"en-us", "US English, male (training voice)"},
      {"en-us+f5", "US English, female"},
      {"en+m6", "British English, male variant"},
      {"en+f1", "British English, female"},
  };
  return v;
}

const std::vector<Voice> &voices() {
  static const std::vector<Voice> v = {
      {"en-us", "US English, male (training voice)"},
      {"en-us+f3", "US English, female"},
      {"en", "British English, male"},
      {"en+f4", "British English, female"},
      {"en-us+m3", "US English, male variant"},
  };
  return v;
}

bool Corpus::silent(int n, double margin) const {
  const double t = double(n) * options.fps_d / options.fps_n;
  for (const Phone &p : phones) {
    if (p.pause) continue;
    if (t > p.start - margin && t < p.end + margin) return false;
  }
  return true;
}

// --- espeak-ng --------------------------------------------------------------

namespace {

struct SynthOut {
  std::vector<short> pcm;
  std::vector<std::pair<std::string, long>> events;  // phoneme, sample
};
SynthOut *g_out = nullptr;

int synth_cb(short *wav, int n, espeak_EVENT *ev) {
  if (wav && n > 0) g_out->pcm.insert(g_out->pcm.end(), wav, wav + n);
  for (; ev && ev->type != espeakEVENT_LIST_TERMINATED; ++ev)
    if (ev->type == espeakEVENT_PHONEME) {
      char name[9] = {0};
      std::memcpy(name, ev->id.string, 8);
      g_out->events.emplace_back(name, long(ev->sample));
    }
  return 0;
}

bool write_all(int fd, const void *p, size_t n) {
  const char *c = static_cast<const char *>(p);
  while (n > 0) {
    const ssize_t w = ::write(fd, c, n);
    if (w <= 0) { if (w < 0 && errno == EINTR) continue; return false; }
    c += w; n -= size_t(w);
  }
  return true;
}

bool read_all(int fd, void *p, size_t n) {
  char *c = static_cast<char *>(p);
  while (n > 0) {
    const ssize_t r = ::read(fd, c, n);
    if (r <= 0) { if (r < 0 && errno == EINTR) continue; return false; }
    c += r; n -= size_t(r);
  }
  return true;
}

// flite speaks with the CMU phone set; the face's visemes are keyed by
// espeak-ng's mnemonics (target_of below).
std::string espeak_name(const std::string &cmu) {
  static const std::pair<const char *, const char *> table[] = {
      {"aa", "A:"}, {"ae", "a"},  {"ah", "V"},  {"ao", "O:"}, {"aw", "aU"}, {"ax", "@"}, {"ay", "aI"},
      {"b", "b"},   {"ch", "tS"}, {"d", "d"},   {"dh", "D"},  {"eh", "E"},  {"er", "3:"}, {"ey", "eI"},
      {"f", "f"},   {"g", "g"},   {"hh", "h"},  {"ih", "I"},  {"iy", "i:"}, {"jh", "dZ"}, {"k", "k"},
      {"l", "l"},   {"m", "m"},   {"n", "n"},   {"ng", "N"},  {"ow", "oU"}, {"oy", "OI"}, {"p", "p"},
      {"r", "r"},   {"s", "s"},   {"sh", "S"},  {"t", "t"},   {"th", "T"},  {"uh", "U"},  {"uw", "u:"},
      {"v", "v"},   {"w", "w"},   {"y", "j"},   {"z", "z"},   {"zh", "Z"},  {"pau", "_"}, {"h#", "_"}};
  for (const auto &e : table)
    if (cmu == e.first) return e.second;
  return cmu;
}

constexpr const char *kFlitePrefix = "flite:";
bool is_flite(const std::string &voice) { return voice.rfind(kFlitePrefix, 0) == 0; }

// flite's voices by name, each with the function its library registers it by.
struct FliteVoice {
  const char *name;
  cst_voice *(*reg)(const char *);
};
constexpr FliteVoice kFliteVoices[] = {
    {"slt", register_cmu_us_slt}, {"rms", register_cmu_us_rms}, {"awb", register_cmu_us_awb},
    {"kal16", register_cmu_us_kal16}};

// "flite:slt, flite:rms, flite:awb or flite:kal16", for error messages.
std::string flite_voice_names() {
  std::string s;
  const size_t n = std::size(kFliteVoices);
  for (size_t i = 0; i < n; ++i)
    s += (i == 0 ? "" : i + 1 == n ? " or " : ", ") + std::string(kFlitePrefix) + kFliteVoices[i].name;
  return s;
}

// flite's voice "flite:NAME", registered; null for an unknown name.
cst_voice *flite_voice(const std::string &voice) {
  flite_init();
  const std::string n = voice.substr(std::strlen(kFlitePrefix));
  for (const FliteVoice &v : kFliteVoices)
    if (n == v.name) return v.reg(nullptr);
  return nullptr;
}

// One sentence from flite: 0 ok, 2 synthesis error.
int32_t flite_speak(cst_voice *v, const std::string &text, SynthOut &out, int32_t &rate) {
  cst_utterance *u = flite_synth_text(text.c_str(), v);
  if (!u) return 2;
  const cst_wave *w = utt_wave(u);
  if (!w || w->num_samples <= 0) { delete_utterance(u); return 2; }
  rate = w->sample_rate;
  out.pcm.assign(w->samples, w->samples + w->num_samples);
  float start = 0;
  for (const cst_item *s = relation_head(utt_relation(u, "Segment")); s; s = item_next(s)) {
    const float end = item_feat_float(s, "end");
    out.events.emplace_back(espeak_name(item_feat_string(s, "name")), long(std::lround(start * rate)));
    start = end;
  }
  delete_utterance(u);
  return 0;
}

// --- festival ---------------------------------------------------------------
// festival's voices (Debian: festival and a festvox-* package) are run as the
// festival program: it has no library in Debian that a C++ program can link
// without its whole Scheme interpreter. One festival process speaks every
// sentence of a corpus into a private temporary directory, each as a RIFF
// wave and its segment times (the CMU phone set of festival's US English
// voices, renamed to espeak-ng's like flite's).

constexpr const char *kFestivalPrefix = "festival:";
bool is_festival(const std::string &voice) { return voice.rfind(kFestivalPrefix, 0) == 0; }

// A festival voice's name is a Scheme symbol made of these characters only.
bool festival_name_ok(const std::string &name) {
  if (name.empty() || name.size() > 64) return false;
  for (char ch : name)
    if (!((ch >= 'a' && ch <= 'z') || (ch >= '0' && ch <= '9') || ch == '_')) return false;
  return true;
}

// The festival voices installed, "festival:NAME, ..." (voices live in
// /usr/share/festival/voices/LANGUAGE/NAME), for error messages.
std::string festival_voice_names() {
  std::vector<std::string> names;
  const std::string root = "/usr/share/festival/voices";
  if (DIR *d = ::opendir(root.c_str())) {
    while (const dirent *e = ::readdir(d)) {
      if (e->d_name[0] == '.') continue;
      if (DIR *l = ::opendir((root + "/" + e->d_name).c_str())) {
        while (const dirent *v = ::readdir(l))  // not the shared files, e.g. finnish/suopuhe.common
          if (festival_name_ok(v->d_name)) names.push_back(std::string(kFestivalPrefix) + v->d_name);
        ::closedir(l);
      }
    }
    ::closedir(d);
  }
  std::sort(names.begin(), names.end());
  std::string s;
  for (size_t i = 0; i < names.size(); ++i) s += (i ? ", " : "") + names[i];
  return names.empty() ? "none installed" : "installed: " + s;
}

// Runs festival on every text of the corpus, into dir/N.wav and dir/N.segs.
// 0 ok, 1 unknown voice, 4 festival missing, 2 any other failure.
int32_t festival_run(const std::string &voice, const std::vector<std::string> &texts, const std::string &dir) {
  const std::string name = voice.substr(std::strlen(kFestivalPrefix));
  if (!festival_name_ok(name)) return 1;
  const std::string script = dir + "/speak.scm";
  {
    std::ofstream f(script);
    f << "(voice_" << name << ")\n";
    for (size_t i = 0; i < texts.size(); ++i) {
      std::string q;
      for (char ch : texts[i]) {
        if (ch == '"' || ch == '\\') q += '\\';
        q += ch;
      }
      f << "(set! u (utt.synth (Utterance Text \"" << q << "\")))\n"
        << "(utt.save.wave u \"" << dir << "/" << i << ".wav\" 'riff)\n"
        << "(utt.save.segs u \"" << dir << "/" << i << ".segs\")\n";
    }
    if (!f) return 2;
  }
  const std::string log = dir + "/festival.log";
  const pid_t pid = ::fork();
  if (pid < 0) return 2;
  if (pid == 0) {
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (fd >= 0) { ::dup2(fd, 1); ::dup2(fd, 2); ::close(fd); }
    ::execlp("festival", "festival", "--batch", script.c_str(), static_cast<char *>(nullptr));
    ::_exit(127);
  }
  int st = 0;
  while (::waitpid(pid, &st, 0) < 0 && errno == EINTR) {}
  if (WIFEXITED(st) && WEXITSTATUS(st) == 127) return 4;
  if (WIFEXITED(st) && WEXITSTATUS(st) == 0) return 0;
  std::ifstream l(log);
  const std::string text((std::istreambuf_iterator<char>(l)), std::istreambuf_iterator<char>());
  return text.find("unbound variable : voice_" + name) != std::string::npos ? 1 : 2;
}

// One sentence festival spoke: the samples of N.wav (16-bit mono RIFF) and
// the phones of N.segs ("end 100 name" lines after a "#" line). 0 ok, 2 not.
int32_t festival_read(const std::string &dir, size_t i, SynthOut &out, int32_t &rate) {
  std::ifstream w(dir + "/" + std::to_string(i) + ".wav", std::ios::binary);
  const std::vector<unsigned char> b((std::istreambuf_iterator<char>(w)), std::istreambuf_iterator<char>());
  auto u16 = [&](size_t o) { return uint32_t(b[o]) | uint32_t(b[o + 1]) << 8; };
  auto u32 = [&](size_t o) { return u16(o) | u16(o + 2) << 16; };
  if (b.size() < 12 || std::memcmp(b.data(), "RIFF", 4) != 0 || std::memcmp(&b[8], "WAVE", 4) != 0) return 2;
  rate = 0;
  bool pcm16 = false;
  for (size_t o = 12; o + 8 <= b.size();) {
    const size_t len = u32(o + 4);
    if (std::memcmp(&b[o], "fmt ", 4) == 0 && len >= 16 && o + 24 <= b.size()) {
      pcm16 = u16(o + 8) == 1 && u16(o + 10) == 1 && u16(o + 22) == 16;
      rate = int32_t(u32(o + 12));
    } else if (std::memcmp(&b[o], "data", 4) == 0) {
      const size_t n = std::min(len, b.size() - o - 8) / 2;
      out.pcm.resize(n);
      std::memcpy(out.pcm.data(), &b[o + 8], n * 2);  // little-endian, as the host
      break;
    }
    o += 8 + len + (len & 1);
  }
  if (!pcm16 || rate <= 0 || out.pcm.empty()) return 2;
  std::ifstream sg(dir + "/" + std::to_string(i) + ".segs");
  std::string line;
  bool body = false;
  double start = 0;
  while (std::getline(sg, line)) {
    if (!body) { body = !line.empty() && line[0] == '#'; continue; }
    double end = 0;
    int colour = 0;
    char ph[16] = {0};
    if (std::sscanf(line.c_str(), "%lf %d %15s", &end, &colour, ph) != 3) continue;
    out.events.emplace_back(espeak_name(ph), long(std::lround(start * rate)));
    start = end;
  }
  return out.events.empty() ? 2 : 0;
}

// A private temporary directory, removed with what is in it.
struct TempDir {
  std::string path;
  explicit TempDir(bool make) {
    if (!make) return;
    const char *t = std::getenv("TMPDIR");
    std::string tmpl = std::string(t && *t ? t : "/tmp") + "/speechface-festival-XXXXXX";
    if (::mkdtemp(tmpl.data())) path = tmpl;
  }
  ~TempDir() { remove(); }
  void remove() {
    if (path.empty()) return;
    if (DIR *d = ::opendir(path.c_str())) {
      while (const dirent *e = ::readdir(d))
        if (e->d_name[0] != '.') ::unlink((path + "/" + e->d_name).c_str());
      ::closedir(d);
    }
    ::rmdir(path.c_str());
    path.clear();
  }
};

// espeak-ng keeps synthesis state from one utterance to the next (the same
// sentence comes out a few samples longer or shorter the second time), so a
// corpus is spoken by a fresh espeak-ng in a child process: the same options
// give the same audio in any process, whatever was spoken before.
// Wire format per sentence: i32 status (0 ok, 1 unknown voice, 2 synth error,
// 3 espeak-ng cannot initialise, 4 festival missing),
// i32 rate, u64 n samples, samples, u64 n events, {u8 len, name, i64 sample}.
std::vector<SynthOut> speak_all(const std::string &voice, const std::vector<std::string> &texts, int &rate) {
  int fds[2];
  if (::pipe(fds) != 0) throw Error("corpus: cannot create a pipe for espeak-ng");
  const pid_t pid = ::fork();
  if (pid < 0) { ::close(fds[0]); ::close(fds[1]); throw Error("corpus: cannot fork for espeak-ng"); }
  if (pid == 0) {
    ::close(fds[0]);
    const bool flite = is_flite(voice), festival = is_festival(voice);
    cst_voice *fv = flite ? flite_voice(voice) : nullptr;
    int r = 0;
    TempDir fdir(festival);
    int32_t fstatus = 0;
    if (festival) fstatus = fdir.path.empty() ? 2 : festival_run(voice, texts, fdir.path);
    if (!flite && !festival) {
      r = espeak_Initialize(AUDIO_OUTPUT_SYNCHRONOUS, 0, nullptr,
                            espeakINITIALIZE_PHONEME_EVENTS | espeakINITIALIZE_DONT_EXIT);
      espeak_SetSynthCallback(synth_cb);
    }
    for (const std::string &text : texts) {
      SynthOut out;
      g_out = &out;
      int32_t status = 0;
      if (festival) status = fstatus != 0 ? fstatus : festival_read(fdir.path, size_t(&text - texts.data()), out, r);
      else if (flite) status = fv ? flite_speak(fv, text, out, r) : 1;
      else if (r <= 0) status = 3;
      else if (espeak_SetVoiceByName(voice.c_str()) != EE_OK) status = 1;
      else if (espeak_Synth(text.c_str(), text.size() + 1, 0, POS_CHARACTER, 0, espeakCHARS_UTF8, nullptr, nullptr) != EE_OK)
        status = 2;
      else
        espeak_Synchronize();
      const int32_t rr = r;
      const uint64_t ns = out.pcm.size(), ne = out.events.size();
      bool ok = write_all(fds[1], &status, 4) && write_all(fds[1], &rr, 4) && write_all(fds[1], &ns, 8) &&
                write_all(fds[1], out.pcm.data(), ns * sizeof(short)) && write_all(fds[1], &ne, 8);
      for (const auto &e : out.events) {
        const uint8_t len = uint8_t(std::min<size_t>(8, e.first.size()));
        const int64_t smp = e.second;
        ok = ok && write_all(fds[1], &len, 1) && write_all(fds[1], e.first.data(), len) && write_all(fds[1], &smp, 8);
      }
      if (!ok || status != 0) break;
    }
    ::close(fds[1]);
    fdir.remove();  // _exit runs no destructors
    ::_exit(0);
  }
  ::close(fds[1]);
  std::vector<SynthOut> outs;
  std::string error;
  const bool flite = is_flite(voice), festival = is_festival(voice);
  const std::string engine = festival ? "festival" : flite ? "flite" : "espeak-ng";
  for (const std::string &text : texts) {
    int32_t status = 0, r = 0;
    uint64_t ns = 0, ne = 0;
    if (!read_all(fds[0], &status, 4) || !read_all(fds[0], &r, 4)) { error = engine + " stopped unexpectedly"; break; }
    if (status == 3) { error = "espeak-ng could not initialise (is espeak-ng-data installed?)"; break; }
    if (status == 4) { error = "festival is not installed (Debian: festival, and a voice such as festvox-kdlpc16k)"; break; }
    if (status == 1) {
      error = festival ? "festival: unknown voice '" + voice + "' (" + festival_voice_names() + ")"
              : flite  ? "flite: unknown voice '" + voice + "' (" + flite_voice_names() + ")"
                       : "espeak-ng: unknown voice '" + voice + "'";
      break;
    }
    if (status == 2) { error = engine + " could not speak: " + text; break; }
    rate = r;
    SynthOut o;
    if (!read_all(fds[0], &ns, 8) || ns > (uint64_t(1) << 32)) { error = engine + " output unreadable"; break; }
    o.pcm.resize(ns);
    if (!read_all(fds[0], o.pcm.data(), ns * sizeof(short)) || !read_all(fds[0], &ne, 8) || ne > 1000000) {
      error = engine + " output unreadable"; break;
    }
    for (uint64_t k = 0; k < ne; ++k) {
      uint8_t len = 0;
      char name[9] = {0};
      int64_t smp = 0;
      if (!read_all(fds[0], &len, 1) || len > 8 || !read_all(fds[0], name, len) || !read_all(fds[0], &smp, 8)) {
        error = engine + " output unreadable"; break;
      }
      o.events.emplace_back(std::string(name, len), long(smp));
    }
    if (!error.empty()) break;
    outs.push_back(std::move(o));
  }
  ::close(fds[0]);
  int st = 0;
  ::waitpid(pid, &st, 0);
  if (!error.empty()) throw Error(error);
  return outs;
}

}  // namespace

namespace {

// --- Visemes and coarticulation ---------------------------------------------

struct Target {
  double jaw, spread, upper, teeth, tongue;
  double tuck, closure;  // applied as bumps inside the segment
  double alpha;          // dominance
};

std::string base_name(const std::string &n) {
  std::string b;
  for (char c : n)
    if (!(c >= '0' && c <= '9') && c != '\'' && c != ',') b += c;
  return b;
}

Target target_of(const std::string &name, double part /* 0 first half, 1 second half (diphthongs) */) {
  const std::string n = base_name(name);
  auto V = [](double jaw, double spread, double upper = 0.1, double teeth = 0.3) {
    return Target{jaw, spread, upper, teeth, 0, 0, 0, 1.0};
  };
  auto C = [](double jaw, double spread, double alpha, double teeth = 0.2, double tongue = 0, double tuck = 0,
              double closure = 0) { return Target{jaw, spread, 0.05, teeth, tongue, tuck, closure, alpha}; };
  // Diphthongs: first and second targets.
  if (n == "aI") return part < 0.5 ? V(0.75, 0.35) : V(0.3, 0.6);
  if (n == "aU") return part < 0.5 ? V(0.75, 0.3) : V(0.3, -0.8);
  if (n == "eI") return part < 0.5 ? V(0.45, 0.5) : V(0.25, 0.65);
  if (n == "oU" || n == "@U") return part < 0.5 ? V(0.5, -0.5) : V(0.3, -0.85);
  if (n == "OI") return part < 0.5 ? V(0.6, -0.5) : V(0.3, 0.6);
  if (n == "e@" || n == "eə") return part < 0.5 ? V(0.5, 0.4) : V(0.4, 0.0);
  if (n == "I@" || n == "i@") return part < 0.5 ? V(0.3, 0.6) : V(0.4, 0.0);
  if (n == "U@") return part < 0.5 ? V(0.3, -0.6) : V(0.4, 0.0);
  if (n == "aI@") return part < 0.5 ? V(0.75, 0.3) : V(0.4, 0.0);
  // Vowels.
  if (n == "i:" || n == "i") return V(0.22, 0.85, 0.1, 0.6);
  if (n == "I" || n == "I#" || n == "y") return V(0.3, 0.55, 0.1, 0.5);
  if (n == "e" || n == "E") return V(0.45, 0.5, 0.1, 0.5);
  if (n == "a" || n == "{" || n == "aa") return V(0.75, 0.4, 0.15, 0.4);
  if (n == "A:" || n == "A" || n == "A@" || n == "0") return V(0.85, 0.1, 0.15, 0.3);
  if (n == "O:" || n == "O" || n == "O@") return V(0.62, -0.55, 0.1, 0.2);
  if (n == "o" || n == "o:") return V(0.5, -0.7, 0.1, 0.2);
  if (n == "u:" || n == "u") return V(0.28, -0.95, 0.05, 0.1);
  if (n == "U") return V(0.32, -0.6, 0.05, 0.15);
  if (n == "V" || n == "3" || n == "3:" || n == "@" || n == "@2" || n == "@5" || n == "a#" || n == "@L")
    return V(0.42, 0.05, 0.1, 0.3);
  // Consonants.
  if (n == "p" || n == "b" || n == "m") return C(0.12, 0.0, 2.0, 0.0, 0, 0, 1.0);
  if (n == "f" || n == "v") return C(0.16, 0.2, 1.6, 0.8, 0, 1.0, 0);
  if (n == "T" || n == "D") return C(0.22, 0.2, 1.2, 0.7, 1.0);
  if (n == "s" || n == "z") return C(0.12, 0.5, 1.3, 1.0);
  if (n == "S" || n == "Z" || n == "tS" || n == "dZ") return C(0.16, -0.65, 1.4, 0.9);
  if (n == "t" || n == "d" || n == "n" || n == "t#" || n == "d#") return C(0.2, 0.2, 0.7, 0.6);
  if (n == "l" || n == "L") return C(0.28, 0.15, 0.6, 0.5, 0.6);
  if (n == "k" || n == "g" || n == "N" || n == "x") return C(0.3, 0.1, 0.5, 0.4);
  if (n == "r" || n == "r-" || n == "R") return C(0.22, -0.45, 0.8, 0.3);
  if (n == "w" || n == "W") return C(0.15, -1.0, 1.5, 0.0);
  if (n == "j") return C(0.2, 0.5, 0.8, 0.5);
  if (n == "h") return C(0.4, 0.0, 0.2, 0.3);
  if (n == "?") return C(0.2, 0.0, 0.3, 0.2);
  return C(0.3, 0.0, 0.5, 0.3);  // unknown: neutral, weak
}

double smoothstep(double e0, double e1, double x) {
  const double t = std::min(1.0, std::max(0.0, (x - e0) / (e1 - e0)));
  return t * t * (3 - 2 * t);
}

FaceState articulate(const std::vector<Phone> &phones, double t) {
  // Cohen-Massaro dominance blending: each segment pulls each parameter toward
  // its target with a dominance that decays exponentially with the distance
  // from the segment (a plateau inside it). Pauses pull toward the rest pose.
  const double theta = 1.0 / 0.055;
  double wsum = 0, jaw = 0, spread = 0, upper = 0, teeth = 0, tongue = 0;
  double closure = 0, tuck = 0;
  for (const Phone &p : phones) {
    if (p.end < t - 0.5 || p.start > t + 0.5) continue;
    const double dur = std::max(1e-3, p.end - p.start);
    const double c = 0.5 * (p.start + p.end);
    const double dist = std::max(0.0, std::abs(t - c) - 0.3 * dur);
    if (p.pause) {
      // Rest: lips closed and relaxed. Its dominance grows with the pause's length.
      const double a = 2.5 * std::min(1.0, dur / 0.15);
      const double w = a * std::exp(-theta * 1.3 * dist);
      wsum += w;
      jaw += w * 0.0; spread += w * 0.0; upper += 0; teeth += 0; tongue += 0;
      continue;
    }
    const double part = (t - p.start) / dur;
    const Target tg = target_of(p.name, part);
    const double w = tg.alpha * std::exp(-theta * dist);
    wsum += w;
    jaw += w * tg.jaw; spread += w * tg.spread; upper += w * tg.upper; teeth += w * tg.teeth;
    tongue += w * tg.tongue;
    // Closure and tuck are critical gestures: reached inside the segment, with
    // a 35 ms ramp on either side.
    const double ramp = 0.035;
    const double bump = smoothstep(p.start - ramp, p.start + 0.25 * dur, t) *
                        (1.0 - smoothstep(p.end - 0.25 * dur, p.end + ramp, t));
    closure = std::max(closure, tg.closure * bump);
    tuck = std::max(tuck, tg.tuck * bump);
  }
  FaceState s;
  if (wsum > 1e-9) {
    s.jaw = jaw / wsum; s.spread = spread / wsum; s.upper = upper / wsum; s.teeth = teeth / wsum;
    s.tongue = tongue / wsum;
  }
  s.closure = closure;
  s.tuck = tuck;
  return s;
}

}  // namespace

// --- Landmarks ---------------------------------------------------------------

Eigen::VectorXd face_landmarks(const FaceState &s, int width, int height, double eye_px) {
  Eigen::VectorXd p(136);
  auto set = [&](int i, double x, double y) { p(2 * i) = x; p(2 * i + 1) = y; };
  const double drop = 0.36 * s.jaw;  // chin drop, eye-corner units
  // Jaw 0-16.
  for (int i = 0; i <= 16; ++i) {
    const double th = M_PI * i / 16.0;
    const double sn = std::sin(th), cs = std::cos(th);
    const double w = sn * sn * (i >= 3 && i <= 13 ? 1.0 : 0.6);
    // A superellipse: a rounded chin, not a pointed one.
    const double x = -0.86 * (cs < 0 ? -1 : 1) * std::pow(std::abs(cs), 0.85) * (1.0 - 0.04 * s.jaw * w);
    const double y = 0.05 + 1.22 * std::pow(sn, 1.35) + drop * w;
    set(i, x, y);
  }
  // Brows 17-26.
  for (int k = 0; k < 5; ++k) {
    const double x = -0.63 + 0.12 * k;
    const double y = -0.29 - 0.075 * std::sin(M_PI * (k + 0.7) / 5.4);
    set(17 + k, x, y);
    set(26 - k, -x, y);
  }
  // Nose 27-35.
  set(27, 0, 0.02); set(28, 0, 0.20); set(29, 0, 0.38); set(30, 0, 0.55);
  set(31, -0.16, 0.64); set(32, -0.08, 0.67); set(33, 0, 0.685); set(34, 0.08, 0.67); set(35, 0.16, 0.64);
  // Eyes 36-47 (blink lowers the upper lid onto the lower one).
  const double b = std::min(1.0, std::max(0.0, s.blink)) * 0.92;
  const double up = -0.068, lo = 0.046;
  const double lid = up + (lo - 0.004 - up) * b;
  set(36, -0.50, 0); set(37, -0.40, lid); set(38, -0.28, lid); set(39, -0.18, 0.0); set(40, -0.28, lo); set(41, -0.40, lo);
  set(42, 0.18, 0.0); set(43, 0.28, lid); set(44, 0.40, lid); set(45, 0.50, 0); set(46, 0.40, lo); set(47, 0.28, lo);
  // Mouth 48-67.
  const double y0 = 0.90 + 0.18 * drop;
  const double hw = 0.31 * (1.0 + 0.16 * s.spread) * (1.0 - 0.05 * s.jaw);
  const double round = std::max(0.0, -s.spread);
  const double tu = 0.080 * (1.0 + 0.35 * round);
  const double tl = 0.105 * (1.0 + 0.25 * round) * (1.0 - 0.3 * s.tuck);
  double gap = (0.80 * drop + 0.012 * s.upper + 0.05 * round * s.jaw) * (1.0 - s.closure);
  gap *= (1.0 - 0.85 * s.tuck);
  const double yui = y0 - 0.22 * gap - 0.012 * s.upper;  // upper inner lip at the centre
  const double yli = yui + gap;                          // lower inner lip at the centre
  // Opening profile across the width: rounder when rounded.
  auto prof = [&](double f) { return std::pow(std::max(0.0, 1.0 - f * f), 0.6 - 0.3 * round); };
  set(48, -hw, y0); set(54, hw, y0);
  set(60, -0.88 * hw, y0); set(64, 0.88 * hw, y0);
  const double f4 = 0.45;
  set(61, -f4 * hw, y0 + (yui - y0) * prof(f4)); set(62, 0, yui); set(63, f4 * hw, y0 + (yui - y0) * prof(f4));
  set(67, -f4 * hw, y0 + (yli - y0) * prof(f4)); set(66, 0, yli); set(65, f4 * hw, y0 + (yli - y0) * prof(f4));
  const double yu61 = p(2 * 61 + 1), yl67 = p(2 * 67 + 1);
  set(49, -0.62 * hw, yu61 - 0.85 * tu); set(50, -0.24 * hw, yui - 1.08 * tu); set(51, 0, yui - 0.92 * tu);
  set(53, 0.62 * hw, yu61 - 0.85 * tu); set(52, 0.24 * hw, yui - 1.08 * tu);
  set(59, -0.62 * hw, yl67 + 0.8 * tl); set(58, -0.26 * hw, yli + 0.98 * tl); set(57, 0, yli + 1.02 * tl);
  set(55, 0.62 * hw, yl67 + 0.8 * tl); set(56, 0.26 * hw, yli + 0.98 * tl);
  // Pose: eye midpoint at (W/2, 0.40 H), eye_px pixels per unit.
  const double sc = eye_px * s.scale, cr = std::cos(s.rot), sr = std::sin(s.rot);
  const double cx = 0.5 * width + s.tx, cy = 0.40 * height + s.ty;
  for (int i = 0; i < 68; ++i) {
    const double x = p(2 * i), y = p(2 * i + 1);
    p(2 * i) = cx + sc * (cr * x - sr * y);
    p(2 * i + 1) = cy + sc * (sr * x + cr * y);
  }
  return p;
}

// --- The corpus ----------------------------------------------------------------

Corpus make_corpus(const CorpusOptions &opt) {
  Corpus c;
  c.options = opt;
  if (opt.sentences.empty()) throw Error("corpus: no sentences");
  if (opt.width < 64 || opt.height < 64) throw Error("corpus: frame size too small");
  Rng rng(opt.seed);
  {
    int rate = 0;
    // "VOICE*F": the voice's audio played F times as fast (speed perturbation:
    // pitch, formants and tempo all scaled by F, the phone times with them),
    // another vocal tract from the same synthesiser.
    std::string voice = opt.voice;
    double speed = 1.0;
    if (const size_t star = voice.rfind('*'); star != std::string::npos) {
      char *end = nullptr;
      const std::string f = voice.substr(star + 1);
      speed = std::strtod(f.c_str(), &end);
      if (f.empty() || !end || *end || !(speed >= 0.7 && speed <= 1.4))
        throw Error("corpus: voice '" + opt.voice + "': the speed after '*' must be a number in [0.7, 1.4]");
      voice.resize(star);
    }
    const std::vector<SynthOut> spoken = speak_all(voice, opt.sentences, rate);
    c.sample_rate = int(std::lround(rate * speed));
    auto silence = [&](double sec) {
      const double t0 = c.duration();
      c.audio.insert(c.audio.end(), size_t(std::lround(sec * c.sample_rate)), 0.0f);
      c.phones.push_back({"_", t0, c.duration(), true});
    };
    silence(opt.lead_s);
    for (size_t i = 0; i < opt.sentences.size(); ++i) {
      const SynthOut &so = spoken[i];
      const double t0 = c.duration();
      const size_t base = c.audio.size();
      for (short v : so.pcm) c.audio.push_back(float(v) / 32768.0f);
      for (size_t k = 0; k < so.events.size(); ++k) {
        const std::string &nm = so.events[k].first;
        const double st = t0 + double(so.events[k].second) / c.sample_rate;
        const double en = k + 1 < so.events.size() ? t0 + double(so.events[k + 1].second) / c.sample_rate
                                                   : t0 + double(so.pcm.size()) / c.sample_rate;
        if (en <= st) continue;
        const bool pause = !nm.empty() && nm[0] == '_';
        c.phones.push_back({nm, st, en, pause});
      }
      (void)base;
      if (i + 1 < opt.sentences.size()) silence(0.35 + 0.5 * rng.uniform());
    }
    silence(opt.tail_s);
  }
  // Phones from espeak start a little after the audio; fill any hole with a pause.
  std::sort(c.phones.begin(), c.phones.end(), [](const Phone &a, const Phone &b) { return a.start < b.start; });
  // Blinks and head motion.
  std::vector<double> blinks;
  for (double t = 1.0 + 2.0 * rng.uniform(); t < c.duration(); t += 2.0 + 3.0 * rng.uniform()) blinks.push_back(t);
  double ph[5];
  for (double &v : ph) v = 2 * M_PI * rng.uniform();
  const int nframes = int(std::ceil(c.duration() * opt.fps_n / opt.fps_d - 1e-9));
  c.states.resize(size_t(nframes));
  c.shapes.resize(size_t(nframes));
  for (int n = 0; n < nframes; ++n) {
    const double t = double(n) * opt.fps_d / opt.fps_n;
    FaceState s = articulate(c.phones, t);
    for (double tb : blinks) {
      const double d = t - tb;
      if (d < 0 || d > 0.16) continue;
      s.blink = d < 0.06 ? d / 0.06 : d < 0.09 ? 1.0 : 1.0 - (d - 0.09) / 0.07;
    }
    // Slight head motion: up to about 0.8 degrees, 1 px and 0.3 % in scale.
    s.rot = 0.010 * std::sin(2 * M_PI * 0.13 * t + ph[0]) + 0.004 * std::sin(2 * M_PI * 0.31 * t + ph[1]);
    s.tx = 1.0 * std::sin(2 * M_PI * 0.09 * t + ph[2]);
    s.ty = 0.7 * std::sin(2 * M_PI * 0.17 * t + ph[3]);
    s.scale = 1.0 + 0.003 * std::sin(2 * M_PI * 0.07 * t + ph[4]);
    c.states[size_t(n)] = s;
    c.shapes[size_t(n)] = face_landmarks(s, opt.width, opt.height, opt.eye_px);
  }
  return c;
}

void write_wav(const std::string &path, const std::vector<float> &audio, int rate) {
  std::ofstream f(path, std::ios::binary);
  if (!f) throw Error(path + ": cannot open for writing");
  auto u32 = [&](uint32_t v) { f.put(char(v)); f.put(char(v >> 8)); f.put(char(v >> 16)); f.put(char(v >> 24)); };
  auto u16 = [&](uint16_t v) { f.put(char(v)); f.put(char(v >> 8)); };
  const uint32_t bytes = uint32_t(audio.size() * 2);
  f.write("RIFF", 4); u32(36 + bytes); f.write("WAVE", 4);
  f.write("fmt ", 4); u32(16); u16(1); u16(1); u32(uint32_t(rate)); u32(uint32_t(rate) * 2); u16(2); u16(16);
  f.write("data", 4); u32(bytes);
  for (float v : audio) {
    const int s = int(std::lround(std::max(-1.0f, std::min(1.0f, v)) * 32767.0f));
    u16(uint16_t(int16_t(s)));
  }
  if (!f) throw Error(path + ": write failed");
}

}  // namespace corpus
}  // namespace speechface
