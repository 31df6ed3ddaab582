// speak: the speechface library from a C++ program of your own.
//
//   speak SPEECH.wav OUT_DIR [MODEL.sfm]
//
// Loads a model (by default the installed default model), pushes a WAV's
// speech into a Synthesizer a little at a time, as a stream would arrive,
// and writes each finished frame as OUT_DIR/000000.ppm, 000001.ppm, ...
// (binary PPM, which any image viewer and ffmpeg read).
//
// Build it against the installed library:
//   c++ -std=c++17 -O2 speak.cpp -o speak $(pkg-config --cflags --libs speechface)
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include <speechface/error.h>
#include <speechface/model/model.h>
#include <speechface/synth/synthesizer.h>

namespace {

// A PCM WAV's first channel, full scale +-1, and its sample rate. Throws
// speechface::Error for anything else.
std::vector<float> read_wav(const std::string &path, int *rate) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw speechface::Error(path + ": cannot open");
  char riff[12];
  if (!f.read(riff, 12) || std::memcmp(riff, "RIFF", 4) != 0 || std::memcmp(riff + 8, "WAVE", 4) != 0)
    throw speechface::Error(path + ": not a WAV file");
  uint16_t format = 0, channels = 0, bits = 0;
  uint32_t sample_rate = 0;
  for (;;) {
    char id[4];
    uint32_t size = 0;
    if (!f.read(id, 4) || !f.read(reinterpret_cast<char *>(&size), 4)) throw speechface::Error(path + ": no data chunk");
    if (std::memcmp(id, "fmt ", 4) == 0) {
      std::vector<char> c(size);
      f.read(c.data(), size);
      if (size < 16) throw speechface::Error(path + ": short fmt chunk");
      std::memcpy(&format, &c[0], 2);
      std::memcpy(&channels, &c[2], 2);
      std::memcpy(&sample_rate, &c[4], 4);
      std::memcpy(&bits, &c[14], 2);
    } else if (std::memcmp(id, "data", 4) == 0) {
      if (format != 1 || bits != 16 || channels < 1)
        throw speechface::Error(path + ": only 16-bit PCM WAV is read by this example");
      std::vector<int16_t> pcm(size / 2);
      f.read(reinterpret_cast<char *>(pcm.data()), std::streamsize(pcm.size() * 2));
      std::vector<float> out;
      for (size_t i = 0; i + channels <= pcm.size(); i += channels) out.push_back(float(pcm[i]) / 32768.0f);
      *rate = int(sample_rate);
      return out;
    } else {
      f.seekg(size + (size & 1), std::ios::cur);
    }
  }
}

void write_ppm(const std::string &path, const std::vector<uint8_t> &rgb, int w, int h) {
  std::ofstream f(path, std::ios::binary);
  f << "P6\n" << w << ' ' << h << "\n255\n";
  f.write(reinterpret_cast<const char *>(rgb.data()), std::streamsize(rgb.size()));
  if (!f) throw speechface::Error(path + ": cannot write");
}

}  // namespace

int main(int argc, char **argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr, "usage: speak SPEECH.wav OUT_DIR [MODEL.sfm]\n");
    return 2;
  }
  try {
    int rate = 0;
    const std::vector<float> speech = read_wav(argv[1], &rate);
    // The model is immutable once loaded: any number of synthesisers may share it.
    auto model = speechface::load_model(argc > 3 ? argv[3] : speechface::default_model_path());
    speechface::SynthOptions options;  // the product's defaults; apply_paper(options) for the paper's
    speechface::Synthesizer syn(model, options, rate);
    std::vector<uint8_t> rgb(size_t(syn.width()) * syn.height() * 3);
    const speechface::ImageView view{rgb.data(), syn.width(), syn.height(), size_t(syn.width()) * 3, 3, false};
    long written = 0;
    auto drain = [&] {
      while (syn.frames_ready() > 0) {
        syn.render(view, nullptr);
        char name[32];
        std::snprintf(name, sizeof name, "/%06ld.ppm", written++);
        write_ppm(argv[2] + std::string(name), rgb, syn.width(), syn.height());
      }
    };
    const size_t piece = size_t(rate / 100);  // 10 ms at a time, as a live stream comes
    for (size_t i = 0; i < speech.size(); i += piece) {
      syn.push(speech.data() + i, std::min(piece, speech.size() - i));
      drain();
    }
    syn.finish();  // end of stream: the last frames use the audio there is
    drain();
    std::printf("%ld frames of %dx%d at %d/%d fps, latency %.0f ms, in %s\n", written, syn.width(), syn.height(),
                syn.fps_n(), syn.fps_d(), 1000 * syn.latency_seconds(), argv[2]);
  } catch (const speechface::Error &e) {
    std::fprintf(stderr, "speak: %s\n", e.what());
    return 1;
  }
  return 0;
}
