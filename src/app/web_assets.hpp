#pragma once
// The delivery page, web/index.html, embedded at build time (src/app/CMakeLists.txt).

#include <string>

namespace autopilot::app {

const std::string& WebPage();

}  // namespace autopilot::app
