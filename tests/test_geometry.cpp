// Procrustes, triangulation and the piecewise-affine warp.
#include <limits>

#include "check.h"
#include "speechface/geometry/landmarks.h"
#include "speechface/geometry/procrustes.h"
#include "speechface/geometry/warp.h"
#include "speechface/simd/simd.h"
#include "speechface/stats/cluster.h"

using namespace speechface;

static Eigen::VectorXd random_shape(int n, uint64_t seed) {
  Rng rng(seed);
  Eigen::VectorXd s(2 * n);
  for (int i = 0; i < 2 * n; ++i) s(i) = 50 * rng.normal();
  return s;
}

TEST(procrustes_recovers_a_known_similarity) {
  const Eigen::VectorXd src = random_shape(20, 1);
  Similarity t;
  const double scale = 1.7, angle = 0.6;
  t.a = scale * std::cos(angle); t.b = scale * std::sin(angle); t.tx = 12.5; t.ty = -40.25;
  const Eigen::VectorXd dst = t.apply(src);
  const Similarity r = align_similarity(src, dst);
  CHECK_NEAR(r.a, t.a, 1e-12); CHECK_NEAR(r.b, t.b, 1e-12);
  CHECK_NEAR(r.tx, t.tx, 1e-9); CHECK_NEAR(r.ty, t.ty, 1e-9);
  CHECK_NEAR(r.scale(), scale, 1e-12);
  CHECK((r.inverse().apply(dst) - src).cwiseAbs().maxCoeff() < 1e-9);
}

TEST(generalized_procrustes_aligns_transformed_copies) {
  const Eigen::VectorXd base = random_shape(15, 2);
  Rng rng(3);
  std::vector<Eigen::VectorXd> shapes;
  for (int i = 0; i < 30; ++i) {
    Similarity t;
    const double s = 0.5 + rng.uniform() * 2, a = rng.uniform() * 0.8 - 0.4;
    t.a = s * std::cos(a); t.b = s * std::sin(a); t.tx = 100 * rng.normal(); t.ty = 100 * rng.normal();
    shapes.push_back(t.apply(base));
  }
  const ProcrustesResult g = generalized_procrustes(shapes);
  CHECK_NEAR(g.mean.norm(), 1.0, 1e-12);
  for (size_t i = 0; i < shapes.size(); ++i) {
    CHECK((g.aligned[i] - g.mean).cwiseAbs().maxCoeff() < 1e-9);
    CHECK((g.to_image[i].apply(g.aligned[i]) - shapes[i]).cwiseAbs().maxCoeff() < 1e-6);
  }
}

static TextureFrame test_frame() {
  Eigen::VectorXd mean(2 * 6);
  mean << 0, 0, 1, 0, 2, 0.2, 0.1, 1, 1.1, 1.3, 2, 1.1;
  return make_texture_frame(mean, 40.0, 3, 0.0f);
}

TEST(delaunay_covers_the_convex_hull) {
  const TextureFrame f = test_frame();
  CHECK(f.triangles.size() == 4);  // 6 points, 4 on the hull: 2n - 2 - h = 6 - ... = 4
  double area = 0;
  for (const auto &t : f.triangles) {
    const float *v = f.vertices.data();
    area += 0.5 * std::abs((v[2 * t[1]] - v[2 * t[0]]) * (v[2 * t[2] + 1] - v[2 * t[0] + 1]) -
                           (v[2 * t[2]] - v[2 * t[0]]) * (v[2 * t[1] + 1] - v[2 * t[0] + 1]));
  }
  CHECK_NEAR(double(f.samples()), area, 0.08 * area);  // one sample per pixel of the mesh
}

