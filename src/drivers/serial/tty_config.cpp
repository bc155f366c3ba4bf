// Only this file sees <asm/termbits.h>; it must never include <termios.h> (both define
// struct termios and the same flag macros).
#include "tty_config.hpp"

#include <asm/termbits.h>
#include <sys/ioctl.h>

#include <cerrno>

namespace autopilot::drivers::internal {
namespace {
constexpr tcflag_t Flags(unsigned long bits) { return static_cast<tcflag_t>(bits); }

// The rates with a Bxxx constant, for the kernel's plain termios: where termios2 is missing (an
// emulator's ioctl table: qemu-user answers ENOSYS to TCGETS2) these still work.
struct BaudCode {
  int baud;
  tcflag_t code;
};
constexpr BaudCode kBauds[] = {
    {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
    {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
    {1500000, B1500000}, {2000000, B2000000}, {4800, B4800},       {2400, B2400},
    {1200, B1200}};

// Raw 8N1 as ConfigureRawTty says, on either struct (termios2 or the kernel's termios).
template <typename Tio>
void MakeRaw(Tio* tio) {
  tio->c_iflag &= ~Flags(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL | IXON | IXOFF |
                         IXANY | INPCK | IMAXBEL | IUCLC);
  tio->c_oflag &= ~Flags(OPOST);
  tio->c_lflag &= ~Flags(ECHO | ECHOE | ECHOK | ECHONL | ICANON | ISIG | IEXTEN);
  tio->c_cflag &= ~Flags(CSIZE | PARENB | PARODD | CSTOPB | CRTSCTS | CBAUD | CIBAUD);
  // HUPCL is left as the driver set it: closing then drops DTR, which stops the X4's motor.
  tio->c_cflag |= Flags(CS8 | CREAD | CLOCAL);
  tio->c_cc[VMIN] = 0;
  tio->c_cc[VTIME] = 0;
}

int BaudOfCode(tcflag_t cflag) {
  for (const BaudCode& b : kBauds) {
    if ((cflag & CBAUD) == b.code) return b.baud;
  }
  return 0;
}

// Without termios2: the standard rates only; another one is the termios2 call's error.
int ConfigurePlainTty(int fd, int baud, int* achieved_baud, int termios2_error) {
  termios tio{};
  if (ioctl(fd, TCGETS, &tio) != 0) return errno;
  tcflag_t code = 0;
  for (const BaudCode& b : kBauds) {
    if (b.baud == baud) code = b.code;
  }
  if (code == 0) return termios2_error;
  MakeRaw(&tio);
  tio.c_cflag |= code;
  if (ioctl(fd, TCSETS, &tio) != 0) return errno;
  termios back{};
  if (ioctl(fd, TCGETS, &back) != 0) return errno;
  *achieved_baud = BaudOfCode(back.c_cflag);
  return 0;
}

}  // namespace

int ConfigureRawTty(int fd, int baud, int* achieved_baud) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) != 0) return ConfigurePlainTty(fd, baud, achieved_baud, errno);
  MakeRaw(&tio);
  tio.c_cflag |= Flags(BOTHER | (BOTHER << IBSHIFT));
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  if (ioctl(fd, TCSETS2, &tio) != 0) return errno;
  termios2 back{};
  if (ioctl(fd, TCGETS2, &back) != 0) return errno;
  *achieved_baud = static_cast<int>(back.c_ospeed);
  return 0;
}

int ReadTtyBaud(int fd, int* baud) {
  termios2 tio{};
  if (ioctl(fd, TCGETS2, &tio) == 0) {
    *baud = static_cast<int>(tio.c_ospeed);
    return 0;
  }
  const int termios2_error = errno;
  termios plain{};
  if (ioctl(fd, TCGETS, &plain) != 0) return termios2_error;
  *baud = BaudOfCode(plain.c_cflag);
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
