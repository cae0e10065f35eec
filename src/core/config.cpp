#include "stardag/config.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>

#include "stardag/error.hpp"

namespace stardag {
namespace {

// A config is a few kilobytes; the bound stops a wrong path (a data file, a device) from being
// read into memory whole.
constexpr std::size_t kMaxConfigBytes = std::size_t{16} << 20;

struct RawValue {
  std::string path;
  YAML::Node value;
  std::string origin;  // "<file>" or "--set a.b=c", for messages
};

std::string scalar_text(const YAML::Node& node) {
  if (node.IsScalar()) return node.Scalar();
  YAML::Emitter out;
  out << YAML::Flow << node;
  return out.c_str();
}

const KeySpec* find_key(std::span<const KeySpec> keys, std::string_view path) {
  for (const KeySpec& k : keys)
    if (k.path == path) return &k;
  return nullptr;
}

std::string_view section_of(std::string_view path) { return path.substr(0, path.find('.')); }

// Valid names a misspelt one may have meant: every schema path, plus the parameters of the
// chosen generator as ics.<name>.
std::vector<std::string> valid_paths(const GeneratorSpec* generator) {
  std::vector<std::string> paths;
  for (const KeySpec& k : config_schema()) paths.emplace_back(k.path);
  if (generator)
    for (const KeySpec& k : generator->parameters) paths.push_back("ics." + std::string(k.path));
  return paths;
}

std::string suggestion(std::string_view path, const GeneratorSpec* generator) {
  std::string best;
  std::size_t best_distance = std::string::npos;
  for (const std::string& candidate : valid_paths(generator)) {
    std::size_t d = edit_distance(path, candidate);
    // A key in the wrong section ("hydro.softening") is found by its last part too.
    const std::string_view tail = std::string_view(candidate).substr(candidate.find('.') + 1);
    const std::string_view path_tail = path.substr(path.find('.') + 1);
    d = std::min(d, edit_distance(path_tail, tail) + 1);
    if (d < best_distance) {
      best_distance = d;
      best = candidate;
    }
  }
  if (best_distance <= std::max<std::size_t>(3, path.size() / 3))
    return fmt::format(" (did you mean '{}'?)", best);
  return "";
}

bool is_integer_text(const std::string& s) {
  if (s.empty()) return false;
  std::size_t i = (s[0] == '-' || s[0] == '+') ? 1 : 0;
  if (i == s.size()) return false;
  return std::all_of(s.begin() + i, s.end(), [](char c) { return c >= '0' && c <= '9'; });
}

std::optional<double> as_number(const YAML::Node& node) {
  if (!node.IsScalar()) return std::nullopt;
  double v;
  if (!YAML::convert<double>::decode(node, v)) return std::nullopt;
  return v;
}

std::optional<bool> as_bool(const YAML::Node& node) {
  if (!node.IsScalar()) return std::nullopt;
  const std::string s = node.Scalar();
  if (s == "true" || s == "True" || s == "TRUE" || s == "yes" || s == "on") return true;
  if (s == "false" || s == "False" || s == "FALSE" || s == "no" || s == "off") return false;
  return std::nullopt;
}

std::string range_text(const KeySpec& k) {
  std::string text;
  if (k.min) text += fmt::format("{} {:g}", k.min_exclusive ? ">" : ">=", *k.min);
  if (k.max) text += fmt::format("{}<= {:g}", text.empty() ? "" : " and ", *k.max);
  return text;
}

std::string join(const std::vector<std::string_view>& items) {
  std::string out;
  for (std::size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + std::string(items[i]);
  return out;
}

// Checks a value against its key's type and range; returns the error text, empty if valid.
std::string check_value(const KeySpec& k, const YAML::Node& node) {
  const std::string text = scalar_text(node);
  auto check_range = [&](double v) -> std::string {
    if (!std::isfinite(v)) return fmt::format("'{}' is not a finite number", text);
    const bool below = k.min && (k.min_exclusive ? v <= *k.min : v < *k.min);
    const bool above = k.max && v > *k.max;
    if (below || above) return fmt::format("{} is out of range: must be {}", text, range_text(k));
    return "";
  };
  switch (k.type) {
    case KeyType::boolean:
      if (!as_bool(node)) return fmt::format("expected true or false, got '{}'", text);
      return "";
    case KeyType::integer:
      if (!node.IsScalar() || !is_integer_text(node.Scalar()))
        return fmt::format("expected an integer, got '{}'", text);
      return check_range(static_cast<double>(node.as<long long>()));
    case KeyType::real: {
      auto v = as_number(node);
      if (!v) return fmt::format("expected a number, got '{}'", text);
      return check_range(*v);
    }
    case KeyType::string:
      if (!node.IsScalar() || node.Scalar().empty())
        return fmt::format("expected a non-empty string, got '{}'", text);
      return "";
    case KeyType::choice: {
      if (!node.IsScalar())
        return fmt::format("expected one of {}, got '{}'", join(k.choices), text);
      if (std::find(k.choices.begin(), k.choices.end(), node.Scalar()) == k.choices.end())
        return fmt::format("'{}' is not one of {}", text, join(k.choices));
      return "";
    }
    case KeyType::real_list: {
      if (node.IsScalar()) {
        auto v = as_number(node);
        if (!v) return fmt::format("expected a number or a list of numbers, got '{}'", text);
        return check_range(*v);
      }
      if (!node.IsSequence() || node.size() == 0)
        return fmt::format("expected a list of numbers, got '{}'", text);
      for (const auto& item : node) {
        auto v = as_number(item);
        if (!v) return fmt::format("expected a list of numbers, got '{}'", text);
        if (auto e = check_range(*v); !e.empty()) return e;
      }
      return "";
    }
    case KeyType::bool_or_integer:
      if (as_bool(node)) return "";
      if (node.IsScalar() && is_integer_text(node.Scalar()) && node.as<long long>() >= 0) return "";
      return fmt::format("expected true, false or a number of steps >= 0, got '{}'", text);
  }
  return "";
}

YAML::Node parse_yaml(const std::string& text, const std::string& source) {
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    fail("{}: malformed YAML at line {}, column {}: {}", source, e.mark.line + 1, e.mark.column + 1,
         e.msg);
  }
}

std::string position(const YAML::Mark& mark) {
  return fmt::format("line {}, column {}", mark.line + 1, mark.column + 1);
}

// yaml-cpp keeps every entry of a map whose key is repeated, and a lookup finds the first
// while iterating sees them all: either silently drops a value the user wrote. A repeated key
// is therefore an error, as an unknown one is. Map keys are names (checked by the caller).
void reject_duplicates(const YAML::Node& map, const std::string& prefix, const std::string& source,
                       std::string_view what) {
  std::map<std::string, YAML::Mark, std::less<>> seen;
  for (const auto& item : map) {
    if (!item.first.IsScalar()) continue;
    const std::string& name = item.first.Scalar();
    const auto [first, inserted] = seen.emplace(name, item.first.Mark());
    if (!inserted)
      fail("{}: duplicate {} '{}{}' at {} (first given at {})", source, what, prefix, name,
           position(item.first.Mark()), position(first->second));
  }
}

void flatten(const YAML::Node& node, const std::string& prefix, const std::string& source,
             std::vector<RawValue>& out) {
  for (const auto& item : node)
    if (!item.first.IsScalar()) fail("{}: a key under '{}' is not a name", source, prefix);
  reject_duplicates(node, prefix + ".", source, "key");
  for (const auto& item : node)
    out.push_back({prefix + "." + item.first.Scalar(), item.second, source});
}

}  // namespace

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t above = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] != b[j - 1])});
      diagonal = above;
    }
  }
  return row[b.size()];
}

