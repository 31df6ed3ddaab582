#include "model_cache.h"

#include <map>
#include <mutex>

namespace speechface {

std::shared_ptr<const Model> shared_model(const std::string &path) {
  static std::mutex mutex;
  static std::map<std::string, std::weak_ptr<const Model>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto it = cache.find(path);
  if (it != cache.end())
    if (auto m = it->second.lock()) return m;
  auto m = load_model(path);
  cache[path] = m;
  return m;
}

}  // namespace speechface
