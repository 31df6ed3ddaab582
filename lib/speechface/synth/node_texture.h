// speechface: how a node's shape-free texture is made for a frame.
//
// Today: the paper's texture PCA, eq. (2), g = ḡ + P_g Q_g c. This is where
// other ways to make a node's texture (from the speaker's own frames) go.
#pragma once

#include "speechface/model/model.h"

namespace speechface {

// eq. (2): g = ḡ + P_g Q_g c, with the float16 copy of P_g Q_g where the CPU
// runs the AVX2 kernel (half the bytes streamed per frame). g keeps its size
// after the first call, so the per-frame path allocates nothing.
void pca_texture(const Model::Derived &d, const VecF &mean, const VecF &c, VecF &g);

}  // namespace speechface
