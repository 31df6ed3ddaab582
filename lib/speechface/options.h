// speechface: the names of the enumerated options, one table each.
//
// The command-line tools, the recipe reader and the elements' GEnums all read
// these tables, so a value has one name and one description everywhere
// (docs/element.md, the tools' --help and recipes use the same words).
// Values are the enums' integers: Mapping, Selection, Eyes, MouthTexture (synth/synthesizer.h),
// FeatureNorm and Photometric (model/model.h).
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

const OptionTable &mapping_names();
const OptionTable &selection_names();
const OptionTable &eyes_names();
const OptionTable &texture_names();
const OptionTable &motion_range_names();
const OptionTable &feature_norm_names();
const OptionTable &photometric_names();

}  // namespace speechface
