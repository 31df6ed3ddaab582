// speechface: landmark files.
//
// CSV (read and written): a header `frame,time_s,x0,y0,...,x{N-1},y{N-1}` and
// one row per frame; a frame whose coordinates are empty or "nan" has no face.
// iBUG .pts (read): `version: 1`, `n_points: N`, `{`, N lines "x y", `}`;
// one file per frame.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Dense>

namespace speechface {

struct LandmarkTrack {
  int n_points = 0;
  std::vector<double> times;           // seconds, per frame
  std::vector<Eigen::VectorXd> shapes; // per frame, 2N pixels, or empty (no face)
};

// Throws Error naming the file, line and problem.
LandmarkTrack read_landmarks_csv(const std::string &path);
void write_landmarks_csv(const std::string &path, const LandmarkTrack &track);
Eigen::VectorXd read_pts(const std::string &path);
// Reads every *.pts file of a directory in name order as consecutive frames at fps.
LandmarkTrack read_pts_dir(const std::string &dir, double fps);

}  // namespace speechface