const GeneratorSpec* find_generator(std::string_view name) {
  for (const GeneratorSpec& g : generator_schema())
    if (g.name == name) return &g;
  return nullptr;
}

Config Config::from_file(const std::string& path, const std::vector<std::string>& overrides) {
  // O_NONBLOCK: opening a FIFO does not wait for a writer; fstat then says what was opened,
  // with no window for the name to be swapped between a check and the open.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) fail("cannot read config file {}: {}", path, std::strerror(errno));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  struct stat info {};
  if (::fstat(fd, &info) != 0) fail("cannot read config file {}: {}", path, std::strerror(errno));
  if (S_ISDIR(info.st_mode)) fail("cannot read config file {}: it is a directory", path);
  if (!S_ISREG(info.st_mode))
    fail("cannot read config file {}: it is not a regular file but {}", path,
         S_ISCHR(info.st_mode)    ? "a character device"
         : S_ISBLK(info.st_mode)  ? "a block device"
         : S_ISFIFO(info.st_mode) ? "a pipe"
         : S_ISSOCK(info.st_mode) ? "a socket"
                                  : "a special file");
  const auto too_large = [&] {
    fail("cannot read config file {}: it is larger than {} MiB, the most a config may hold", path,
         kMaxConfigBytes >> 20);
  };
  if (static_cast<std::uintmax_t>(info.st_size) > kMaxConfigBytes) too_large();
  // The read is bounded too, in case the file grows after fstat.
  std::string text;
  char buffer[1 << 16];
  while (true) {
    const ssize_t got = ::read(fd, buffer, sizeof buffer);
    if (got < 0 && errno == EINTR) continue;
    if (got < 0) fail("cannot read config file {}: {}", path, std::strerror(errno));
    if (got == 0) break;
    text.append(buffer, static_cast<std::size_t>(got));
    if (text.size() > kMaxConfigBytes) too_large();
  }
  return from_yaml(text, path, overrides);
}

