// The *.sfm model file. Layout (all little-endian), see docs/model-format.md:
//   "SPEECHFM" | u32 version | u64 total file length | u32 section count |
//   sections: char tag[4] | u64 payload length | payload |
//   u32 CRC-32 (IEEE) of every preceding byte.
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <limits>

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "speechface/error.h"
#include "speechface/model/model.h"

namespace speechface {

static const char kMagic[8] = {'S', 'P', 'E', 'E', 'C', 'H', 'F', 'M'};
// Version 2 (2026-12-25) stores each node's texture basis P_g in half
// precision; version 1 (every model before it) as f32. Both are read.
static const uint32_t kVersion = 2;
// The kept frames' textures (FRMS) are stored as JPEGs of this quality: a
// tenth of their raw size, and nothing a viewer or the sharpness figure sees.
static const int kFrameJpegQuality = 95;

uint32_t crc32(const uint8_t *data, size_t n, uint32_t crc) {
  static uint32_t table[256];
  static bool init = [] {
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    return true;
  }();
  (void)init;
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ data[i]) & 0xFF] ^ (crc >> 8);
  return ~crc;
}

uint16_t float_to_half(float f) {
  uint32_t x;
  std::memcpy(&x, &f, 4);
  const uint16_t sign = uint16_t((x >> 16) & 0x8000u);
  x &= 0x7FFFFFFFu;
  if (x > 0x7F800000u) return uint16_t(sign | 0x7E00u);  // NaN
  if (x >= 0x477FF000u) return uint16_t(sign | 0x7C00u);  // 65520 and up (and inf): inf
  if (x < 0x38800000u) {  // under 2^-14: a subnormal half, or 0
    if (x <= 0x33000000u) return sign;  // 2^-25 and under: 0 (2^-25 itself is a tie, to the even 0)
    const uint32_t e = x >> 23, m = (x & 0x7FFFFFu) | 0x800000u;
    const uint32_t shift = 126u - e, r = m >> shift, rem = m & ((1u << shift) - 1u), half = 1u << (shift - 1u);
    return uint16_t(sign | (r + (rem > half || (rem == half && (r & 1u)))));
  }
  const uint32_t r = (x >> 13) - ((127u - 15u) << 10), rem = x & 0x1FFFu;
  return uint16_t(sign | (r + (rem > 0x1000u || (rem == 0x1000u && (r & 1u)))));  // a carry moves the exponent on
}

float half_to_float(uint16_t h) {
  const uint32_t sign = uint32_t(h & 0x8000u) << 16;
  uint32_t e = (h >> 10) & 0x1Fu, m = h & 0x3FFu, x;
  if (e == 0 && m == 0) {
    x = sign;
  } else if (e == 0) {  // subnormal: m 2^-24
    e = 113;
    while (!(m & 0x400u)) { m <<= 1; --e; }
    x = sign | (e << 23) | ((m & 0x3FFu) << 13);
  } else if (e == 31) {
    x = sign | 0x7F800000u | (m << 13);
  } else {
    x = sign | ((e + 112u) << 23) | (m << 13);
  }
  float f;
  std::memcpy(&f, &x, 4);
  return f;
}

void round_to_half(MatF &m) {
  for (Eigen::Index i = 0; i < m.size(); ++i) m.data()[i] = half_to_float(float_to_half(m.data()[i]));
}

