// speechface: the names of an enumerated option's values.
//
// Each enum's table lives next to the enum (synth/synth_options.h,
// model/model.h). The command-line tools, the recipe reader and the elements'
// GEnums all read them, so a value has one name and one description everywhere
// (docs/element.md, the tools' --help and recipes use the same words).
#pragma once

#include <string>
#include <vector>

namespace speechface {

struct OptionName {
  int value;
  const char *nick;         // what users type: "conditional"
  const char *description;  // one line, for --help and gst-inspect
};

struct OptionTable {
  const char *what;  // "mapping"
  std::vector<OptionName> names;
  // The value named s; throws Error "<what> must be a, b or c, not 's'".
  int parse(const std::string &s) const;
  const char *nick(int value) const;  // "?" for a value not in the table
  std::string choices() const;        // "paper or conditional"
};


}  // namespace speechface
