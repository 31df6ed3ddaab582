#include <sys/stat.h>

#include <cstdio>

#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "speechface/corpus/corpus.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"

namespace speechface {
namespace corpus {

void write_corpus(const Corpus &c, const std::string &dir) {
  ::mkdir(dir.c_str(), 0755);
  struct stat sb;
  if (::stat(dir.c_str(), &sb) != 0 || !S_ISDIR(sb.st_mode)) throw Error(dir + ": cannot create directory");
  write_wav(dir + "/audio.wav", c.audio, c.sample_rate);
  LandmarkTrack t;
  t.n_points = 68;
  for (int n = 0; n < c.frames(); ++n) {
    t.times.push_back(double(n) * c.options.fps_d / c.options.fps_n);
    t.shapes.push_back(c.shapes[size_t(n)]);
  }
  write_landmarks_csv(dir + "/landmarks.csv", t);
  {
    FILE *f = std::fopen((dir + "/phones.csv").c_str(), "w");
    if (!f) throw Error(dir + "/phones.csv: cannot open for writing");
    std::fprintf(f, "start_s,end_s,phone,pause\n");
    for (const Phone &p : c.phones) std::fprintf(f, "%.5f,%.5f,%s,%d\n", p.start, p.end, p.name.c_str(), p.pause ? 1 : 0);
    std::fclose(f);
  }
  const std::string video = dir + "/video.avi";
  cv::VideoWriter vw;
  const double fps = double(c.options.fps_n) / c.options.fps_d;
  if (!vw.open(video, cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), fps,
               cv::Size(c.options.width, c.options.height)))
    throw Error(video + ": OpenCV cannot open an MJPG writer");
  FaceRenderer r(c.options.width, c.options.height, c.options.eye_px, c.options.seed);
  std::vector<uint8_t> rgb;
  cv::Mat bgr;
  for (int n = 0; n < c.frames(); ++n) {
    r.render(c.states[size_t(n)], c.shapes[size_t(n)], rgb);
    cv::cvtColor(cv::Mat(c.options.height, c.options.width, CV_8UC3, rgb.data()), bgr, cv::COLOR_RGB2BGR);
    vw.write(bgr);
  }
  (void)0;
  vw.release();
}

}  // namespace corpus
}  // namespace speechface