namespace {

class Writer {
public:
  std::vector<uint8_t> b;
  void raw(const void *p, size_t n) { const uint8_t *c = static_cast<const uint8_t *>(p); b.insert(b.end(), c, c + n); }
  void u32(uint32_t v) { uint8_t t[4]; for (int i = 0; i < 4; ++i) t[i] = uint8_t(v >> (8 * i)); raw(t, 4); }
  void u64(uint64_t v) { uint8_t t[8]; for (int i = 0; i < 8; ++i) t[i] = uint8_t(v >> (8 * i)); raw(t, 8); }
  void i32(int32_t v) { u32(uint32_t(v)); }
  void f64(double v) { uint64_t u; std::memcpy(&u, &v, 8); u64(u); }
  void f32(float v) { uint32_t u; std::memcpy(&u, &v, 4); u32(u); }
  void str(const std::string &s) { u32(uint32_t(s.size())); raw(s.data(), s.size()); }
  void vec(const VecF &v) { u64(uint64_t(v.size())); for (Eigen::Index i = 0; i < v.size(); ++i) f32(v(i)); }
  void f16(float v) {
    if (!(std::fabs(v) <= 65504.0f)) throw Error("a texture basis value (" + std::to_string(v) + ") does not fit half precision");
    const uint16_t h = float_to_half(v);
    const uint8_t t[2] = {uint8_t(h), uint8_t(h >> 8)};
    raw(t, 2);
  }
  // half: entries as f16 (the texture bases from format version 2 on), else f32.
  void mat(const MatF &m, bool half = false) {
    u32(uint32_t(m.rows())); u32(uint32_t(m.cols()));
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      for (Eigen::Index r = 0; r < m.rows(); ++r) half ? f16(m(r, c)) : f32(m(r, c));  // column-major
  }
  void pca(const PcaF &p, bool half = false) { vec(p.mean); mat(p.P, half); vec(p.lambda); f64(p.total_variance); }
  void ivec(const std::vector<int> &v) { u64(v.size()); for (int x : v) i32(x); }
  void fvec(const std::vector<float> &v) { u64(v.size()); for (float x : v) f32(x); }
};

class Reader {
public:
  Reader(const uint8_t *p, size_t n, std::string file) : p_(p), left_(n), file_(std::move(file)) {}
  void section(const std::string &s) { sec_ = s; }
  [[noreturn]] void fail(const std::string &what) const {
    throw Error(file_ + ": " + (sec_.empty() ? "" : "section '" + sec_ + "': ") + what);
  }
  void need(uint64_t n, const char *what) {
    if (n > left_)
      fail(std::string(what) + " claims " + std::to_string(n) + " bytes, " + std::to_string(left_) + " left");
  }
  // count elements of `size` bytes each; no overflow for any count (count *
  // size wraps for counts of 2^62 and more).
  void need_n(uint64_t count, uint64_t size, const char *what) {
    if (count > left_ / size)
      fail(std::string(what) + " claims " + std::to_string(count) + " values of " + std::to_string(size) +
           " bytes, " + std::to_string(left_) + " bytes left");
  }
  void need4(uint64_t count, const char *what) { need_n(count, 4, what); }
  void raw(void *dst, size_t n, const char *what) {
    need(n, what);
    if (n) std::memcpy(dst, p_, n);  // dst may be null for n == 0 (an empty vector's data())
    p_ += n; left_ -= n;
  }
  uint32_t u32(const char *what = "value") { uint8_t t[4]; raw(t, 4, what); uint32_t v = 0; for (int i = 0; i < 4; ++i) v |= uint32_t(t[i]) << (8 * i); return v; }
  uint64_t u64(const char *what = "value") { uint8_t t[8]; raw(t, 8, what); uint64_t v = 0; for (int i = 0; i < 8; ++i) v |= uint64_t(t[i]) << (8 * i); return v; }
  int32_t i32(const char *what = "value") { return int32_t(u32(what)); }
  double f64(const char *what = "value") {
    const uint64_t u = u64(what); double v; std::memcpy(&v, &u, 8);
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    return v;
  }
  float f16(const char *what = "value") {
    uint8_t t[2];
    raw(t, 2, what);
    const float v = half_to_float(uint16_t(t[0] | (t[1] << 8)));
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    return v;
  }
  float f32(const char *what = "value") {
    const uint32_t u = u32(what); float v; std::memcpy(&v, &u, 4);
    if (!std::isfinite(v)) fail(std::string(what) + " is not finite");
    return v;
  }
  std::string str(const char *what = "string") {
    const uint32_t n = u32(what);
    need(n, what);
    std::string s(reinterpret_cast<const char *>(p_), n);
    p_ += n; left_ -= n;
    return s;
  }
  VecF vec(const char *what) {
    const uint64_t n = u64(what);
    need4(n, what);
    VecF v(static_cast<Eigen::Index>(n));
    for (uint64_t i = 0; i < n; ++i) v(Eigen::Index(i)) = f32(what);
    return v;
  }
  // half: entries as f16 (the texture bases from format version 2 on), else f32.
  MatF mat(const char *what, bool half = false) {
    const uint64_t r = u32(what), c = u32(what);
    need_n(r * c, half ? 2 : 4, what);
    // An empty matrix takes no bytes, so its other side is not bounded by the
    // file: a 0 x 4e9 one would cost seconds of loops here and after.
    if ((r == 0 || c == 0) && std::max(r, c) > (uint64_t(1) << 24))
      fail(std::string(what) + " claims a " + std::to_string(r) + " x " + std::to_string(c) + " matrix");
    MatF m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c));
    for (uint64_t j = 0; j < c; ++j)
      for (uint64_t i = 0; i < r; ++i) m(Eigen::Index(i), Eigen::Index(j)) = half ? f16(what) : f32(what);
    return m;
  }
  PcaF pca(const char *what, bool half = false) {
    PcaF p;
    p.mean = vec(what); p.P = mat(what, half); p.lambda = vec(what); p.total_variance = f64(what);
    return p;
  }
  std::vector<int> ivec(const char *what) {
    const uint64_t n = u64(what);
    need4(n, what);
    std::vector<int> v(n);
    for (auto &x : v) x = i32(what);
    return v;
  }
  std::vector<float> fvec(const char *what) {
    const uint64_t n = u64(what);
    need4(n, what);
    std::vector<float> v(n);
    for (auto &x : v) x = f32(what);
    return v;
  }
  size_t left() const { return left_; }
  const uint8_t *pos() const { return p_; }
  void skip(size_t n) { need(n, "section"); p_ += n; left_ -= n; }

