// Fuzzing the model loader behind its checksum (issue 8).
//
// The mutator knows the *.sfm layout (docs/model-format.md): it picks a
// section and rewrites what the section parsers read first (counts, sizes,
// dimensions), flips bytes, resizes a payload and fixes its length field,
// drops, duplicates or reorders sections, then recomputes the total length
// and the CRC-32 so that the mutation reaches the parsers instead of stopping
// at the checksum. The loader must reject every bad file with
// speechface::Error: any other exception, a crash or a sanitizer report is a
// bug.
//
// Built two ways:
//  - by meson, with a main() that takes a seed model and runs N mutations
//    from a fixed seed (the suite's smoke run, any compiler);
//  - with clang's libFuzzer (-DSPEECHFACE_LIBFUZZER, -fsanitize=fuzzer,
//    address,undefined; docs/reliability.md), where the same mutator is
//    LLVMFuzzerCustomMutator.
#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include "speechface/error.h"
#include "speechface/model/model.h"

namespace {

// The library's own checksum (model_io.cpp), so that the mutations reach the
// parsers for as long as the loader and the fuzzer agree on it.
uint32_t crc32(const uint8_t *d, size_t n) { return speechface::crc32(d, n); }

void put_le(std::vector<uint8_t> &b, size_t at, uint64_t v, int bytes) {
  for (int i = 0; i < bytes && at + size_t(i) < b.size(); ++i) b[at + size_t(i)] = uint8_t(v >> (8 * i));
}
uint64_t get_le(const std::vector<uint8_t> &b, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = 0; i < bytes && at + size_t(i) < b.size(); ++i) v |= uint64_t(b[at + size_t(i)]) << (8 * i);
  return v;
}

struct Section { size_t start, payload, len; };  // start of the tag; payload offset; payload length

// The section table as laid out (stops at the first inconsistency).
std::vector<Section> sections(const std::vector<uint8_t> &b) {
  std::vector<Section> out;
  if (b.size() < 28) return out;
  size_t p = 24;
  const uint32_t count = uint32_t(get_le(b, 20, 4));
  for (uint32_t i = 0; i < count && p + 12 <= b.size() - 4; ++i) {
    const uint64_t len = get_le(b, p + 4, 8);
    if (len > b.size() - 4 - (p + 12)) break;
    out.push_back({p, p + 12, size_t(len)});
    p += 12 + size_t(len);
  }
  return out;
}

// Total length and CRC made right again.
void fix(std::vector<uint8_t> &b) {
  if (b.size() < 28) return;
  put_le(b, 12, b.size(), 8);
  put_le(b, b.size() - 4, crc32(b.data(), b.size() - 4), 4);
}

const uint64_t kInteresting[] = {0, 1, 2, 3, 7, 8, 64, 255, 256, 4096, 65535, 0x7FFFFFFF, 0x80000000u, 0xFFFFFFFFu,
                                 0xFFFFFFFFFFFFFFFFull, 0x100000000ull, 1ull << 40};

void mutate(std::vector<uint8_t> &b, std::mt19937_64 &rng) {
  auto pick = [&](size_t n) { return n ? size_t(rng() % n) : 0; };
  std::vector<Section> secs = sections(b);
  const int kind = int(rng() % 8);
  if (secs.empty() || kind == 0) {
    // A few random bytes anywhere.
    for (int i = 0, n = 1 + int(rng() % 8); i < n && !b.empty(); ++i) b[pick(b.size())] ^= uint8_t(1u << (rng() % 8));
  } else {
    const Section s = secs[pick(secs.size())];
    switch (kind) {
      case 1: case 2: case 3: {
        // A count, size or dimension near the start of a payload (where the
        // parsers read them), or anywhere in it.
        const size_t span = kind == 3 ? s.len : std::min<size_t>(s.len, 96);
        if (span < 4) break;
        const int bytes = rng() % 2 ? 4 : 8;
        const size_t at = s.payload + pick(span - 3);
        uint64_t v = kInteresting[pick(std::size(kInteresting))];
        if (rng() % 3 == 0) v = get_le(b, at, bytes) + uint64_t(int64_t(rng() % 9) - 4);
        put_le(b, at, v, bytes);
        break;
      }
      case 4: {
        // Resize the payload (cut or grow), keeping its length field true.
        const size_t keep = pick(s.len + 1);
        std::vector<uint8_t> nb(b.begin(), b.begin() + long(s.payload + keep));
        if (rng() % 2) nb.insert(nb.end(), size_t(rng() % 64), uint8_t(rng()));
        const size_t new_len = nb.size() - s.payload;
        nb.insert(nb.end(), b.begin() + long(s.payload + s.len), b.end());
        put_le(nb, s.start + 4, new_len, 8);
        b.swap(nb);
        break;
      }
      case 5:
        // A length field that lies.
        put_le(b, s.start + 4, kInteresting[pick(std::size(kInteresting))], 8);
        break;
      case 6: {
        // Drop or duplicate a section (the count follows, or not).
        std::vector<uint8_t> body(b.begin() + long(s.start), b.begin() + long(s.payload + s.len));
        if (rng() % 2) {
          b.erase(b.begin() + long(s.start), b.begin() + long(s.payload + s.len));
          if (rng() % 4) put_le(b, 20, get_le(b, 20, 4) - 1, 4);
        } else {
          b.insert(b.begin() + long(s.start), body.begin(), body.end());
          if (rng() % 4) put_le(b, 20, get_le(b, 20, 4) + 1, 4);
        }
        break;
      }
      default:
        // The section's tag, or the section count.
        if (rng() % 2) b[s.start + pick(4)] = uint8_t("METAHEADSPCHNODEPLATRESTXXXX"[pick(28)]);
        else put_le(b, 20, kInteresting[pick(std::size(kInteresting))], 4);
        break;
    }
  }
  if (rng() % 20) fix(b);  // now and then leave the checksum wrong too
}

