// The synthesis options' one table (speechface/synth/synth_options.h): its
// defaults and paper values lie in its ranges, validate() holds to them,
// values written as the table writes them read back the same, and
// docs/element.md has a row for each option as the table describes it.
#include <fstream>
#include <set>
#include <sstream>
#include <string>

#include "check.h"
#include "speechface/error.h"
#include "speechface/synth/synth_options.h"

using namespace speechface;

static std::string g_docs;  // docs/element.md

TEST(defaults_and_paper_values_lie_in_the_ranges) {
  std::set<std::string> names;
  for (const SynthOptionSpec &o : synth_option_table()) {
    CHECK(names.insert(o.name).second);  // one name each
    const std::string blurb = o.blurb;
    CHECK(!blurb.empty() && blurb.find('\n') == std::string::npos && blurb.size() <= 110);
    CHECK((o.type == OptionType::Enum) == (o.names != nullptr));
    for (double v : {o.default_value(), o.in_paper ? o.paper : o.default_value()}) {
      if (o.type == OptionType::Int || o.type == OptionType::Double) CHECK((v >= o.lo && v <= o.hi) || (o.word && v == o.word_value));
      CHECK(o.parse(o.format(v)) == v);  // written as the table writes it, read back the same
    }
  }
  SynthOptions d;
  d.validate();
  SynthOptions p;
  apply_paper(p);
  p.validate();
  CHECK(p.mapping == Mapping::Paper && p.selection == Selection::Hard && !p.feather && !p.rest_pose &&
        p.energy_drive == 0 && p.quiet_rest == 0 && p.vad == 0 && p.eyes == Eyes::Speech &&
        p.texture == MouthTexture::Pca && p.shared_motion == 0 && p.clamp_sd == 3 && p.mouth_node);
  std::printf("  %zu options, %zu of them on the elements\n", synth_option_table().size(),
              size_t(std::count_if(synth_option_table().begin(), synth_option_table().end(),
                                   [](const SynthOptionSpec &o) { return o.element; })));
}

TEST(the_paper_fixes_no_smoothing) {
  // The elements read smoothing on every buffer as the value set
  // (SynthSettings::smoothing, gst/synth_props.h), not through the paper
  // switch: that holds while the paper fixes none.
  const SynthOptionSpec *s = find_synth_option("smoothing");
  CHECK(s != nullptr);
  CHECK(s && !s->in_paper);
  CHECK(s && s->element);
}

TEST(validate_refuses_each_value_outside_its_range_by_name) {
  int refused = 0, numeric = 0;
  for (const SynthOptionSpec &o : synth_option_table()) {
    if (o.type != OptionType::Int && o.type != OptionType::Double) continue;
    ++numeric;
    for (double v : {o.lo - 1, o.hi + 1}) {
      // Values the field cannot hold: the blink seed is unsigned, and
      // shared-motion's setter makes any negative value auto (-1).
      const std::string n = o.name;
      if (v < o.lo && (n == "blink-seed" || n == "shared-motion")) continue;
      SynthOptions s;
      o.set(s, v);
      CHECK(o.get(s) == v);
      CHECK_THROWS_WITH(s.validate(), o.name);
      ++refused;
    }
    CHECK_THROWS_WITH(o.parse(std::to_string(o.hi + 1)), o.name);
    CHECK_THROWS_WITH(o.parse("many"), o.name);
  }
  std::printf("  %d out-of-range values refused over %d numeric options\n", refused, numeric);
  CHECK(refused == 2 * numeric - 2);
  SynthOptions even;
  even.smoothing = 4;
  CHECK_THROWS_WITH(even.validate(), "smoothing must be odd");
  SynthOptions nan;
  nan.gate_db = NAN;
  CHECK_THROWS_WITH(nan.validate(), "gate-db");
  CHECK_THROWS_WITH(find_synth_option("mapping")->parse("eq11"), "mapping must be paper or conditional");
  CHECK_THROWS_WITH(find_synth_option("feather")->parse("maybe"), "feather must be true or false");
  CHECK(find_synth_option("shared-motion")->parse("auto") == -1);
  CHECK(find_synth_option("no-such-option") == nullptr);
}

TEST(to_string_names_every_option) {
  SynthOptions o;
  o.clamp_sd = 2.5;
  o.eyes = Eyes::Open;
  const std::string s = o.to_string();
  for (const SynthOptionSpec &t : synth_option_table())
    CHECK(s.find(std::string(t.name) + "=") != std::string::npos);
  CHECK(s.find("clamp-sd=2.5") != std::string::npos && s.find("eyes=open") != std::string::npos &&
        s.find("shared-motion=auto") != std::string::npos);
}

// docs/element.md describes each option as the table does: an element
// option in the speechface property table, "| `name` | RANGE (DEFAULT) | ...
// | BLURB |"; every option in the reference of all options, "| `name` |
// RANGE (DEFAULT; paper P) | BLURB |".
TEST(the_element_reference_is_the_table) {
  CHECK(!g_docs.empty());
  std::vector<std::string> lines;
  std::istringstream in(g_docs);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  int element_rows = 0, reference_rows = 0;
  for (const SynthOptionSpec &o : synth_option_table()) {
    const std::string head = "| `" + std::string(o.name) + "` | ";
    std::string range = o.range_text();
    if (o.word) range += " or `" + std::string(o.word) + "`";
    const std::string def = "`" + o.format(o.default_value()) + "`";
    const std::string paper = o.in_paper ? "; paper `" + o.format(o.paper) + "`" : "";
    const std::string ref = head + range + " (" + def + paper + ") | " + o.blurb + " |";
    const std::string elem_start = head + range + " (" + def + ") | ", elem_end = "| " + std::string(o.blurb) + " |";
    bool in_ref = false, in_elem = false;
    for (const std::string &l : lines) {
      in_ref |= l == ref;
      in_elem |= l.rfind(elem_start, 0) == 0 && l.size() >= elem_end.size() &&
                 l.compare(l.size() - elem_end.size(), elem_end.size(), elem_end) == 0;
    }
    if (!in_ref) std::printf("  docs/element.md lacks the reference row\n%s\n", ref.c_str());
    if (o.element && !in_elem)
      std::printf("  docs/element.md lacks the property row\n%sNULL, READY %s\n", elem_start.c_str(), elem_end.c_str());
    reference_rows += in_ref;
    element_rows += o.element && in_elem;
    CHECK(in_ref);
    CHECK(!o.element || in_elem);
  }
  std::printf("  docs/element.md: %d property rows, %d reference rows, as the table has them\n", element_rows,
              reference_rows);
}

int main(int argc, char **argv) {
  if (argc < 2) { std::printf("usage: test-option-table docs/element.md\n"); return 2; }
  std::ifstream f(argv[1]);
  std::ostringstream s;
  s << f.rdbuf();
  g_docs = s.str();
  return check::run_all();
}