private:
  const uint8_t *p_;
  size_t left_;
  std::string file_, sec_;
};

// A texture frame's stored part: size, mean-shape vertices, triangles, feather.
void write_frame_geometry(Writer &w, const TextureFrame &f) {
  w.i32(f.width); w.i32(f.height); w.fvec(f.vertices);
  w.u64(f.triangles.size());
  for (const auto &t : f.triangles) { w.i32(t[0]); w.i32(t[1]); w.i32(t[2]); }
  w.f32(f.feather_px);
}

void read_frame_geometry(Reader &s, TextureFrame &f, int max_side) {
  f.width = s.i32(); f.height = s.i32();
  if (f.width < 2 || f.height < 2 || f.width > max_side || f.height > max_side) s.fail("texture frame size out of range");
  f.vertices = s.fvec("vertices");
  const uint64_t nt = s.u64("triangle count");
  s.need_n(nt, 12, "triangle list");
  f.triangles.resize(nt);
  for (auto &tr : f.triangles) { tr[0] = s.i32(); tr[1] = s.i32(); tr[2] = s.i32(); }
  f.feather_px = s.f32();
}

// A kept frame's texture (3 bytes a sample) as a JPEG of its texture frame,
// the pixels outside the mesh at the texture's mean so that the encoder's
// blocks on the border do not ring; and back.
std::vector<uint8_t> encode_frame_texture(const TextureFrame &f, const uint8_t *tex) {
  double mean[3] = {0, 0, 0};
  const size_t n = f.pixels.size();
  for (size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k) mean[k] += tex[3 * i + size_t(k)];
  cv::Mat img(f.height, f.width, CV_8UC3,
              cv::Scalar(mean[2] / double(std::max<size_t>(n, 1)), mean[1] / double(std::max<size_t>(n, 1)),
                         mean[0] / double(std::max<size_t>(n, 1))));
  for (size_t i = 0; i < n; ++i) {
    uint8_t *p = img.data + 3 * size_t(f.pixels[i]);
    p[0] = tex[3 * i + 2]; p[1] = tex[3 * i + 1]; p[2] = tex[3 * i];  // OpenCV's BGR
  }
  std::vector<uint8_t> out;
  cv::imencode(".jpg", img, out, {cv::IMWRITE_JPEG_QUALITY, kFrameJpegQuality});
  return out;
}

bool decode_frame_texture(const TextureFrame &f, const std::vector<uint8_t> &jpg, uint8_t *tex) {
  if (jpg.size() < 4 || jpg[0] != 0xFF || jpg[1] != 0xD8) return false;  // not a JPEG: never handed to other decoders
  cv::Mat img;
  try {
    img = cv::imdecode(jpg, cv::IMREAD_COLOR);
  } catch (const cv::Exception &) {
    return false;
  }
  if (img.empty() || img.cols != f.width || img.rows != f.height || img.type() != CV_8UC3) return false;
  for (size_t i = 0; i < f.pixels.size(); ++i) {
    const uint8_t *p = img.data + 3 * size_t(f.pixels[i]);
    tex[3 * i] = p[2]; tex[3 * i + 1] = p[1]; tex[3 * i + 2] = p[0];
  }
  return true;
}

