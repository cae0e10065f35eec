#pragma once
// The YAML configuration: a schema of typed, documented keys (config_schema.cpp) and the
// values of one run, validated against it. Every key is addressed by its dotted path,
// "section.key". Values a user did not give fall back to the schema default; "derived"
// defaults (box size from the IC header, ...) are filled in by whoever knows them, through
// resolve(), so that the resolved configuration written with every output is complete.
#include <yaml-cpp/yaml.h>

#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace stardag {

enum class KeyType {
  boolean,
  integer,
  real,
  string,
  choice,           // one of KeySpec::choices
  real_list,        // a YAML sequence of numbers
  bool_or_integer,  // false, true, or a positive integer (e.g. "every N steps")
};

struct KeySpec {
  std::string_view path{};  // "section.key"
  KeyType type{};
  std::string_view default_value{};  // YAML text; empty: no default (see `derived`/`required`)
  std::string_view doc{};
  std::optional<double> min{};  // inclusive unless min_exclusive
  std::optional<double> max{};
  bool min_exclusive = false;
  std::vector<std::string_view> choices{};
  bool required = false;       // must be given (checked by the code that needs it)
  std::string_view derived{};  // how the default is derived when there is no literal one
  // Non-empty: a boolean key (a module's `enabled`); this key is written to used_config.yaml
  // and the snapshots' /Parameters only when that one is true, so that runs without a module
  // added later write what they wrote before it existed.
  std::string_view written_when{};
};

// A built-in initial-condition problem: its name, what it sets up, and its parameters
// (given as ics.<name> in a run config, or --set <name>=<value> to `stardag ic`).
struct GeneratorSpec {
  std::string_view name;
  std::string_view doc;
  std::vector<KeySpec> parameters;  // paths are the bare parameter names
};

// Every key: the engine's, with the modules' sections installed once at start-up by the
// engine (stardag::install_modules) between the physical set-up (units, ics, time) and the
// engine's own (tasks, domain, output). Throws std::logic_error before that.
std::span<const KeySpec> config_schema();
void install_module_keys(std::span<const std::span<const KeySpec>> sections);
std::span<const GeneratorSpec> generator_schema();
const GeneratorSpec* find_generator(std::string_view name);

class Config {
 public:
  // `overrides` are "section.key=value" strings from --set, applied after the file.
  static Config from_file(const std::string& path, const std::vector<std::string>& overrides = {});
  static Config from_yaml(const std::string& yaml_text, const std::string& source_name,
                          const std::vector<std::string>& overrides = {});

  const std::string& source() const { return source_; }

  // True when the user gave the key, or it has a literal default, or it was resolved.
  bool has(std::string_view path) const;
  bool given(std::string_view path) const;  // the user set it (file or --set)

  bool boolean(std::string_view path) const;
  long long integer(std::string_view path) const;
  double real(std::string_view path) const;
  std::string string(std::string_view path) const;
  std::vector<double> real_list(std::string_view path) const;
  // bool_or_integer keys: 0 = off, 1 = every step, N = every N-th step.
  long long every(std::string_view path) const;

  // Fill in a derived default (or replace a value with its resolved form).
  void resolve(std::string_view path, const YAML::Node& value);
  void resolve(std::string_view path, double value);
  void resolve(std::string_view path, bool value);

  // Raise the contract's error if a required key is missing: "<file>: <path> is required ...".
  void require(std::string_view path, std::string_view because) const;
  [[noreturn]] void fail_value(std::string_view path, std::string_view why) const;

  // Every key with its value (given, default or resolved) as YAML, for used_config.yaml and
  // the snapshot's /Parameters group.
  std::string resolved_yaml() const;
  std::map<std::string, std::string> resolved_flat() const;

 private:
  Config() = default;
  const KeySpec* spec(std::string_view path) const;
  const YAML::Node* lookup(std::string_view path) const;
  YAML::Node value(std::string_view path) const;  // given, resolved or default
  std::vector<std::pair<std::string, YAML::Node>> resolved_entries() const;

  std::string source_;
  const GeneratorSpec* generator_ = nullptr;
  std::map<std::string, YAML::Node, std::less<>> given_;
  std::map<std::string, YAML::Node, std::less<>> resolved_;
};

// Levenshtein distance, for "did you mean" suggestions.
std::size_t edit_distance(std::string_view a, std::string_view b);

}  // namespace stardag
