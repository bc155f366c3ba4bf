#pragma once
// The strict config reader. A config file (TOML) is read once at start-up: every module reads
// its keys through a ConfigReader, and Finish() fails if any key of the file was not read (an
// unknown or misspelt key, with a suggestion), or if a value had the wrong type or was out of
// range. Every message names the key, the file and the line. Keys absent from the file keep
// the defaults of the Options structs they fill.
// A file may be an overlay: `overlay_of = "robot.toml"` (relative to its own folder) loads that
// file first and then this one over it, table by table, so the overlay names only what differs;
// every message still names the file and line a key came from.
// Thread-safety: start-up only (one thread).

#include <cstdint>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/core/status.hpp"

namespace autopilot::core {

inline constexpr const char* kOverlayOfKey = "overlay_of";

class ConfigFile {
 public:
  // Parse errors name the file, the line and the column.
  static StatusOr<ConfigFile> Load(const std::string& path);
  static StatusOr<ConfigFile> Parse(std::string_view text, const std::string& source_name);

  ConfigFile(ConfigFile&&) noexcept;
  ConfigFile& operator=(ConfigFile&&) noexcept;
  ~ConfigFile();
  const std::string& source_name() const;
  // The file, then each file it overlays, in order (one for a file without overlay_of).
  const std::vector<std::string>& files() const;

 private:
  friend class ConfigReader;
  static StatusOr<ConfigFile> LoadAt(const std::string& path, int depth);  // overlays resolved
  struct Impl;
  explicit ConfigFile(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

class ConfigReader {
 public:
  explicit ConfigReader(const ConfigFile& file) : file_(file) {}

  // `key` is dotted: "telemetry.stats_period_s". Each call records the key as known; an absent
  // key leaves `*value` unchanged. Errors are collected, not returned: see Finish().
  void Read(std::string_view key, bool* value);
  void Read(std::string_view key, std::int64_t* value, std::int64_t min, std::int64_t max);
  void Read(std::string_view key, int* value, int min, int max);
  void Read(std::string_view key, double* value, double min, double max);  // integers accepted
  void Read(std::string_view key, std::string* value);
  void ReadChoice(std::string_view key, std::string* value,
                  const std::vector<std::string>& choices);
  void Read(std::string_view key, std::vector<std::string>* value);
  // Adds an error of the caller's own validation, located at `key` when the file has it.
  void AddError(std::string_view key, const std::string& what);

  bool Has(std::string_view key) const;
  // The file `key` was read from (its overlay or the file under it); the top file when absent.
  std::string FileOf(std::string_view key) const;
  // The names directly under the table `key` (e.g. the highway types of "way_width_m"), sorted;
  // none when it is absent. A `key` that is not a table is an error. The caller reads
  // each child's keys, so a name there is never itself "unknown".
  std::vector<std::string> Children(std::string_view key);
  // Every error so far plus one per key of the file that nobody read; OK when none.
  Status Finish() const;

 private:
  const void* Lookup(std::string_view key) const;  // a toml::node*, nullptr when absent
  std::string Where(const void* node) const;       // "file:line"
  void TypeError(std::string_view key, const void* node, const char* expected);

  const ConfigFile& file_;
  std::set<std::string, std::less<>> known_;
  std::vector<std::string> errors_;
};

}  // namespace autopilot::core
