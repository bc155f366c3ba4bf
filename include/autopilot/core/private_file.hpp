#pragma once
// A secret read from a file only its owner may read: an operator key, a token, the fleet's
// broker credentials. Refused, with the reason and the fix, unless it is a regular file owned by
// this user (or root) with no group or other permission bits (chmod 600). Checked on the open
// descriptor, so the file checked is the file read. `what` names it in errors ("HMAC key file").

#include <cstddef>
#include <string>

#include "autopilot/core/status.hpp"

namespace autopilot::core {

StatusOr<std::string> ReadPrivateFile(const std::string& path, const std::string& what,
                                      std::size_t max_bytes);

}  // namespace autopilot::core