Config Config::from_yaml(const std::string& yaml_text, const std::string& source_name,
                         const std::vector<std::string>& overrides) {
  Config config;
  config.source_ = source_name;
  const YAML::Node root = parse_yaml(yaml_text, source_name);

  std::vector<RawValue> raw;
  if (root.IsDefined() && !root.IsNull()) {
    if (!root.IsMap()) fail("{}: the config must be a map of sections", source_name);
    reject_duplicates(root, "", source_name, "section");
    for (const auto& section : root) {
      if (!section.first.IsScalar())
        fail("{}: a section name at {} is not a name", source_name, position(section.first.Mark()));
      const std::string name = section.first.Scalar();
      if (section.second.IsNull()) continue;
      if (!section.second.IsMap())
        fail("{}: section '{}' must be a map of keys, got '{}'", source_name, name,
             scalar_text(section.second));
      flatten(section.second, name, source_name, raw);
    }
  }
  for (const std::string& text : overrides) {
    const auto eq = text.find('=');
    if (eq == std::string::npos || eq == 0 || eq + 1 == text.size())
      fail("--set {}: expected SECTION.KEY=VALUE", text);
    const std::string path = text.substr(0, eq);
    if (path.find('.') == std::string::npos)
      fail("--set {}: expected SECTION.KEY=VALUE (the key needs its section)", text);
    raw.push_back({path, parse_yaml(text.substr(eq + 1), "--set " + text), "--set " + text});
  }

  // The generator decides which further ics.* keys exist, so it is taken first.
  const GeneratorSpec* generator = nullptr;
  for (const RawValue& r : raw) {
    if (r.path != "ics.generator") continue;
    const std::string error = check_value(*find_key(config_schema(), r.path), r.value);
    if (!error.empty()) fail("{}: ics.generator: {}", r.origin, error);
    generator = find_generator(r.value.Scalar());
  }
  for (const RawValue& r : raw) {
    const KeySpec* key = find_key(config_schema(), r.path);
    if (!key && generator && section_of(r.path) == "ics")
      key = find_key(generator->parameters, std::string_view(r.path).substr(4));
    if (!key) {
      if (section_of(r.path) == "ics" && generator)
        fail("{}: unknown key '{}': not a parameter of generator '{}'{}", r.origin, r.path,
             generator->name, suggestion(r.path, generator));
      fail("{}: unknown key '{}'{}", r.origin, r.path, suggestion(r.path, generator));
    }
    // For a list, [] or null is "no list given", and takes back one given before: a shipped
    // config's output.times can then give way to --set output.interval=... .
    if (key->type == KeyType::real_list &&
        (r.value.IsNull() || (r.value.IsSequence() && r.value.size() == 0))) {
      config.given_.erase(r.path);
      continue;
    }
    const std::string error = check_value(*key, r.value);
    if (!error.empty()) fail("{}: {}: {}", r.origin, r.path, error);
    config.given_[r.path] = YAML::Clone(r.value);
  }
  config.generator_ = generator;
  return config;
}

const KeySpec* Config::spec(std::string_view path) const {
  if (const KeySpec* k = find_key(config_schema(), path)) return k;
  if (generator_ && section_of(path) == "ics")
    return find_key(generator_->parameters, path.substr(4));
  return nullptr;
}

const YAML::Node* Config::lookup(std::string_view path) const {
  if (auto it = resolved_.find(path); it != resolved_.end()) return &it->second;
  if (auto it = given_.find(path); it != given_.end()) return &it->second;
  return nullptr;
}

YAML::Node Config::value(std::string_view path) const {
  if (const YAML::Node* node = lookup(path)) return *node;
  const KeySpec* k = spec(path);
  if (!k) fail("internal: no config key '{}'", path);
  if (k->default_value.empty()) fail("{}: {} is required", source_, path);
  return YAML::Load(std::string(k->default_value));
}

