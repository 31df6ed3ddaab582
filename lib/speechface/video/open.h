// Opening a video file for reading, in one place for every reader of footage
// (detect/face_tracker, train/footage, speechface-resync).
//
// Only FFmpeg's backend is asked. Every file that opens at all is opened by it
// (it comes first in OpenCV's order, and it applies an MP4's rotation
// matrix). Left to itself, OpenCV goes on, for a file FFmpeg refuses, to its
// other backends in turn; in OpenCV 4.6 the GStreamer one waits with no time
// limit for its pipeline to start, and on an audio-only or damaged file under
// load it can wait for ever (opencv/opencv#22973; timeouts came in 4.7). A
// file FFmpeg cannot read is therefore refused at once, with the caller's
// "cannot open video" error, instead of hanging or scanning for cameras.
#pragma once

#include <string>

#include <sys/stat.h>

#include <opencv2/videoio.hpp>

namespace speechface {

inline bool open_video(cv::VideoCapture &cap, const std::string &path) { return cap.open(path, cv::CAP_FFMPEG); }

// Why open_video refused `path`, as the other tools say it: "no such file"
// and "is a folder" before "cannot open video" (a file FFmpeg cannot read).
inline std::string cannot_open_video(const std::string &path) {
  struct stat st;
  if (::stat(path.c_str(), &st) != 0) return path + ": no such file";
  if (S_ISDIR(st.st_mode)) return path + ": is a folder, not a video";
  return path + ": cannot open video";
}

}  // namespace speechface
