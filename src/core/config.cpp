#include "autopilot/core/config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>

namespace autopilot::core {

struct ConfigFile::Impl {
  std::string source_name;
  std::vector<std::string> files;
  toml::table table;
};

ConfigFile::ConfigFile(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ConfigFile::ConfigFile(ConfigFile&&) noexcept = default;
ConfigFile& ConfigFile::operator=(ConfigFile&&) noexcept = default;
ConfigFile::~ConfigFile() = default;
const std::string& ConfigFile::source_name() const { return impl_->source_name; }
const std::vector<std::string>& ConfigFile::files() const { return impl_->files; }

StatusOr<ConfigFile> ConfigFile::Parse(std::string_view text, const std::string& source_name) {
  auto impl = std::make_unique<Impl>();
  impl->source_name = source_name;
  impl->files = {source_name};
  try {
    impl->table = toml::parse(text, source_name);
  } catch (const toml::parse_error& err) {
    std::ostringstream m;
    m << source_name << ":" << err.source().begin.line << ":" << err.source().begin.column << ": "
      << err.description();
    return InvalidArgumentError(m.str());
  }
  return ConfigFile(std::move(impl));
}

namespace {

constexpr int kMaxOverlayDepth = 4;

// `over` onto `base`: a table merges key by key, anything else replaces. The nodes keep their
// source (file and line) for the reader's messages.
void MergeInto(toml::table& base, toml::table&& over) {
  for (auto&& [key, node] : over) {
    toml::table* into = base[key].as_table();
    if (into != nullptr && node.is_table()) {
      MergeInto(*into, std::move(*node.as_table()));
    } else {
      node.visit([&, &k = key](auto&& n) { base.insert_or_assign(k, std::move(n)); });
    }
  }
}

}  // namespace

StatusOr<ConfigFile> ConfigFile::LoadAt(const std::string& path, int depth) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return NotFoundError("cannot open config file " + path);
  std::ostringstream text;
  text << in.rdbuf();
  auto file = ConfigFile::Parse(text.str(), path);
  if (!file.ok()) return file;
  const toml::node* base = file->impl_->table.get(kOverlayOfKey);
  if (base == nullptr) return file;
  const auto base_path = base->value_exact<std::string>();
  if (!base_path) {
    return InvalidArgumentError(path + ":" + std::to_string(base->source().begin.line) + ": key '" +
                                kOverlayOfKey + "' must be a string");
  }
  if (depth >= kMaxOverlayDepth) {
    return InvalidArgumentError(path + ": '" + kOverlayOfKey + "' chains deeper than " +
                                std::to_string(kMaxOverlayDepth) + " files (a cycle?)");
  }
  const std::filesystem::path p(*base_path);
  const std::string resolved =
      p.is_absolute() ? p.string()
                      : (std::filesystem::path(path).parent_path() / p).lexically_normal().string();
  auto merged = LoadAt(resolved, depth + 1);
  if (!merged.ok()) {
    return Status(merged.status().code(), path + ": " + kOverlayOfKey + " = \"" + *base_path +
                                              "\": " + merged.status().message());
  }
  toml::table over = std::move(file->impl_->table);
  over.erase(kOverlayOfKey);
  MergeInto(merged->impl_->table, std::move(over));
  merged->impl_->source_name = path;
  merged->impl_->files.insert(merged->impl_->files.begin(), path);
  return merged;
}

StatusOr<ConfigFile> ConfigFile::Load(const std::string& path) { return LoadAt(path, 0); }

namespace {

const toml::node* AsNode(const void* p) { return static_cast<const toml::node*>(p); }

std::size_t EditDistance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// Collects every leaf key (a value or an array; tables are walked) with its line.
void Leaves(const toml::table& table, const std::string& prefix,
            std::vector<std::pair<std::string, const toml::node*>>* out) {
  for (const auto& [k, node] : table) {
    const std::string full =
        prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const toml::table* sub = node.as_table()) {
      Leaves(*sub, full, out);
    } else {
      out->emplace_back(full, &node);
    }
  }
}

std::string Quote(std::string_view key) { return "'" + std::string(key) + "'"; }

}  // namespace

const void* ConfigReader::Lookup(std::string_view key) const {
  const toml::table& table = file_.impl_->table;
  return table.at_path(key).node();
}

std::string ConfigReader::Where(const void* node) const {
  std::ostringstream m;
  if (node != nullptr && AsNode(node)->source().path) {
    m << *AsNode(node)->source().path << ":" << AsNode(node)->source().begin.line;
  } else {
    m << file_.source_name();
    if (node != nullptr) m << ":" << AsNode(node)->source().begin.line;
  }
  return m.str();
}

bool ConfigReader::Has(std::string_view key) const { return Lookup(key) != nullptr; }

std::string ConfigReader::FileOf(std::string_view key) const {
  const void* n = Lookup(key);
  if (n != nullptr && AsNode(n)->source().path) return *AsNode(n)->source().path;
  return file_.source_name();
}

