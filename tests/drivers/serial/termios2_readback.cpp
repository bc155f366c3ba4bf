// Reads the tty's rate back through termios2; kept apart because <asm/termbits.h> clashes with
// <termios.h>.
#include <asm/termbits.h>
#include <fcntl.h>
#include <sys/ioctl.h>
#include <unistd.h>

#include "test_util.hpp"

namespace autopilot::drivers::testing_util {

int ReadBackBaud(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return -1;
  termios2 tio{};
  const int r = ioctl(fd, TCGETS2, &tio);
  close(fd);
  return r == 0 ? static_cast<int>(tio.c_ospeed) : -1;
}

}  // namespace autopilot::drivers::testing_util
