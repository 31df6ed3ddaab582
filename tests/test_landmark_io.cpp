// Landmark files: CSV round trip, frames without a face, errors that name the
// file and line, and iBUG .pts import.
#include <cstdio>
#include <fstream>
#include <sys/stat.h>
#include <unistd.h>

#include "check.h"
#include "speechface/error.h"
#include "speechface/geometry/landmark_io.h"

using namespace speechface;

static void write(const std::string &path, const std::string &text) {
  std::ofstream f(path);
  f << text;
}

TEST(csv_round_trip_keeps_frames_and_missing_faces) {
  LandmarkTrack t;
  t.n_points = 68;
  for (int n = 0; n < 3; ++n) {
    t.times.push_back(n * 0.04);
    Eigen::VectorXd s(136);
    for (int i = 0; i < 136; ++i) s(i) = 100 + n + 0.125 * i;
    t.shapes.push_back(n == 1 ? Eigen::VectorXd() : s);
  }
  write_landmarks_csv("test-lm.csv", t);
  const LandmarkTrack r = read_landmarks_csv("test-lm.csv");
  CHECK(r.n_points == 68);
  CHECK(r.shapes.size() == 3);
  CHECK(r.shapes[1].size() == 0);
  CHECK((r.shapes[2] - t.shapes[2]).cwiseAbs().maxCoeff() < 1e-3);
  CHECK_NEAR(r.times[2], 0.08, 1e-6);
  std::ifstream f("test-lm.csv");
  std::string head;
  std::getline(f, head);
  CHECK(head.rfind("frame,time_s,x0,y0,x1,y1,", 0) == 0);
  CHECK(head.size() > 10 && head.substr(head.size() - 8) == ",x67,y67");
  std::remove("test-lm.csv");
}

TEST(bad_csv_files_name_the_line) {
  write("test-bad.csv", "frame,time,x0,y0\n");
  CHECK_THROWS_WITH(read_landmarks_csv("test-bad.csv"), "test-bad.csv: line 1: expected header");
  write("test-bad.csv", "frame,time_s,x0,y0,x1,y1,x2,y2\n0,0,1,2,3,4,5,6\n1,0.04,1,2,3,oops,5,6\n");
  CHECK_THROWS_WITH(read_landmarks_csv("test-bad.csv"), "line 3: bad coordinate 'oops'");
  write("test-bad.csv", "frame,time_s,x0,y0,x1,y1,x2,y2\n0,0,1,2,3,4,5\n");
  CHECK_THROWS_WITH(read_landmarks_csv("test-bad.csv"), "line 2: 7 columns, header has 8");
  write("test-bad.csv", "frame,time_s,x0,y0,x1,y1,x2,y2\n5,0,1,2,3,4,5,6\n");
  CHECK_THROWS_WITH(read_landmarks_csv("test-bad.csv"), "out of order");
  CHECK_THROWS_WITH(read_landmarks_csv("no-such.csv"), "no-such.csv: cannot open");
  std::remove("test-bad.csv");
}

TEST(pts_files_are_imported_in_name_order) {
  ::mkdir("test-pts", 0755);
  write("test-pts/b.pts", "version: 1\nn_points: 3\n{\n1 2\n3 4\n5 6\n}\n");
  write("test-pts/a.pts", "version: 1\nn_points: 3\n{\n10 20\n30 40\n50 60\n}\n");
  const LandmarkTrack t = read_pts_dir("test-pts", 25.0);
  CHECK(t.shapes.size() == 2);
  CHECK(t.n_points == 3);
  CHECK_NEAR(t.shapes[0](0), 10, 0);
  CHECK_NEAR(t.shapes[1](5), 6, 0);
  CHECK_NEAR(t.times[1], 0.04, 1e-12);
  write("test-pts/c.pts", "version: 1\nn_points: 3\n{\n1 2\n3\n");
  CHECK_THROWS_WITH(read_pts_dir("test-pts", 25.0), "c.pts: point");
  std::remove("test-pts/a.pts"); std::remove("test-pts/b.pts"); std::remove("test-pts/c.pts");
  ::rmdir("test-pts");
}

TEST_MAIN
