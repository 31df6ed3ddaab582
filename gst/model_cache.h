/* speechface elements: models are shared between instances, one load per file. */
#pragma once

#include <memory>
#include <string>

#include "speechface/model/model.h"

namespace speechface {
// The loaded model of `path`, shared with any other element using it; throws
// Error when it cannot be loaded.
std::shared_ptr<const Model> shared_model(const std::string &path);
}  // namespace speechface
