#include "speechface/numerics.h"

#include <Eigen/Core>
#include <opencv2/core/utility.hpp>

namespace speechface {

void portable_numerics() {
  cv::setUseOptimized(false);
  Eigen::setCpuCacheSizes(32 * 1024, 1024 * 1024, 8 * 1024 * 1024);
}

}  // namespace speechface