void write_section(Writer &out, const char tag[4], const Writer &payload) {
  out.raw(tag, 4);
  out.u64(payload.b.size());
  out.raw(payload.b.data(), payload.b.size());
}

}  // namespace

std::vector<uint8_t> serialize_model(const Model &m) { return serialize_model(m, kVersion); }

std::vector<uint8_t> serialize_model(const Model &m, uint32_t version) {
  if (version != 1 && version != kVersion) throw Error("cannot write model format version " + std::to_string(version));
  std::vector<std::pair<std::string, Writer>> secs;
  {
    Writer w;
    w.u32(uint32_t(m.meta.size()));
    for (const auto &kv : m.meta) { w.str(kv.first); w.str(kv.second); }
    secs.emplace_back("META", std::move(w));
  }
  {
    Writer w;
    w.str(m.scheme_name);
    w.i32(m.frame_width); w.i32(m.frame_height); w.i32(m.fps_n); w.i32(m.fps_d);
    w.i32(m.smoothing);
    w.f64(m.pose.a); w.f64(m.pose.b); w.f64(m.pose.tx); w.f64(m.pose.ty);
    secs.emplace_back("HEAD", std::move(w));
  }
  {
    Writer w;
    const FeatureOptions &f = m.speech.features;
    w.i32(f.mfcc.analysis_rate);
    w.f64(f.mfcc.window_s); w.f64(f.mfcc.preemphasis); w.i32(f.mfcc.n_mels); w.f64(f.mfcc.fmin_hz);
    w.f64(f.mfcc.fmax_hz); w.i32(f.mfcc.n_ceps); w.f64(f.mfcc.lifter); w.u32(f.mfcc.use_energy ? 1 : 0);
    w.f64(f.mfcc.energy_floor);
    w.u32(uint32_t(f.norm)); w.f64(f.cmvn_time_constant_s); w.i32(f.context);
    w.u32(f.level_norm ? 1 : 0); w.f64(f.gate_db); w.f64(f.level_decay_db_s); w.f32(m.speech.speech_level);
    w.f64(f.noise_margin_db); w.f64(f.noise_window_s);
    w.vec(m.speech.feat_mean); w.vec(m.speech.feat_sd);
    w.pca(m.speech.pca);
    secs.emplace_back("SPCH", std::move(w));
  }
  {
    Writer w;
    w.f64(m.speech.features.speech_margin_db); w.f64(m.speech.features.speech_hold_s);
    secs.emplace_back("GATE", std::move(w));
  }
  {
    Writer w;
    w.i32(m.speech.features.vad);
    secs.emplace_back("VAD ", std::move(w));
  }
  for (const NodeModel &n : m.nodes) {
    Writer w;
    w.str(n.name); w.i32(n.parent); w.ivec(n.points);
    write_frame_geometry(w, n.frame);
    w.f64(n.px_per_unit);
    w.u32(uint32_t(n.photometric));
    for (int k = 0; k < 3; ++k) { w.f32(n.tex_mean[k]); w.f32(n.tex_sd[k]); }
    w.pca(n.shape);
    w.pca(n.texture, version >= 2);
    w.f64(n.ws); w.pca(n.combined); w.f64(n.wc);
    w.u32(uint32_t(n.clusters.size()));
    for (const Cluster &c : n.clusters) { w.u32(c.size); w.vec(c.mean); w.mat(c.R); w.vec(c.lambda); w.vec(c.c_sd); }
    secs.emplace_back("NODE", std::move(w));
  }
  {
    Writer w;
    w.i32(m.plate.width); w.i32(m.plate.height);
    w.u64(m.plate.rgb.size());
    w.raw(m.plate.rgb.data(), m.plate.rgb.size());
    secs.emplace_back("PLAT", std::move(w));
  }
  bool any_rest = false;
  for (const NodeModel &n : m.nodes) any_rest = any_rest || n.rest_c.size() > 0;
  if (any_rest) {
    Writer w;
    w.u32(uint32_t(m.nodes.size()));
    for (const NodeModel &n : m.nodes) w.vec(n.rest_c);
    secs.emplace_back("REST", std::move(w));
  }
  // The speaker's own frames of a node (texture=frames), one section a node
  // that has them: node index, frame count; then the frames' appearance
  // parameters, texture statistics, sequence and frame numbers, and textures.
  for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
    const NodeModel::Frames &f = m.nodes[ni].frames;
    if (f.count == 0) continue;
    Writer w;
    w.u32(uint32_t(ni)); w.u32(uint32_t(f.count));
    write_frame_geometry(w, f.frame);
    w.fvec(f.c); w.fvec(f.stats);
    w.u64(f.seq.size()); for (int32_t v : f.seq) w.i32(v);
    w.u64(f.index.size()); for (int32_t v : f.index) w.i32(v);
    const size_t n = size_t(3) * size_t(f.frame.samples());
    for (int q = 0; q < f.count; ++q) {  // each frame's texture as a JPEG of its texture frame
      const std::vector<uint8_t> jpg = encode_frame_texture(f.frame, &f.tex[size_t(q) * n]);
      w.u64(jpg.size());
      w.raw(jpg.data(), jpg.size());
    }
    secs.emplace_back("FRMS", std::move(w));
  }
  // Motion from any voice: the feature and quantile counts, the stage's and
  // the speaker's quantiles, then the stage, a model file of its own.
  if (!m.shared.empty()) {
    Writer w;
    w.u32(uint32_t(SharedMotion::kFeatures)); w.u32(uint32_t(SharedMotion::kQuantiles));
    w.fvec(m.shared.q_stage); w.fvec(m.shared.q_own);
    w.vec(m.shared.voice_mean); w.vec(m.shared.voice_sd); w.vec(m.shared.voice_ref);
    const std::vector<uint8_t> stage = serialize_model(*m.shared.stage, version);
    w.u64(stage.size());
    w.raw(stage.data(), stage.size());
    secs.emplace_back("MOTN", std::move(w));
    // The training voice's pitch, a section of its own: readers before it
    // skip it and tell the voice by its spectrum alone.
    if (m.shared.voice_pitch_hz > 0) {
      Writer p;
      p.f64(m.shared.voice_pitch_hz);
      p.u64(m.shared.voice_pitch_frames);
      secs.emplace_back("PTCH", std::move(p));
    }
  }
  Writer out;
  out.raw(kMagic, 8);
  out.u32(version);
  out.u64(0);  // total length, patched below
  out.u32(uint32_t(secs.size()));
  for (auto &s : secs) write_section(out, s.first.c_str(), s.second);
  const uint64_t total = out.b.size() + 4;
  for (int i = 0; i < 8; ++i) out.b[12 + size_t(i)] = uint8_t(total >> (8 * i));
  out.u32(crc32(out.b.data(), out.b.size()));
  return out.b;
}