// One input: true when it loaded, false when rejected with Error. Anything
// else propagates. *at_checksum: the rejection came before the parsers
// (the header's magic, version or length, or the CRC).
bool load_one(const std::vector<uint8_t> &b, bool *at_checksum = nullptr) {
  if (at_checksum) *at_checksum = false;
  try {
    auto m = speechface::load_model_from_memory(b, "fuzz.sfm");
    return m != nullptr;
  } catch (const speechface::Error &e) {
    const std::string w = e.what();
    if (at_checksum)
      *at_checksum = w.find("checksum mismatch") != std::string::npos || w.find("its header says") != std::string::npos ||
                     w.find("too short to be") != std::string::npos || w.find("bad magic") != std::string::npos ||
                     w.find("format version") != std::string::npos;
    return false;
  }
}

}  // namespace

#ifdef SPEECHFACE_LIBFUZZER
extern "C" size_t LLVMFuzzerMutate(uint8_t *data, size_t size, size_t max_size);

extern "C" size_t LLVMFuzzerCustomMutator(uint8_t *data, size_t size, size_t max_size, unsigned int seed) {
  std::vector<uint8_t> b(data, data + size);
  std::mt19937_64 rng(seed);
  if (rng() % 8 == 0) {
    b.resize(max_size);
    b.resize(LLVMFuzzerMutate(b.data(), size, max_size));
    if (rng() % 4) fix(b);
  } else {
    mutate(b, rng);
  }
  if (b.size() > max_size) b.resize(max_size);
  std::memcpy(data, b.data(), b.size());
  return b.size();
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  load_one(std::vector<uint8_t>(data, data + size));
  return 0;
}
#else
// usage: fuzz-model SEED.sfm N
// The smoke run's seed and count are fixed, so its figures are exact on any
// machine that builds the same seed model: 0.945 reached the parsers, 0.795
// were refused by them, 0.150 loaded (4000 mutations: 0.951, 0.779, 0.172;
// 2026-12-21). The bounds leave room for seed models of other layouts (a new
// section moves every figure by a few points), not for a mutator that stops
// early: with a checksum that differs from the loader's, 0 reached them.
constexpr double kMinReach = 0.9, kMinParserRejects = 0.5, kMinLoaded = 0.05;
int main(int argc, char **argv) {
  if (argc != 3) { std::fprintf(stderr, "usage: fuzz-model SEED.sfm N\n"); return 2; }
  std::ifstream f(argv[1], std::ios::binary);
  const std::vector<uint8_t> seed((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const long n = std::strtol(argv[2], nullptr, 10);
  int fail = 0;
  if (!load_one(seed)) { std::printf("the seed model does not load\n"); ++fail; }
  std::mt19937_64 rng(20261215);
  long loaded = 0, rejected = 0, at_checksum = 0;
  std::vector<uint8_t> b;
  for (long i = 0; i < n; ++i) {
    if (i % 4 == 0) b = seed;  // chains of up to four mutations
    mutate(b, rng);
    try {
      bool early = false;
      (load_one(b, &early) ? loaded : rejected)++;
      at_checksum += early;
    } catch (const std::exception &e) {
      std::printf("mutation %ld: not a speechface::Error: %s\n", i, e.what());
      ++fail;
      b = seed;
    }
  }
  const long parsed_rejected = rejected - at_checksum;
  std::printf("%ld mutated models: %ld rejected with an error (%ld before the parsers: header or checksum; %ld by "
              "them), %ld loaded\n", n, rejected, at_checksum, parsed_rejected, loaded);
  // What the mutator reaches. It leaves the checksum wrong in 1 of 20
  // mutations on purpose, and a chain of four mutations carries it on; the
  // rest must reach the parsers, and they must both refuse and accept
  // some. A fuzzer whose mutations stop at the checksum tests nothing.
  const double reach = double(n - at_checksum) / double(std::max(n, 1L));
  if (reach < kMinReach) { std::printf("only %.3f of the mutations reached the parsers (at least %.2f)\n", reach, kMinReach); ++fail; }
  if (parsed_rejected < long(kMinParserRejects * double(n))) {
    std::printf("the parsers refused only %ld (at least %.0f)\n", parsed_rejected, kMinParserRejects * double(n));
    ++fail;
  }
  if (loaded < long(kMinLoaded * double(n))) { std::printf("only %ld loaded (at least %.0f)\n", loaded, kMinLoaded * double(n)); ++fail; }
  std::printf("%d passed, %d failed\n", fail ? 0 : 1, fail);
  return fail ? 1 : 0;
}
#endif
