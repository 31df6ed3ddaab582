#include "speechface/options.h"

#include "speechface/error.h"

namespace speechface {

int OptionTable::parse(const std::string &s) const {
  for (const OptionName &n : names)
    if (s == n.nick) return n.value;
  throw Error(std::string(what) + " must be " + choices() + ", not '" + s + "'");
}

const char *OptionTable::nick(int value) const {
  for (const OptionName &n : names)
    if (n.value == value) return n.nick;
  return "?";
}

std::string OptionTable::choices() const {
  std::string out;
  for (size_t i = 0; i < names.size(); ++i) {
    if (i) out += i + 1 == names.size() ? " or " : ", ";
    out += names[i].nick;
  }
  return out;
}

}  // namespace speechface