void save_model(const Model &m, const std::string &path) {
  const std::vector<uint8_t> bytes = serialize_model(m);
  auto write_all = [&](int fd) {
    size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t k = ::write(fd, bytes.data() + done, bytes.size() - done);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) return false;
      done += size_t(k);
    }
    return true;
  };
  struct stat st;
  if (::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode)) throw Error(path + ": is a directory");
  if (::stat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode)) {
    // A device or a pipe (/dev/null, a FIFO): written as it is, never
    // replaced by a renamed regular file.
    const int fd = ::open(path.c_str(), O_WRONLY);
    if (fd < 0) throw Error(path + ": cannot open for writing");
    const bool ok = write_all(fd);
    ::close(fd);
    if (!ok) throw Error(path + ": write failed");
    return;
  }
  // A regular file: written beside it, flushed to disk, then renamed over it,
  // so that a crash or kill at any point leaves the old model intact.
  const std::string tmp = path + ".tmp";
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw Error(path + ": cannot open " + tmp + " for writing");
  const bool ok = write_all(fd) && ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) { std::remove(tmp.c_str()); throw Error(path + ": write failed (disk full?)"); }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) { std::remove(tmp.c_str()); throw Error(path + ": cannot rename into place"); }
}

static std::shared_ptr<const Model> load_bytes(const std::vector<uint8_t> &bytes, const std::string &name, bool nested);

