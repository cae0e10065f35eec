#include <gtest/gtest.h>

#include "stardag/config.hpp"
#include "stardag/error.hpp"

namespace stardag {
namespace {

std::string error_of(const std::string& yaml, const std::vector<std::string>& sets = {}) {
  try {
    Config::from_yaml(yaml, "test.yaml", sets);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Config, DefaultsAndGivenValues) {
  Config c = Config::from_yaml("time: {end: 2.5}\nhydro: {gamma: 1.4}", "test.yaml");
  EXPECT_DOUBLE_EQ(c.real("time.end"), 2.5);
  EXPECT_DOUBLE_EQ(c.real("hydro.gamma"), 1.4);
  EXPECT_DOUBLE_EQ(c.real("hydro.neighbours"), 48.0);
  EXPECT_DOUBLE_EQ(c.real("units.length_cm"), 3.085678e21);
  EXPECT_TRUE(c.boolean("ics.periodic"));
  EXPECT_EQ(c.string("gravity.opening"), "relative");
  EXPECT_TRUE(c.given("time.end"));
  EXPECT_FALSE(c.given("hydro.neighbours"));
  EXPECT_FALSE(c.has("time.max_step"));  // derived, not yet resolved
}

TEST(Config, OverridesApplyAfterTheFile) {
  Config c =
      Config::from_yaml("time: {end: 1}", "test.yaml", {"time.end=3", "output.times=[0.5, 1.5]"});
  EXPECT_DOUBLE_EQ(c.real("time.end"), 3.0);
  EXPECT_EQ(c.real_list("output.times"), (std::vector<double>{0.5, 1.5}));
}

TEST(Config, UnknownKeySuggestsTheClosest) {
  const std::string e = error_of("hydro: {neighbors: 32}");
  EXPECT_NE(e.find("test.yaml"), std::string::npos) << e;
  EXPECT_NE(e.find("unknown key 'hydro.neighbors'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'hydro.neighbours'"), std::string::npos) << e;
  EXPECT_NE(error_of("gravity: {softnening: 0.1}").find("gravity.softening"), std::string::npos);
  EXPECT_NE(error_of("hydrro: {gamma: 1.4}").find("hydro.gamma"), std::string::npos);
}

TEST(Config, WrongTypesNameKeyValueAndFile) {
  std::string e = error_of("time: {end: soon}");
  EXPECT_NE(e.find("test.yaml: time.end: expected a number, got 'soon'"), std::string::npos) << e;
  e = error_of("ics: {periodic: maybe}");
  EXPECT_NE(e.find("ics.periodic: expected true or false"), std::string::npos) << e;
  e = error_of("gravity: {opening: sideways}");
  EXPECT_NE(e.find("'sideways' is not one of relative, geometric"), std::string::npos) << e;
  e = error_of("output: {times: [1, x]}");
  EXPECT_NE(e.find("output.times: expected a list of numbers"), std::string::npos) << e;
  e = error_of("hydro: 3");
  EXPECT_NE(e.find("section 'hydro' must be a map"), std::string::npos) << e;
}

TEST(Config, OutOfRangeValues) {
  EXPECT_NE(error_of("time: {end: -1}").find("time.end: -1 is out of range: must be >= 0"),
            std::string::npos);
  EXPECT_NE(error_of("hydro: {gamma: 1}").find("must be > 1"), std::string::npos);
  EXPECT_NE(error_of("hydro: {neighbours: 0}").find("hydro.neighbours"), std::string::npos);
  EXPECT_NE(error_of("hydro: {courant: .nan}").find("not a finite number"), std::string::npos);
  EXPECT_NE(error_of("output: {task_trace: -2}").find("output.task_trace"), std::string::npos);
}

TEST(Config, MalformedYamlGivesLine) {
  const std::string e = error_of("time:\n  end: [1, 2\n");
  EXPECT_NE(e.find("test.yaml: malformed YAML at line"), std::string::npos) << e;
}

// yaml-cpp keeps both entries of a repeated key; the run must not pick one silently.
TEST(Config, DuplicateKeysAndSectionsNameBothLines) {
  std::string e = error_of("ics:\n  n: 8\n  n: 6\n");
  EXPECT_NE(e.find("test.yaml: duplicate key 'ics.n' at line 3, column 3 (first given at line 2, "
                   "column 3)"),
            std::string::npos)
      << e;
  e = error_of("time: {end: 1}\nics: {n: 8, n: 6}\n");
  EXPECT_NE(e.find("duplicate key 'ics.n' at line 2, column 13 (first given at line 2, column 7)"),
            std::string::npos)
      << e;
  e = error_of("time: {end: 1}\nhydro: {gamma: 1.4}\ntime:\n  max_step: 0.1\n");
  EXPECT_NE(e.find("test.yaml: duplicate section 'time' at line 3, column 1 (first given at line "
                   "1, column 1)"),
            std::string::npos)
      << e;
  e = error_of("{time: {end: 1}, time: {end: 2}}");
  EXPECT_NE(e.find("duplicate section 'time' at line 1, column 18"), std::string::npos) << e;
  // An empty section counts as given.
  e = error_of("time:\ntime: {end: 1}\n");
  EXPECT_NE(e.find("duplicate section 'time' at line 2"), std::string::npos) << e;
}

// The command-line convention: a later --set of the same key wins, as --set wins over the file.
TEST(Config, LaterSetWins) {
  Config c = Config::from_yaml("time: {end: 1}", "test.yaml", {"time.end=2", "time.end=3"});
  EXPECT_DOUBLE_EQ(c.real("time.end"), 3.0);
}

// A list key given as [] or null is not given, also when it takes back the file's list.
TEST(Config, EmptyOrNullListIsNotGiven) {
  for (const std::string cleared : {"output.times=[]", "output.times=null", "output.times=~"}) {
    Config c = Config::from_yaml("output: {times: [0.05]}", "test.yaml",
                                 {cleared, "output.interval=0.025"});
    EXPECT_FALSE(c.given("output.times")) << cleared;
    EXPECT_FALSE(c.has("output.times")) << cleared;
    EXPECT_TRUE(c.given("output.interval")) << cleared;
  }
  EXPECT_FALSE(Config::from_yaml("output: {times: []}", "t").given("output.times"));
  EXPECT_FALSE(Config::from_yaml("output: {times: }", "t").given("output.times"));
  EXPECT_FALSE(Config::from_yaml("ics: {box_size: null}", "t").given("ics.box_size"));
  // A later --set gives the list again.
  Config c =
      Config::from_yaml("output: {times: [0.05]}", "t", {"output.times=[]", "output.times=[0.07]"});
  EXPECT_EQ(c.real_list("output.times"), std::vector<double>{0.07});
  // Scalar keys keep refusing null.
  EXPECT_NE(error_of("", {"output.interval=null"}).find("output.interval: expected a number"),
            std::string::npos);
}

TEST(Config, SetSyntax) {
  EXPECT_NE(error_of("", {"time.end"}).find("expected SECTION.KEY=VALUE"), std::string::npos);
  EXPECT_NE(error_of("", {"end=1"}).find("needs its section"), std::string::npos);
  EXPECT_NE(error_of("", {"time.ned=1"}).find("--set time.ned=1: unknown key"), std::string::npos);
}

TEST(Config, TaskTraceEvery) {
  EXPECT_EQ(Config::from_yaml("output: {task_trace: true}", "t").every("output.task_trace"), 1);
  EXPECT_EQ(Config::from_yaml("output: {task_trace: 5}", "t").every("output.task_trace"), 5);
  EXPECT_EQ(Config::from_yaml("", "t").every("output.task_trace"), 0);
}

TEST(Config, ResolvedYamlHasEveryKeyAndReloads) {
  Config c = Config::from_yaml("time: {end: 2}", "test.yaml");
  c.resolve("time.max_step", 0.02);
  const std::string text = c.resolved_yaml();
  for (const KeySpec& k : config_schema()) {
    // Keys of a module added since the seam are written only when it is on (written_when).
    if (!k.written_when.empty()) {
      EXPECT_FALSE(c.boolean(std::string(k.written_when))) << k.path;
      EXPECT_EQ(text.find(std::string(k.path.substr(0, k.path.find('.'))) + ":"), std::string::npos)
          << k.path;
      continue;
    }
    const std::string key(k.path.substr(k.path.find('.') + 1));
    EXPECT_NE(text.find(key + ":"), std::string::npos) << k.path;
  }
  // Nulls are "not set"; everything else must load back as the same configuration.
  YAML::Node loaded = YAML::Load(text);
  EXPECT_DOUBLE_EQ(loaded["time"]["max_step"].as<double>(), 0.02);
  EXPECT_DOUBLE_EQ(loaded["hydro"]["gamma"].as<double>(), 5.0 / 3.0);
  EXPECT_EQ(c.resolved_flat().at("time.end"), "2");
}

TEST(Config, GeneratorParametersLiveUnderIcs) {
  ASSERT_NE(find_generator("sedov"), nullptr);
  const std::string name(find_generator("sedov")->parameters.front().path);
  Config c =
      Config::from_yaml("ics: {generator: sedov}", "t",
                        {"ics." + name + "=" +
                         std::string(find_generator("sedov")->parameters.front().default_value)});
  EXPECT_TRUE(c.given("ics." + name));
  const std::string e = error_of("ics: {generator: sedov, not_a_parameter: 1}");
  EXPECT_NE(e.find("not a parameter of generator 'sedov'"), std::string::npos) << e;
  EXPECT_NE(error_of("ics: {generator: sedov}", {"ics.generator=sedvo"}).find("not one of"),
            std::string::npos);
}

TEST(Config, EditDistance) {
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3u);
  EXPECT_EQ(edit_distance("", "abc"), 3u);
  EXPECT_EQ(edit_distance("same", "same"), 0u);
}

}  // namespace
}  // namespace stardag