std::vector<std::string> ConfigReader::Children(std::string_view key) {
  std::vector<std::string> out;
  const void* n = Lookup(key);
  if (n == nullptr) return out;
  const toml::table* table = AsNode(n)->as_table();
  if (table == nullptr) {
    TypeError(key, n, "a table");
    return out;
  }
  for (const auto& [k, node] : *table) out.emplace_back(k.str());
  return out;
}

void ConfigReader::TypeError(std::string_view key, const void* node, const char* expected) {
  std::ostringstream m;
  m << Where(node) << ": key " << Quote(key) << " must be " << expected << ", got "
    << AsNode(node)->type();
  errors_.push_back(m.str());
}

void ConfigReader::AddError(std::string_view key, const std::string& what) {
  errors_.push_back(Where(Lookup(key)) + ": key " + Quote(key) + " " + what);
}

void ConfigReader::Read(std::string_view key, bool* value) {
  known_.emplace(key);
  const void* n = Lookup(key);
  if (n == nullptr) return;
  if (auto v = AsNode(n)->value_exact<bool>()) {
    *value = *v;
  } else {
    TypeError(key, n, "a boolean");
  }
}

void ConfigReader::Read(std::string_view key, std::int64_t* value, std::int64_t min,
                        std::int64_t max) {
  known_.emplace(key);
  const void* n = Lookup(key);
  if (n == nullptr) return;
  const auto v = AsNode(n)->value_exact<std::int64_t>();
  if (!v) return TypeError(key, n, "an integer");
  if (*v < min || *v > max) {
    std::ostringstream m;
    m << Where(n) << ": key " << Quote(key) << " = " << *v << " is out of range [" << min << ", "
      << max << "]";
    errors_.push_back(m.str());
    return;
  }
  *value = *v;
}

void ConfigReader::Read(std::string_view key, int* value, int min, int max) {
  std::int64_t wide = *value;
  Read(key, &wide, min, max);
  *value = static_cast<int>(wide);
}

void ConfigReader::Read(std::string_view key, double* value, double min, double max) {
  known_.emplace(key);
  const void* n = Lookup(key);
  if (n == nullptr) return;
  const toml::node* node = AsNode(n);
  double v = 0;
  if (auto d = node->value_exact<double>()) {
    v = *d;
  } else if (auto i = node->value_exact<std::int64_t>()) {
    v = static_cast<double>(*i);
  } else {
    return TypeError(key, n, "a number");
  }
  if (!(v >= min && v <= max)) {
    std::ostringstream m;
    m << Where(n) << ": key " << Quote(key) << " = " << v << " is out of range [" << min << ", "
      << max << "]";
    errors_.push_back(m.str());
    return;
  }
  *value = v;
}

void ConfigReader::Read(std::string_view key, std::string* value) {
  known_.emplace(key);
  const void* n = Lookup(key);
  if (n == nullptr) return;
  if (auto v = AsNode(n)->value_exact<std::string>()) {
    *value = *v;
  } else {
    TypeError(key, n, "a string");
  }
}

void ConfigReader::ReadChoice(std::string_view key, std::string* value,
                              const std::vector<std::string>& choices) {
  std::string v = *value;
  const std::size_t before = errors_.size();
  Read(key, &v);
  if (errors_.size() != before) return;
  if (std::find(choices.begin(), choices.end(), v) == choices.end()) {
    std::string list;
    for (const auto& c : choices) list += (list.empty() ? "" : ", ") + c;
    errors_.push_back(Where(Lookup(key)) + ": key " + Quote(key) + " = \"" + v +
                      "\" is not one of: " + list);
    return;
  }
  *value = v;
}

void ConfigReader::Read(std::string_view key, std::vector<std::string>* value) {
  known_.emplace(key);
  const void* n = Lookup(key);
  if (n == nullptr) return;
  const toml::array* arr = AsNode(n)->as_array();
  if (arr == nullptr) return TypeError(key, n, "an array of strings");
  std::vector<std::string> out;
  for (const toml::node& e : *arr) {
    auto s = e.value_exact<std::string>();
    if (!s) return TypeError(key, &e, "an array of strings");
    out.push_back(*s);
  }
  *value = std::move(out);
}

Status ConfigReader::Finish() const {
  std::vector<std::string> all = errors_;
  std::vector<std::pair<std::string, const toml::node*>> leaves;
  Leaves(file_.impl_->table, "", &leaves);
  for (const auto& [key, node] : leaves) {
    if (known_.count(key) != 0) continue;
    std::string msg = Where(node) + ": unknown key " + Quote(key);
    std::string best;
    std::size_t best_d = std::string::npos;
    for (const auto& k : known_) {
      const std::size_t d = EditDistance(k, key);
      if (d < best_d) {
        best_d = d;
        best = k;
      }
    }
    if (!best.empty() && best_d <= std::max<std::size_t>(2, key.size() / 4))
      msg += " (did you mean " + Quote(best) + "?)";
    all.push_back(msg);
  }
  if (all.empty()) return Status::Ok();
  std::string joined;
  for (const auto& e : all) joined += (joined.empty() ? "" : "\n") + e;
  return InvalidArgumentError(joined);
}

}  // namespace autopilot::core
