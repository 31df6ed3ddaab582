// speechface: landmark schemes and the hierarchy's nodes.
//
// A scheme names its points and groups them into the nodes of the hierarchy
// (paper section 2, Figure 1): node 0 is the root (the whole face), every other
// node names its parent and the subset of landmark indices it models. Another
// scheme (the paper's 82 points, say) is a new definition, not new code.
#pragma once

#include <string>
#include <utility>
#include <vector>

namespace speechface {

struct NodeDef {
  std::string name;          // "face", "mouth"
  int parent = -1;           // index into LandmarkScheme::nodes, -1 for the root
  std::vector<int> points;   // landmark indices this node models (sorted)
  double texture_px = 0.0;   // texture frame resolution: eye-corner distance in pixels
};

struct LandmarkScheme {
  std::string name;
  int n_points = 0;
  std::vector<NodeDef> nodes;
  // Points used by evaluation and normalisation.
  int eye_outer_left = -1, eye_outer_right = -1;   // eye-corner distance
  std::vector<std::pair<int, int>> inner_lip_pairs; // (upper, lower) inner-lip pairs: mouth openness
  std::vector<int> mouth_points;                    // mouth landmarks, for landmark error
  int mouth_left = -1, mouth_right = -1;            // outer mouth corners: the mouth's width (synth/motion.h)
  std::vector<int> left_eye, right_eye;             // eye outlines, for blink handling in renders

  // Throws Error when indices are out of range or the hierarchy is malformed.
  void validate() const;
  int node_index(const std::string &name) const;  // -1 when absent
};

// The 68-point iBUG 300-W layout (jaw 0-16, brows 17-26, nose 27-35, eyes
// 36-47, outer lips 48-59, inner lips 60-67), with root "face" = all points
// and child "mouth" = lips 48-67 plus the lower nose (31-35) and chin (5-11),
// so the mouth patch carries the skin around the lips that moves with them.
const LandmarkScheme &ibug68();

// For a node's 2P shape vector (x0 y0 x1 y1 ... over `node_points`): the rows
// holding the y of each inner-lip pair's upper and lower point, (upper row,
// lower row), for the pairs whose two points the node has. Each lip gap is
// then shape(lower) - shape(upper), linear in anything the shape is linear in.
std::vector<std::pair<int, int>> inner_lip_rows(const std::vector<int> &node_points, const LandmarkScheme &sch);

// Looks up a scheme by name ("ibug68"); throws Error listing the known ones.
const LandmarkScheme &scheme_by_name(const std::string &name);

}  // namespace speechface