TEST(warp_maps_triangle_vertices_exactly) {
  const TextureFrame f = test_frame();
  // A destination shape: the frame's vertices moved by an arbitrary per-vertex offset.
  std::vector<float> dst(f.vertices.size());
  for (size_t i = 0; i < dst.size(); ++i) dst[i] = f.vertices[i] * 1.3f + (i % 2 ? 7.0f : 11.0f) + float(i % 3);
  // Each sample's barycentric image position: vertices of its triangle map onto dst's.
  for (size_t i = 0; i < f.pixels.size(); ++i) {
    const auto &t = f.triangles[size_t(f.pixel_tri[i])];
    const float *b = &f.bary[3 * i];
    const float x = float(f.pixels[i] % f.width), y = float(f.pixels[i] / f.width);
    // The barycentric coordinates reproduce the sample's own position in the frame.
    const float rx = b[0] * f.vertices[2 * t[0]] + b[1] * f.vertices[2 * t[1]] + b[2] * f.vertices[2 * t[2]];
    const float ry = b[0] * f.vertices[2 * t[0] + 1] + b[1] * f.vertices[2 * t[1] + 1] + b[2] * f.vertices[2 * t[2] + 1];
    if (std::abs(rx - x) > 1e-3f || std::abs(ry - y) > 1e-3f) { CHECK(false); break; }
  }
  // Render a texture that encodes each sample's frame coordinates, then read the
  // rendered pixels at each destination vertex: they carry the source vertex.
  TextureCanvas canvas;
  canvas.resize(f);
  std::vector<float> g(3 * f.pixels.size());
  for (size_t i = 0; i < f.pixels.size(); ++i) {
    g[3 * i] = float(f.pixels[i] % f.width);
    g[3 * i + 1] = float(f.pixels[i] / f.width);
    g[3 * i + 2] = 0;
  }
  fill_canvas(f, g.data(), nullptr, nullptr, canvas, false);
  const int W = 200, H = 120;
  std::vector<uint8_t> img(size_t(W) * H * 3, 0);
  ImageView v{img.data(), W, H, size_t(W) * 3, 3, false};
  // Use integer destination vertices so a pixel centre sits on each vertex.
  for (auto &x : dst) x = std::round(x);
  render_texture(f, canvas, dst.data(), v);
  int checked = 0;
  for (size_t k = 0; k < dst.size() / 2; ++k) {
    const int x = int(dst[2 * k]), y = int(dst[2 * k + 1]);
    const uint8_t *p = &img[(size_t(y) * W + x) * 3];
    // The canvas is clamped to [0, 255] on output; the frame is smaller than that.
    if (std::abs(p[0] - f.vertices[2 * k]) <= 0.51 + 1e-3 && std::abs(p[1] - f.vertices[2 * k + 1]) <= 0.51 + 1e-3) ++checked;
    else std::printf("  vertex %zu: rendered (%d, %d), source (%.2f, %.2f)\n", k, p[0], p[1], f.vertices[2 * k], f.vertices[2 * k + 1]);
  }
  CHECK(checked == int(dst.size() / 2));
}

TEST(sample_then_render_round_trips_an_image) {
  const TextureFrame f = test_frame();
  const int W = f.width, H = f.height;
  std::vector<uint8_t> src(size_t(W) * H * 3);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int k = 0; k < 3; ++k) src[(size_t(y) * W + x) * 3 + k] = uint8_t((x * 3 + y * 5 + k * 40) % 200 + 20);
  std::vector<float> g(3 * f.pixels.size());
  sample_texture(f, ConstImageView{src.data(), W, H, size_t(W) * 3, 3}, f.vertices.data(), g.data());
  TextureCanvas c;
  c.resize(f);
  fill_canvas(f, g.data(), nullptr, nullptr, c, false);
  std::vector<uint8_t> out(src.size(), 0);
  render_texture(f, c, f.vertices.data(), ImageView{out.data(), W, H, size_t(W) * 3, 3, false});
  double maxd = 0;
  for (int p : f.pixels)
    for (int k = 0; k < 3; ++k) maxd = std::max(maxd, std::abs(double(out[size_t(p) * 3 + k]) - src[size_t(p) * 3 + k]));
  CHECK(maxd <= 1.0);
}

TEST(far_and_nan_corners_are_skipped_not_converted) {
  // A corrupted model's vertex far outside its frame (found by the model
  // fuzzer: 5e20 reached an int conversion, undefined behaviour), and a
  // destination shape with NaN and huge corners: no conversion overflows
  // (the ASan+UBSan build checks it), nothing is drawn for a NaN triangle.
  TextureFrame f = test_frame();
  const size_t before = f.pixels.size();
  f.vertices[0] = 5e20f;
  f.prepare();
  CHECK(f.pixels.size() <= size_t(f.width) * size_t(f.height));
  CHECK(f.pixels.size() != before);  // the triangles with that corner changed
  const TextureFrame g = test_frame();
  TextureCanvas canvas;
  canvas.resize(g);
  std::vector<float> tex(3 * g.pixels.size(), 1.0f);
  fill_canvas(g, tex.data(), nullptr, nullptr, canvas, false);
  const int W = 64, H = 48;
  std::vector<uint8_t> img(size_t(W) * H * 3, 0);
  std::vector<float> dst(g.vertices.size(), std::numeric_limits<float>::quiet_NaN());
  render_texture(g, canvas, dst.data(), ImageView{img.data(), W, H, size_t(W) * 3, 3, false});
  int drawn = 0;
  for (uint8_t b : img) drawn += b != 0;
  CHECK(drawn == 0);
  for (size_t i = 0; i < dst.size(); ++i) dst[i] = i % 4 == 0 ? -3e30f : i % 4 == 1 ? 3e30f : float(i);
  render_texture(g, canvas, dst.data(), ImageView{img.data(), W, H, size_t(W) * 3, 3, false});
}

