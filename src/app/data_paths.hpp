#pragma once
// Where the autopilot finds its own files (config/, maps/, models/, firmware/): beside an
// installed binary, <prefix>/share/autopilot for <prefix>/bin/autopilot (the Debian package:
// /usr/share/autopilot); for a binary in a build tree, the source tree it was built from. So the
// defaults of every command (`--config`, `--model`, `--map`) hold wherever it is run from.
// Thread-safety: DataDir() is computed once (a function-local static).

#include <string>

namespace autopilot::app {

std::string DataDir();
// DataDir() / relative ("config/robot.toml").
std::string DataPath(const std::string& relative);

}  // namespace autopilot::app
