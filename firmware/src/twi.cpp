// TWI master with bounded waits: a missing or stuck device costs at most a few hundred
// microseconds per transaction, never a hang.
#include <avr/io.h>
#include <util/twi.h>

#include "firmware/board.h"
#include "firmware/src/hal.h"

namespace autopilot {
namespace firmware {
namespace hal {

namespace {

// SCL = F_CPU / (16 + 2 * TWBR) with prescaler 1.
constexpr uint8_t kTwbr = static_cast<uint8_t>((board::kCpuHz / board::kTwiHz - 16) / 2);
// One byte at 400 kHz is ~23 us (~360 cycles); the wait loop is ~6 cycles per pass.
constexpr uint16_t kMaxPolls = 600;

bool Wait() {
  for (uint16_t i = 0; i < kMaxPolls; ++i) {
    if (TWCR & _BV(TWINT)) return true;
  }
  return false;
}

uint8_t Status() { return static_cast<uint8_t>(TWSR & 0xF8); }

bool Start(uint8_t expected) {
  TWCR = _BV(TWINT) | _BV(TWSTA) | _BV(TWEN);
  return Wait() && Status() == expected;
}

bool Send(uint8_t byte, uint8_t expected) {
  TWDR = byte;
  TWCR = _BV(TWINT) | _BV(TWEN);
  return Wait() && Status() == expected;
}

void Stop() {
  TWCR = _BV(TWINT) | _BV(TWSTO) | _BV(TWEN);
  for (uint16_t i = 0; i < kMaxPolls && (TWCR & _BV(TWSTO)); ++i) {
  }
}

bool Fail() {
  Stop();
  // Reset the unit so that the next transaction starts clean.
  TWCR = 0;
  TWCR = _BV(TWEN);
  return false;
}

}  // namespace

void TwiInit() {
  PORTD |= _BV(0) | _BV(1);  // internal pull-ups on SCL/SDA as a fallback to the board's
  TWSR = 0;
  TWBR = kTwbr;
  TWCR = _BV(TWEN);
}

bool TwiWriteReg(uint8_t address, uint8_t reg, uint8_t value) {
  if (!Start(TW_START)) return Fail();
  if (!Send(static_cast<uint8_t>(address << 1), TW_MT_SLA_ACK)) return Fail();
  if (!Send(reg, TW_MT_DATA_ACK) || !Send(value, TW_MT_DATA_ACK)) return Fail();
  Stop();
  return true;
}

bool TwiReadRegs(uint8_t address, uint8_t reg, uint8_t* out, uint8_t n) {
  if (n == 0) return true;
  if (!Start(TW_START)) return Fail();
  if (!Send(static_cast<uint8_t>(address << 1), TW_MT_SLA_ACK)) return Fail();
  if (!Send(reg, TW_MT_DATA_ACK)) return Fail();
  if (!Start(TW_REP_START)) return Fail();
  if (!Send(static_cast<uint8_t>((address << 1) | 1), TW_MR_SLA_ACK)) return Fail();
  for (uint8_t i = 0; i < n; ++i) {
    const bool last = i + 1 == n;
    TWCR = static_cast<uint8_t>(_BV(TWINT) | _BV(TWEN) | (last ? 0 : _BV(TWEA)));
    if (!Wait() || Status() != (last ? TW_MR_DATA_NACK : TW_MR_DATA_ACK)) return Fail();
    out[i] = TWDR;
  }
  Stop();
  return true;
}

}  // namespace hal
}  // namespace firmware
}  // namespace autopilot