TEST(ibug68_scheme_is_valid) {
  const LandmarkScheme &s = ibug68();
  CHECK(s.n_points == 68);
  CHECK(s.nodes.size() == 2);
  CHECK(s.node_index("mouth") == 1);
  CHECK_THROWS_WITH(scheme_by_name("ibug82"), "unknown landmark scheme");
}

TEST_MAIN

// The AVX2 kernels (simd.h) against the generic ones: the same warp to within
// one step of 8-bit rounding, the same texture basis to float16 precision.
// Skipped, and says so, on a CPU without AVX2.
TEST(avx2_warp_matches_the_generic_warp_in_every_layout) {
  if (simd::detected() != simd::Level::Avx2) { std::printf("  (no AVX2 on this CPU: nothing to compare)\n"); return; }
  const Eigen::VectorXd mean = random_shape(24, 11);
  const TextureFrame f = make_texture_frame(mean, 0.6, 4, 3.0f);
  std::vector<float> g(3 * size_t(f.samples()));
  Rng rng(5);
  for (float &v : g) v = float(255 * rng.uniform());
  TextureCanvas cv;
  cv.resize(f);
  fill_canvas(f, g.data(), nullptr, nullptr, cv, true);  // feathered: border pixels blend
  // A rotated, enlarged destination, part of it off the image.
  std::vector<float> dst(f.vertices.size());
  for (size_t k = 0; k < dst.size() / 2; ++k) {
    const float x = f.vertices[2 * k], y = f.vertices[2 * k + 1];
    dst[2 * k] = 1.7f * (0.96f * x - 0.28f * y) - 20.0f;
    dst[2 * k + 1] = 1.7f * (0.28f * x + 0.96f * y) + 5.0f;
  }
  for (int ch : {3, 4})
    for (bool bgr : {false, true})
      for (float opacity : {1.0f, 0.6f}) {
        const int w = 211, h = 197;  // odd sizes: spans of every length mod 8
        std::vector<uint8_t> a(size_t(w) * h * ch), b;
        for (size_t i = 0; i < a.size(); ++i) a[i] = uint8_t(i * 37 % 251);  // a background to blend over
        b = a;
        ImageView va{a.data(), w, h, size_t(w) * ch, ch, bgr}, vb = va;
        vb.data = b.data();
        simd::set_active(simd::Level::Generic);
        render_texture(f, cv, dst.data(), va, opacity);
        simd::set_active(simd::Level::Avx2);
        render_texture(f, cv, dst.data(), vb, opacity);
        int worst = 0;
        long changed = 0, differ = 0;
        std::vector<uint8_t> bg(a.size());
        for (size_t i = 0; i < bg.size(); ++i) bg[i] = uint8_t(i * 37 % 251);
        for (size_t i = 0; i < a.size(); ++i) {
          worst = std::max(worst, std::abs(int(a[i]) - int(b[i])));
          changed += a[i] != bg[i];
          differ += a[i] != b[i];
        }
        CHECK(changed > 5000);  // the warp drew a face, not nothing
        CHECK(worst <= 1);
        CHECK(differ * 100 < changed);  // rounding, at under 1 % of the drawn bytes
        if (worst > 1 || differ * 100 >= changed)
          std::printf("  ch %d bgr %d opacity %.1f: worst %d, %ld of %ld bytes differ\n", ch, int(bgr), opacity, worst,
                      differ, changed);
      }
  simd::set_active(simd::detected());
}

TEST(float16_basis_matches_the_float_product) {
  if (simd::detected() != simd::Level::Avx2) { std::printf("  (no AVX2 on this CPU: nothing to compare)\n"); return; }
  for (int rows : {1, 31, 32, 33, 1000}) {
    const int cols = 27;
    Rng rng{uint64_t(rows)};
    Eigen::MatrixXf A(rows, cols);
    Eigen::VectorXf mean(rows), c(cols);
    for (int j = 0; j < cols; ++j)
      for (int i = 0; i < rows; ++i) A(i, j) = float(rng.normal());
    for (int i = 0; i < rows; ++i) mean(i) = float(100 * rng.uniform());
    for (int j = 0; j < cols; ++j) c(j) = float(rng.normal());
    const Eigen::VectorXf ref = mean + A * c;
    const simd::BasisF16 b = simd::pack_f16(A.data(), rows, cols);
    Eigen::VectorXf out(rows);
    simd::apply_f16(b, mean.data(), c.data(), out.data());
    // float16 keeps 11 bits: each term is off by at most 2^-11 of itself.
    const float bound = (A.cwiseAbs() * c.cwiseAbs()).maxCoeff() * (1.0f / 2048) + 1e-4f;
    CHECK((out - ref).cwiseAbs().maxCoeff() <= bound);
    CHECK((out - ref).cwiseAbs().maxCoeff() > 0 || rows == 1);  // it is the float16 path, not a copy
  }
}
