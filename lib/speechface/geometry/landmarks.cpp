#include "speechface/geometry/landmarks.h"

#include <algorithm>

#include "speechface/error.h"

namespace speechface {

void LandmarkScheme::validate() const {
  if (n_points < 3) throw Error("landmark scheme '" + name + "': fewer than 3 points");
  if (nodes.empty() || nodes[0].parent != -1) throw Error("landmark scheme '" + name + "': node 0 must be the root");
  for (size_t i = 0; i < nodes.size(); ++i) {
    const NodeDef &n = nodes[i];
    if (i > 0 && (n.parent < 0 || n.parent >= int(i)))
      throw Error("landmark scheme '" + name + "': node '" + n.name + "' must name an earlier parent");
    if (n.points.size() < 3) throw Error("landmark scheme '" + name + "': node '" + n.name + "' has < 3 points");
    for (int p : n.points)
      if (p < 0 || p >= n_points) throw Error("landmark scheme '" + name + "': node '" + n.name + "' index out of range");
    if (!(n.texture_px > 4.0)) throw Error("landmark scheme '" + name + "': node '" + n.name + "' texture_px too small");
  }
  auto in = [&](int p) { return p >= 0 && p < n_points; };
  if (!in(eye_outer_left) || !in(eye_outer_right)) throw Error("landmark scheme '" + name + "': eye corners unset");
  for (auto &pr : inner_lip_pairs)
    if (!in(pr.first) || !in(pr.second)) throw Error("landmark scheme '" + name + "': inner lip index out of range");
}

int LandmarkScheme::node_index(const std::string &nm) const {
  for (size_t i = 0; i < nodes.size(); ++i)
    if (nodes[i].name == nm) return int(i);
  return -1;
}

static std::vector<int> range(int a, int b) {
  std::vector<int> v;
  for (int i = a; i <= b; ++i) v.push_back(i);
  return v;
}

const LandmarkScheme &ibug68() {
  static const LandmarkScheme s = [] {
    LandmarkScheme k;
    k.name = "ibug68";
    k.n_points = 68;
    NodeDef face;
    face.name = "face";
    face.points = range(0, 67);
    face.texture_px = 100.0;
    NodeDef mouth;
    mouth.name = "mouth";
    mouth.parent = 0;
    mouth.points = range(5, 11);
    for (int i : range(31, 35)) mouth.points.push_back(i);
    for (int i : range(48, 67)) mouth.points.push_back(i);
    std::sort(mouth.points.begin(), mouth.points.end());
    mouth.texture_px = 120.0;
    k.nodes = {face, mouth};
    k.eye_outer_left = 36;
    k.eye_outer_right = 45;
    k.inner_lip_pairs = {{61, 67}, {62, 66}, {63, 65}};
    k.mouth_points = range(48, 67);
    k.mouth_left = 48;
    k.mouth_right = 54;
    k.left_eye = range(36, 41);
    k.right_eye = range(42, 47);
    k.validate();
    return k;
  }();
  return s;
}

std::vector<std::pair<int, int>> inner_lip_rows(const std::vector<int> &node_points, const LandmarkScheme &sch) {
  auto at = [&](int p) {
    const auto it = std::find(node_points.begin(), node_points.end(), p);
    return it == node_points.end() ? -1 : int(it - node_points.begin());
  };
  std::vector<std::pair<int, int>> rows;
  for (const auto &pr : sch.inner_lip_pairs) {
    const int u = at(pr.first), l = at(pr.second);
    if (u >= 0 && l >= 0) rows.emplace_back(2 * u + 1, 2 * l + 1);
  }
  return rows;
}

const LandmarkScheme &scheme_by_name(const std::string &name) {
  if (name == "ibug68") return ibug68();
  throw Error("unknown landmark scheme '" + name + "' (known: ibug68)");
}

}  // namespace speechface