bool Config::has(std::string_view path) const {
  if (lookup(path)) return true;
  const KeySpec* k = spec(path);
  return k && !k->default_value.empty();
}

bool Config::given(std::string_view path) const { return given_.count(path) > 0; }

bool Config::boolean(std::string_view path) const { return *as_bool(value(path)); }
long long Config::integer(std::string_view path) const { return value(path).as<long long>(); }
double Config::real(std::string_view path) const { return *as_number(value(path)); }
std::string Config::string(std::string_view path) const { return value(path).Scalar(); }

std::vector<double> Config::real_list(std::string_view path) const {
  const YAML::Node node = value(path);
  if (node.IsScalar()) return {*as_number(node)};
  std::vector<double> out;
  for (const auto& item : node) out.push_back(*as_number(item));
  return out;
}

long long Config::every(std::string_view path) const {
  const YAML::Node node = value(path);
  if (auto b = as_bool(node)) return *b ? 1 : 0;
  return node.as<long long>();
}

void Config::resolve(std::string_view path, const YAML::Node& value) {
  const KeySpec* k = spec(path);
  if (!k) fail("internal: resolving unknown config key '{}'", path);
  const std::string error = check_value(*k, value);
  if (!error.empty()) fail("{}: {}: {}", source_, path, error);
  resolved_[std::string(path)] = YAML::Clone(value);
}
void Config::resolve(std::string_view path, double value) {
  resolve(path, YAML::Node(fmt::format("{:.17g}", value)));
}
void Config::resolve(std::string_view path, bool value) {
  resolve(path, YAML::Node(value ? "true" : "false"));
}

void Config::require(std::string_view path, std::string_view because) const {
  if (!has(path)) fail("{}: {} is required {}", source_, path, because);
}

void Config::fail_value(std::string_view path, std::string_view why) const {
  const YAML::Node* node = lookup(path);
  fail("{}: {}{}: {}", source_, path, node ? " = " + scalar_text(*node) : std::string(), why);
}

std::vector<std::pair<std::string, YAML::Node>> Config::resolved_entries() const {
  std::vector<std::pair<std::string, YAML::Node>> out;
  auto add = [&](const std::string& path) {
    const YAML::Node* node = lookup(path);
    const KeySpec* k = spec(path);
    if (node)
      out.emplace_back(path, *node);
    else if (k && !k->default_value.empty())
      out.emplace_back(path, YAML::Load(std::string(k->default_value)));
    else
      out.emplace_back(path, YAML::Node());  // no value: written as null
  };
  // Generator parameters follow the schema's own ics keys so each section stays in one piece.
  const auto schema = config_schema();
  for (std::size_t i = 0; i < schema.size(); ++i) {
    if (!schema[i].written_when.empty() && !boolean(std::string(schema[i].written_when))) continue;
    add(std::string(schema[i].path));
    const bool last_ics_key = section_of(schema[i].path) == "ics" &&
                              (i + 1 == schema.size() || section_of(schema[i + 1].path) != "ics");
    if (last_ics_key && generator_)
      for (const KeySpec& k : generator_->parameters) add("ics." + std::string(k.path));
  }
  return out;
}

std::string Config::resolved_yaml() const {
  YAML::Emitter out;
  out << YAML::Comment("stardag " STARDAG_VERSION " (" STARDAG_GIT_COMMIT
                       "): every key with the value this run used; null = not set");
  out << YAML::BeginMap;
  std::string open_section;
  for (const auto& [path, node] : resolved_entries()) {
    const std::string section(section_of(path));
    if (section != open_section) {
      if (!open_section.empty()) out << YAML::EndMap;
      out << YAML::Key << section << YAML::Value << YAML::BeginMap;
      open_section = section;
    }
    out << YAML::Key << path.substr(section.size() + 1) << YAML::Value;
    if (node.IsSequence())
      out << YAML::Flow << node;
    else if (node.IsNull())
      out << YAML::Null;
    else
      out << node;
  }
  if (!open_section.empty()) out << YAML::EndMap;
  out << YAML::EndMap;
  return std::string(out.c_str()) + "\n";
}

std::map<std::string, std::string> Config::resolved_flat() const {
  std::map<std::string, std::string> out;
  for (const auto& [path, node] : resolved_entries())
    out[path] = node.IsNull() ? "null" : scalar_text(node);
  return out;
}

}  // namespace stardag
