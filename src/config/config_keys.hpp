#pragma once
// The declaration table of the config (config_keys.cpp): every key once, with its unit, range (or
// choices), doc and the AppConfig field it fills; that field's initialiser is its default. The
// reader, the range checks, `autopilot config --doc` and `--values` (app_config.cpp) all walk it.
// Private to src/config.

#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "autopilot/config/app_config.hpp"

namespace autopilot::config::keys {

template <typename T>
using Field = T& (*)(AppConfig&);

struct Degrees {  // read in degrees, kept in radians
  Field<double> radians;
};
struct PerTask {  // tasks.<task>.<member> for each task of the table; defaults from the table
  int TaskOverride::*member;
};
struct Parsed {  // read and checked by its own code after the loop (a format of its own)
  std::string (*value)(const AppConfig&);  // the field as TOML (the defaults': the doc's default)
};
using Binding = std::variant<Field<bool>, Field<int>, Field<double>, Field<std::string>,
                             Field<std::vector<std::string>>, Degrees, PerTask, Parsed>;

struct KeyDecl {
  const char* key;
  const char* unit;
  double min = 0.0;
  double max = 0.0;
  std::vector<std::string> choices;  // a string key takes only these
  Binding field;
  const char* doc;
};

// Every key, grouped by table.
const std::vector<KeyDecl>& Declarations();

// Keys that moved: the old name is refused naming the new one.
struct MovedKey {
  std::string_view old_key;
  std::string_view new_key;
};
const std::vector<MovedKey>& MovedKeys();

}  // namespace autopilot::config::keys
