#pragma once
// Numbers in the words the tools print: a fixed number of decimals ("3.14").

#include <cstdio>
#include <string>

namespace autopilot::core {

inline std::string FormatFixed(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

}  // namespace autopilot::core