std::shared_ptr<const Model> load_model_from_memory(const std::vector<uint8_t> &bytes, const std::string &name) {
  return load_bytes(bytes, name, false);
}

// nested: the stage inside a model's MOTN section, which may not hold one itself.
static std::shared_ptr<const Model> load_bytes(const std::vector<uint8_t> &bytes, const std::string &name, bool nested) {
  const size_t n = bytes.size();
  if (n < 28) throw Error(name + ": " + std::to_string(n) + " bytes is too short to be a speechface model");
  if (std::memcmp(bytes.data(), kMagic, 8) != 0) throw Error(name + ": not a speechface model (bad magic)");
  Reader hdr(bytes.data() + 8, n - 8, name);
  const uint32_t version = hdr.u32();
  if (version < 1 || version > kVersion)
    throw Error(name + ": model format version " + std::to_string(version) + ", this build reads versions 1 to " +
                std::to_string(kVersion));
  const uint64_t total = hdr.u64();
  if (total != n)
    throw Error(name + ": file is " + std::to_string(n) + " bytes but its header says " + std::to_string(total) +
                (n < total ? " (truncated)" : " (trailing data or corrupted header)"));
  uint32_t stored = 0;
  for (int i = 0; i < 4; ++i) stored |= uint32_t(bytes[n - 4 + size_t(i)]) << (8 * i);
  if (crc32(bytes.data(), n - 4) != stored) throw Error(name + ": checksum mismatch: the file is corrupted");

  auto m = std::make_shared<Model>();
  Reader r(bytes.data() + 24, n - 24 - 4, name);
  const uint32_t count = bytes[20] | (uint32_t(bytes[21]) << 8) | (uint32_t(bytes[22]) << 16) | (uint32_t(bytes[23]) << 24);
  if (count > 64) r.fail("claims " + std::to_string(count) + " sections");
  bool have_head = false, have_spch = false, have_plat = false, have_ptch = false;
  // GATE is optional: models written before it have no speech hold.
  double speech_margin_db = FeatureOptions().speech_margin_db, speech_hold_s = 0.0;
  int vad = 0;  // models written before the detector have none
  for (uint32_t si = 0; si < count; ++si) {
    char tag[5] = {0, 0, 0, 0, 0};
    r.section("");
    r.raw(tag, 4, "section tag");
    const uint64_t len = r.u64("section length");
    r.section(tag);
    r.need(len, "payload");
    Reader s(r.pos(), size_t(len), name);
    s.section(tag);
    const std::string t(tag);
    if (t == "META") {
      const uint32_t k = s.u32("entry count");
      for (uint32_t i = 0; i < k; ++i) { std::string key = s.str("key"); m->meta[key] = s.str("value"); }
    } else if (t == "HEAD") {
      m->scheme_name = s.str("scheme");
      try { scheme_by_name(m->scheme_name); } catch (const Error &e) { s.fail(e.what()); }
      m->frame_width = s.i32(); m->frame_height = s.i32(); m->fps_n = s.i32(); m->fps_d = s.i32();
      m->smoothing = s.i32();
      m->pose.a = s.f64(); m->pose.b = s.f64(); m->pose.tx = s.f64(); m->pose.ty = s.f64();
      have_head = true;
    } else if (t == "SPCH") {
      FeatureOptions &f = m->speech.features;
      f.mfcc.analysis_rate = s.i32();
      f.mfcc.window_s = s.f64(); f.mfcc.preemphasis = s.f64(); f.mfcc.n_mels = s.i32(); f.mfcc.fmin_hz = s.f64();
      f.mfcc.fmax_hz = s.f64(); f.mfcc.n_ceps = s.i32(); f.mfcc.lifter = s.f64(); f.mfcc.use_energy = s.u32() != 0;
      f.mfcc.energy_floor = s.f64();
      const uint32_t norm = s.u32("normalisation");
      if (norm > 2) s.fail("unknown feature normalisation " + std::to_string(norm));
      f.norm = FeatureNorm(norm);
      f.cmvn_time_constant_s = s.f64(); f.context = s.i32();
      f.level_norm = s.u32() != 0; f.gate_db = s.f64(); f.level_decay_db_s = s.f64(); m->speech.speech_level = s.f32();
      f.noise_margin_db = s.f64(); f.noise_window_s = s.f64();
      m->speech.feat_mean = s.vec("feature mean"); m->speech.feat_sd = s.vec("feature s.d.");
      m->speech.pca = s.pca("speech PCA");
      have_spch = true;
    } else if (t == "NODE") {
      NodeModel nd;
      nd.name = s.str("name"); nd.parent = s.i32(); nd.points = s.ivec("points");
      read_frame_geometry(s, nd.frame, 8192);
      nd.px_per_unit = s.f64();
      const uint32_t ph = s.u32("photometric");
      if (ph > 1) s.fail("unknown photometric normalisation " + std::to_string(ph));
      nd.photometric = Photometric(ph);
      for (int k = 0; k < 3; ++k) { nd.tex_mean[k] = s.f32(); nd.tex_sd[k] = s.f32(); }
      nd.shape = s.pca("shape PCA");
      nd.texture = s.pca("texture PCA", version >= 2);
      nd.ws = s.f64();
      nd.combined = s.pca("appearance PCA"); nd.wc = s.f64();
      const uint32_t nc = s.u32("cluster count");
      if (nc > 10000) s.fail("claims " + std::to_string(nc) + " clusters");
      nd.clusters.resize(nc);
      for (Cluster &c : nd.clusters) { c.size = s.u32(); c.mean = s.vec("cluster mean"); c.R = s.mat("cluster R"); c.lambda = s.vec("cluster lambda"); c.c_sd = s.vec("cluster s.d."); }
      m->nodes.push_back(std::move(nd));
    } else if (t == "PLAT") {
      m->plate.width = s.i32(); m->plate.height = s.i32();
      const uint64_t sz = s.u64("plate size");
      s.need(sz, "plate pixels");
      m->plate.rgb.resize(sz);
      s.raw(m->plate.rgb.data(), sz, "plate pixels");
      have_plat = true;
    } else if (t == "GATE") {
      speech_margin_db = s.f64(); speech_hold_s = s.f64();
    } else if (t == "VAD ") {
      vad = s.i32();  // checked with the rest of the model in Model::prepare
    } else if (t == "REST") {
      const uint32_t k = s.u32("node count");
      if (k != m->nodes.size()) s.fail("rest poses for " + std::to_string(k) + " nodes, the model has " + std::to_string(m->nodes.size()));
      for (NodeModel &nd : m->nodes) nd.rest_c = s.vec("rest pose");
    } else if (t == "FRMS") {
      const uint32_t ni = s.u32("node index");
      if (ni >= m->nodes.size()) s.fail("frames of node " + std::to_string(ni) + ", which comes after it or does not exist");
      NodeModel::Frames &f = m->nodes[ni].frames;
      if (f.count != 0) s.fail("a second set of frames for node " + std::to_string(ni));
      const uint32_t count = s.u32("frame count");
      if (count == 0 || count > (1u << 20)) s.fail("claims " + std::to_string(count) + " frames");
      f.count = int(count);
      read_frame_geometry(s, f.frame, 4096);
      try {
        f.frame.prepare();
      } catch (const Error &e) {
        s.fail(e.what());
      }
      f.c = s.fvec("appearance parameters");
      f.stats = s.fvec("texture statistics");
      for (std::vector<int32_t> *v : {&f.seq, &f.index}) {
        const uint64_t n = s.u64("frame numbers");
        s.need4(n, "frame numbers");
        v->resize(n);
        for (auto &x : *v) x = s.i32("frame number");
      }
      const size_t n = size_t(3) * size_t(f.frame.samples());
      f.tex.resize(size_t(count) * n);
      std::vector<uint8_t> jpg;
      for (uint32_t q = 0; q < count; ++q) {
        const uint64_t len = s.u64("texture size");
        s.need(len, "texture");
        jpg.resize(len);
        s.raw(jpg.data(), len, "texture");
        if (!decode_frame_texture(f.frame, jpg, &f.tex[size_t(q) * n]))
          s.fail("frame " + std::to_string(q) + "'s texture is not a JPEG of " + std::to_string(f.frame.width) + "x" +
                 std::to_string(f.frame.height) + " pixels");
      }
    } else if (t == "MOTN") {
      if (nested) s.fail("the shared motion's stage holds a stage of its own");
      if (!m->shared.empty()) s.fail("a second shared motion");
      const uint32_t nf = s.u32("feature count"), nq = s.u32("quantile count");
      if (nf != uint32_t(SharedMotion::kFeatures) || nq != uint32_t(SharedMotion::kQuantiles))
        s.fail(std::to_string(nf) + " features of " + std::to_string(nq) + " quantiles; this build reads " +
               std::to_string(SharedMotion::kFeatures) + " of " + std::to_string(SharedMotion::kQuantiles));
      m->shared.q_stage = s.fvec("stage quantiles");
      m->shared.q_own = s.fvec("own quantiles");
      m->shared.voice_mean = s.vec("voice mean");
      m->shared.voice_sd = s.vec("voice s.d.");
      m->shared.voice_ref = s.vec("voice distances");
      const uint64_t len = s.u64("stage size");
      s.need(len, "stage");
      std::vector<uint8_t> stage(len);
      s.raw(stage.data(), len, "stage");
      m->shared.stage = load_bytes(stage, name + ": shared motion's stage", true);
    } else if (t == "PTCH") {
      if (nested) s.fail("the shared motion's stage holds a voice pitch");
      if (have_ptch) s.fail("a second voice pitch");
      have_ptch = true;
      m->shared.voice_pitch_hz = s.f64("voice pitch");
      m->shared.voice_pitch_frames = s.u64("voice pitch frames");
      if (!(m->shared.voice_pitch_hz > 0)) s.fail("voice pitch must be positive");
    }  // unknown sections are skipped (forward compatible within a version)
    else {
      s.skip(s.left());
    }
    if (s.left() != 0) s.fail(std::to_string(s.left()) + " unread bytes at the end of the section");
    r.skip(size_t(len));
  }
  r.section("");
  if (r.left() != 0) r.fail(std::to_string(r.left()) + " bytes after the last section");
  if (!have_head) throw Error(name + ": missing section 'HEAD'");
  if (!have_spch) throw Error(name + ": missing section 'SPCH'");
  if (!have_plat) throw Error(name + ": missing section 'PLAT'");
  if (have_ptch && m->shared.empty()) throw Error(name + ": a voice pitch ('PTCH') without a shared motion ('MOTN')");
  m->speech.features.speech_margin_db = speech_margin_db;
  m->speech.features.speech_hold_s = speech_hold_s;
  m->speech.features.vad = vad;
  try {
    m->prepare();
  } catch (const Error &e) {
    throw Error(name + ": " + e.what());
  }
  return m;
}

