#pragma once
// Private: the termios2/modem-line ioctls of SerialPort, isolated in tty_config.cpp because
// <asm/termbits.h> (termios2, BOTHER) clashes with glibc's <termios.h>. Every function returns
// 0 or the errno of the failing ioctl.
// Thread-safety: reentrant (they act on the descriptor only).

namespace autopilot::drivers::internal {

// Raw 8N1 (no echo, no line editing, no CR/LF mapping, no parity, one stop bit), no hardware or
// software flow control, receiver on, modem control lines ignored, reads return what is there
// (VMIN = VTIME = 0), at `baud` bits/s for input and output (BOTHER: any rate). On success
// `achieved_baud` holds the rate the driver reports back (0 when it reports none). Where the
// termios2 ioctls are missing (qemu-user's emulation has none) the plain termios ones set a
// standard rate (9600, 115200, 500000, ...); any other rate is then the termios2 call's errno.
int ConfigureRawTty(int fd, int baud, int* achieved_baud);
// The output rate the tty is set to (TCGETS2, else a standard rate by TCGETS), bits/s, into
// `baud`.
int ReadTtyBaud(int fd, int* baud);
// Raises or drops DTR (TIOCMBIS / TIOCMBIC). A pty answers ENOTTY: it has no modem lines.
int SetDtrLine(int fd, bool asserted);
// TCFLSH: 0 input, 1 output, 2 both.
int FlushTty(int fd, int which);
// TIOCEXCL / TIOCNXCL.
int SetExclusive(int fd, bool exclusive);

}  // namespace autopilot::drivers::internal
