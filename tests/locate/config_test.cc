// The configuration files of `pallet locate` and of `pallet rack` / `check-volume`: every option
// round-trips by its name, the defaults file reads back as the defaults, and unknown keys, bad
// values and options that do not hold together are errors naming the file's line and the key.
#include <map>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "pallet/core/error.h"
#include "pallet/locate/config.h"
#include "pallet/rack/config.h"

namespace {

using namespace pallet;

// Dotted names and their values as a YAML file of nested maps ("a.b.c" -> a:\n  b:\n    c: v).
std::string Yaml(const std::map<std::string, std::string>& values) {
  std::string text;
  std::vector<std::string> open;
  for (const auto& [name, value] : values) {
    std::vector<std::string> parts;
    for (size_t begin = 0;;) {
      const size_t dot = name.find('.', begin);
      parts.push_back(name.substr(begin, dot - begin));
      if (dot == std::string::npos) break;
      begin = dot + 1;
    }
    size_t common = 0;
    while (common < open.size() && common + 1 < parts.size() && open[common] == parts[common]) {
      ++common;
    }
    for (size_t level = common; level + 1 < parts.size(); ++level) {
      text += std::string(2 * level, ' ') + parts[level] + ":\n";
    }
    open.assign(parts.begin(), parts.end() - 1);
    text += std::string(2 * (parts.size() - 1), ' ') + parts.back() + ": " + value + "\n";
  }
  return text;
}

// Values to try for an option other than its default, the likeliest to satisfy Check() first.
std::vector<std::string> OtherValues(const OptionInfo& o) {
  if (o.kind == "bool") return {o.value == "true" ? "false" : "true"};
  if (o.kind == "integer") {
    const int v = std::stoi(o.value);
    return {std::to_string(v + 1), std::to_string(v + 2), std::to_string(v - 1),
            std::to_string(v * 2)};
  }
  if (o.kind == "number") {
    const double v = std::stod(o.value);
    std::vector<std::string> values;
    for (const double f : {0.9, 1.1, 0.5, 2.0}) {
      if (v != 0) values.push_back(std::to_string(v * f));
    }
    for (const double d : {0.25, -0.25, 1.0, 1000.0}) values.push_back(std::to_string(v + d));
    return values;
  }
  if (o.kind.rfind("rect", 0) == 0) return {"[2, 3, 40, 50]"};
  // An enumeration: its other words.
  std::vector<std::string> words;
  for (size_t begin = 0; begin < o.kind.size();) {
    const size_t bar = o.kind.find(" | ", begin);
    const std::string word = o.kind.substr(begin, bar - begin);
    if (word != o.value) words.push_back(word);
    begin = bar == std::string::npos ? o.kind.size() : bar + 3;
  }
  return words;
}

std::vector<std::string> Values(const std::vector<OptionInfo>& options) {
  std::vector<std::string> values;
  for (const OptionInfo& o : options) values.push_back(o.value);
  return values;
}

std::string ErrorOf(const std::string& text) {
  try {
    ParseLocateConfig(text, "test.yaml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(ConfigTest, EveryOptionHasADistinctNameAKindAndAHelp) {
  const std::vector<OptionInfo> options = ListOptions();
  ASSERT_GT(options.size(), 150u);
  std::set<std::string> names;
  for (const OptionInfo& o : options) {
    EXPECT_TRUE(names.insert(o.name).second) << o.name;
    EXPECT_FALSE(o.kind.empty()) << o.name;
    EXPECT_FALSE(o.value.empty()) << o.name;
    EXPECT_TRUE(o.name.rfind("localizer.", 0) == 0 || o.name.rfind("pose_filter.", 0) == 0)
        << o.name;
  }
  // Units come from the names.
  for (const OptionInfo& o : options) {
    if (o.name.size() > 3 && o.name.compare(o.name.size() - 3, 3, "_mm") == 0) {
      EXPECT_EQ(o.unit, "mm") << o.name;
    }
  }
}

TEST(ConfigTest, DefaultsFileReadsBackAsTheDefaults) {
  const LocateConfig config = ParseLocateConfig(ConfigYaml(), "defaults.yaml");
  EXPECT_TRUE(ChangedOptions(config).empty());
  EXPECT_EQ(Values(ListOptions(config)), Values(ListOptions()));
  // An empty file changes nothing either.
  EXPECT_TRUE(ChangedOptions(ParseLocateConfig("", "empty.yaml")).empty());
  EXPECT_TRUE(ChangedOptions(ParseLocateConfig("# only a comment\n", "c.yaml")).empty());
}

// Each option set by its dotted name changes that option and no other (beside the one option an
// option may need with it, e.g. a matcher for a setting only it accepts), and the whole
// configuration written out reads back the same.
template <typename Config, typename Parse>
void EveryOptionRoundTrips(Parse parse,
                           const std::vector<std::map<std::string, std::string>>& companions) {
  int set = 0;
  const std::vector<OptionInfo> options = ListOptions(Config());
  for (const OptionInfo& o : options) {
    bool accepted = false;
    std::string last_error;
    for (const auto& companion : companions) {
      for (const std::string& value : OtherValues(o)) {
        if (accepted || companion.count(o.name)) break;
        std::map<std::string, std::string> values = companion;
        values[o.name] = value;
        Config config;
        try {
          config = parse(Yaml(values), "one.yaml");
        } catch (const InputError& e) {
          last_error = e.what();
          // Only Check() may refuse a well-formed value of the right kind.
          EXPECT_NE(last_error.find("do not hold together"), std::string::npos) << last_error;
          continue;
        }
        const std::vector<OptionInfo> changed = ChangedOptions(config);
        ASSERT_EQ(changed.size(), values.size()) << o.name << " = " << value;
        bool named = false;
        for (const OptionInfo& c : changed) named |= c.name == o.name;
        EXPECT_TRUE(named) << o.name;
        const Config again = parse(ConfigYaml(config), "again.yaml");
        EXPECT_EQ(Values(ListOptions(again)), Values(ListOptions(config))) << o.name;
        accepted = true;
      }
    }
    EXPECT_TRUE(accepted) << o.name << ": no other value accepted; last: " << last_error;
    set += accepted ? 1 : 0;
  }
  EXPECT_EQ(set, static_cast<int>(options.size()));
}

TEST(ConfigTest, EveryOptionRoundTripsByItsName) {
  EveryOptionRoundTrips<LocateConfig>(
      [](const std::string& text, const std::string& source) {
        return ParseLocateConfig(text, source);
      },
      {{}, {{"localizer.stereo.disparity.matcher", "block_matching"}}});
}

TEST(ConfigTest, EveryRackOptionRoundTripsByItsName) {
  EveryOptionRoundTrips<RackConfig>(
      [](const std::string& text, const std::string& source) {
        return ParseRackConfig(text, source);
      },
      {{},
       {{"volume.beam.stereo.disparity.matcher", "block_matching"}},
       {{"volume.disparity.matcher", "block_matching"}}});
}

// The rack's file holds the volume check's options and the beam's within them; the beam's
// expected edge is the command line's (--expect-mm), not an option.
TEST(ConfigTest, RackFileSetsTheBeamAndTheCheck) {
  const std::vector<OptionInfo> options = ListOptions(RackConfig());
  ASSERT_GT(options.size(), 150u);
  std::set<std::string> names;
  for (const OptionInfo& o : options) {
    EXPECT_TRUE(names.insert(o.name).second) << o.name;
    EXPECT_EQ(o.name.rfind("volume.", 0), 0u) << o.name;
  }
  EXPECT_TRUE(names.count("volume.beam.hidden_min_zncc"));
  EXPECT_TRUE(names.count("volume.right_view_check"));
  EXPECT_FALSE(names.count("volume.beam.expected_edge_m"));
  EXPECT_EQ(ListOptions(RackConfig())[0].name.rfind("volume.beam.", 0), 0u);

  const RackConfig config = ParseRackConfig(
      "volume:\n"
      "  beam: {hidden_min_zncc: 0.3, stereo: {disparity: {block_size_px: 11}}}\n"
      "  right_view_check: false\n",
      "rack.yaml");
  EXPECT_EQ(config.volume.beam.hidden_min_zncc, 0.3);
  EXPECT_EQ(config.volume.beam.stereo.disparity.block_size_px, 11);
  EXPECT_FALSE(config.volume.right_view_check);
  EXPECT_EQ(ChangedOptions(config).size(), 3u);
  const std::string json = ConfigJson(config, "rack.yaml");
  EXPECT_NE(json.find("\"volume.beam.hidden_min_zncc\": 0.3"), std::string::npos) << json;
  EXPECT_NE(json.find("\"volume.right_view_check\": false"), std::string::npos) << json;

  EXPECT_TRUE(ChangedOptions(ParseRackConfig(ConfigYaml(RackConfig()), "d.yaml")).empty());
  try {
    ParseRackConfig("volume:\n  beam:\n    hiden_min_zncc: 0.3\n", "typo.yaml");
    ADD_FAILURE() << "an unknown key was taken";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("typo.yaml:3:"), std::string::npos) << what;
    EXPECT_NE(what.find("under 'volume.beam'"), std::string::npos) << what;
  }
  EXPECT_THROW(ParseRackConfig("volume: {beam: {hidden_min_zncc: 2}}\n", "bad.yaml"), InputError);
  EXPECT_THROW(ReadRackConfig("/nonexistent/rack.yaml"), InputError);
}

TEST(ConfigTest, SeveralOptionsInOneFile) {
  const LocateConfig config = ParseLocateConfig(
      "localizer:\n"
      "  stereo:\n"
      "    disparity: {matcher: block_matching}\n"
      "  refinement:\n"
      "    max_iterations: 40\n"
      "pose_filter: {max_frames: 12, frames_to_restart: 3}\n",
      "three.yaml");
  EXPECT_EQ(config.localizer.stereo.disparity.matcher, DisparityOptions::Matcher::kBlockMatching);
  EXPECT_EQ(config.pose_filter.max_frames, 12);
  EXPECT_EQ(config.pose_filter.frames_to_restart, 3);
  const std::string json = ConfigJson(config, "three.yaml");
  EXPECT_NE(json.find("\"file\": \"three.yaml\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"localizer.stereo.disparity.matcher\": \"block_matching\""),
            std::string::npos)
      << json;
  EXPECT_NE(json.find("\"pose_filter.max_frames\": 12"), std::string::npos) << json;
  EXPECT_EQ(ConfigJson(LocateConfig(), ""), "{\"file\": null, \"changed\": {}}");
}

TEST(ConfigTest, UnknownKeysNameTheLineAndTheKnownKeys) {
  const std::string e = ErrorOf(
      "localizer:\n"
      "  stereo:\n"
      "    disparity:\n"
      "      block_size: 9\n");
  EXPECT_NE(e.find("test.yaml:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("localizer.stereo.disparity.block_size'"), std::string::npos) << e;
  EXPECT_NE(e.find("not an option"), std::string::npos) << e;
  EXPECT_NE(e.find("under 'localizer.stereo.disparity'"), std::string::npos) << e;
  EXPECT_NE(e.find("matcher"), std::string::npos) << e;

  const std::string top = ErrorOf("localiser:\n  min_found_score: 0.5\n");
  EXPECT_NE(top.find("test.yaml:2:"), std::string::npos) << top;
  EXPECT_NE(top.find("at the top level: localizer, pose_filter"), std::string::npos) << top;

  // A group given a value instead of a map.
  const std::string group = ErrorOf("localizer:\n  stereo: 3\n");
  EXPECT_NE(group.find("holds options"), std::string::npos) << group;
  EXPECT_NE(group.find("test.yaml:2:"), std::string::npos) << group;
}

TEST(ConfigTest, BadValuesNameTheLineAndTheKey) {
  const std::string word = ErrorOf("pose_filter:\n  max_frames: many\n");
  EXPECT_NE(word.find("test.yaml:2:"), std::string::npos) << word;
  EXPECT_NE(word.find("pose_filter.max_frames"), std::string::npos) << word;

  const std::string fraction = ErrorOf("pose_filter:\n  max_frames: 2.5\n");
  EXPECT_NE(fraction.find("pose_filter.max_frames"), std::string::npos) << fraction;

  const std::string matcher = ErrorOf("localizer: {stereo: {disparity: {matcher: fast}}}\n");
  EXPECT_NE(matcher.find("gradient_sad | block_matching | semi_global"), std::string::npos)
      << matcher;

  const std::string twice = ErrorOf("pose_filter:\n  max_frames: 3\n  max_frames: 4\n");
  EXPECT_NE(twice.find("twice"), std::string::npos) << twice;

  const std::string empty_value = ErrorOf("pose_filter:\n  max_frames:\n");
  EXPECT_NE(empty_value.find("has no value"), std::string::npos) << empty_value;

  const std::string not_map = ErrorOf("- 1\n- 2\n");
  EXPECT_NE(not_map.find("expected a map"), std::string::npos) << not_map;

  const std::string not_yaml = ErrorOf("pose_filter: {max_frames: 3\n");
  EXPECT_FALSE(not_yaml.empty());

  // Well-formed but refused by the options' Check().
  const std::string check = ErrorOf("pose_filter:\n  max_frames: 0\n");
  EXPECT_NE(check.find("do not hold together"), std::string::npos) << check;
}

TEST(ConfigTest, MissingFileIsAnInputError) {
  EXPECT_THROW(ReadLocateConfig("/nonexistent/config.yaml"), InputError);
}

}  // namespace
