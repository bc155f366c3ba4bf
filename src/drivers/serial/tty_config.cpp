// Only this file sees <asm/termbits.h>; it must never include <termios.h> (both define
// struct termios and the same flag macros).
#include "tty_config.hpp"

#include <asm/termbits.h>
#include <sys/ioctl.h>

#include <cerrno>

namespace autopilot::drivers::internal {
namespace {
constexpr tcflag_t Flags(unsigned long bits) { return static_cast<tcflag_t>(bits); }
}  // namespace

int ConfigureRawTty(int fd, int baud, int* achieved_baud) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) != 0) return errno;
  tio.c_iflag &= ~Flags(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF |
                        IXANY | INPCK | IMAXBEL | IUCLC);
  tio.c_oflag &= ~Flags(OPOST);
  tio.c_lflag &= ~Flags(ECHO | ECHOE | ECHOK | ECHONL | ICANON | ISIG | IEXTEN);
  tio.c_cflag &= ~Flags(CSIZE | PARENB | PARODD | CSTOPB | CRTSCTS | CBAUD | CIBAUD);
  // HUPCL is left as the driver set it: closing then drops DTR, which stops the X4's motor.
  tio.c_cflag |= Flags(CS8 | CREAD | CLOCAL | BOTHER | (BOTHER << IBSHIFT));
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (ioctl(fd, TCSETS2, &tio) != 0) return errno;
  termios2 back{};
  if (ioctl(fd, TCGETS2, &back) != 0) return errno;
  *achieved_baud = static_cast<int>(back.c_ospeed);
  return 0;
}

int ReadTtyBaud(int fd, int* baud) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) != 0) return errno;
  *baud = static_cast<int>(tio.c_ospeed);
  return 0;
}

int SetDtrLine(int fd, bool asserted) {
  int bits = TIOCM_DTR;
  return ioctl(fd, asserted ? TIOCMBIS : TIOCMBIC, &bits) == 0 ? 0 : errno;
}

int FlushTty(int fd, int which) {
  const int queue = which == 0 ? TCIFLUSH : (which == 1 ? TCOFLUSH : TCIOFLUSH);
  return ioctl(fd, TCFLSH, queue) == 0 ? 0 : errno;
}

int SetExclusive(int fd, bool exclusive) {
  return ioctl(fd, exclusive ? TIOCEXCL : TIOCNXCL) == 0 ? 0 : errno;
}

}  // namespace autopilot::drivers::internal
