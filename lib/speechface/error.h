// speechface: errors raised at the library's boundaries.
//
// Every error carries what went wrong and where ("model.sfm: section 'TEXR'
// claims 9437184 bytes, 2097152 left"). The tools print what() on one line; the
// GStreamer element turns it into an ERROR message.
#pragma once

#include <stdexcept>
#include <string>

namespace speechface {

class Error : public std::runtime_error {
public:
  explicit Error(const std::string &what) : std::runtime_error(what) {}
};

}  // namespace speechface
