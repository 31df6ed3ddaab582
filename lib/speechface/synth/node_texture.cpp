#include "speechface/synth/node_texture.h"

#include "speechface/simd/simd.h"

namespace speechface {

void pca_texture(const Model::Derived &d, const VecF &mean, const VecF &c, VecF &g) {
  g.resize(mean.size());
  if (simd::active() == simd::Level::Avx2 && !d.Ag16.empty()) {
    simd::apply_f16(d.Ag16, mean.data(), c.data(), g.data());
    return;
  }
  g = mean;
  g.noalias() += d.Ag * c;  // eq. (2)
}

}  // namespace speechface