std::shared_ptr<const Model> load_model(const std::string &path) {
  struct stat sb;
  if (::stat(path.c_str(), &sb) != 0) throw Error(path + ": cannot open model file (" + std::strerror(errno) + ")");
  if (!S_ISREG(sb.st_mode)) throw Error(path + ": not a regular file");
  std::ifstream f(path, std::ios::binary | std::ios::ate);
  if (!f) throw Error(path + ": cannot open model file (" + std::strerror(errno) + ")");
  const std::streamoff size = f.tellg();
  if (size < 0) throw Error(path + ": cannot read model file");
  if (uint64_t(size) > (uint64_t(2) << 30)) throw Error(path + ": " + std::to_string(size) + " bytes is larger than any speechface model (2 GiB limit)");
  std::vector<uint8_t> bytes(static_cast<size_t>(size));
  f.seekg(0);
  f.read(reinterpret_cast<char *>(bytes.data()), size);
  if (!f) throw Error(path + ": read failed");
  return load_model_from_memory(bytes, path);
}

std::string default_model_path() {
  if (const char *e = std::getenv("SPEECHFACE_MODEL")) return e;
#ifdef SPEECHFACE_BUILD_MODEL
  struct stat sb;
  if (::stat(SPEECHFACE_BUILD_MODEL, &sb) == 0 && S_ISREG(sb.st_mode)) return SPEECHFACE_BUILD_MODEL;
#endif
  return std::string(SPEECHFACE_DATADIR) + "/default.sfm";
}

}  // namespace speechface
