#include "data_paths.hpp"

#include <filesystem>
#include <system_error>

#ifndef AUTOPILOT_SOURCE_DIR
#define AUTOPILOT_SOURCE_DIR "."
#endif

namespace autopilot::app {

std::string DataDir() {
  static const std::string dir = [] {
    namespace fs = std::filesystem;
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path installed = exe.parent_path().parent_path() / "share" / "autopilot";
      if (fs::exists(installed / "config" / "robot.toml", ec)) return installed.string();
    }
    return std::string(AUTOPILOT_SOURCE_DIR);
  }();
  return dir;
}

std::string DataPath(const std::string& relative) { return DataDir() + "/" + relative; }

}  // namespace autopilot::app
