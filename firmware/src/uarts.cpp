// UART0 (the link, 500000 baud) and UART2 (the Dynamixel bus, 1 Mbps half duplex), both with U2X
// and interrupt-driven rings.
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "firmware/board.h"
#include "firmware/link_protocol.h"
#include "firmware/src/hal.h"

namespace autopilot {
namespace firmware {
namespace hal {

namespace {

// With U2X: UBRR = F_CPU / (8 * baud) - 1; both rates are exact at 16 MHz.
constexpr uint16_t kLinkUbrr = static_cast<uint16_t>(board::kCpuHz / (8ul * link::kBaud) - 1);
constexpr uint16_t kDxlUbrr =
    static_cast<uint16_t>(board::kCpuHz / (8ul * board::kDynamixelBaud) - 1);
static_assert(board::kCpuHz % (8ul * link::kBaud) == 0, "link baud exact");
static_assert(board::kCpuHz % (8ul * board::kDynamixelBaud) == 0, "Dynamixel baud exact");
// One 8N1 byte on the Dynamixel bus, rounded up; the slack covers ISR latency before TXC.
constexpr uint32_t kDxlByteUs =
    (10ul * 1000000ul + board::kDynamixelBaud - 1) / board::kDynamixelBaud;
constexpr uint32_t kDxlTurnRoundSlackUs = 100;

// Power-of-two rings; an 8-bit index is written by one side only.
template <uint16_t kSize>
struct Ring {
  static_assert((kSize & (kSize - 1)) == 0 && kSize <= 256, "ring size");
  volatile uint8_t data[kSize];
  volatile uint8_t head;  // next write
  volatile uint8_t tail;  // next read
  uint8_t Used() const { return static_cast<uint8_t>((head - tail) & (kSize - 1)); }
  uint8_t Free() const { return static_cast<uint8_t>(kSize - 1 - Used()); }
  bool Push(uint8_t b) {
    const uint8_t next = static_cast<uint8_t>((head + 1) & (kSize - 1));
    if (next == tail) return false;
    data[head] = b;
    head = next;
    return true;
  }
  bool Pop(uint8_t* b) {
    if (head == tail) return false;
    *b = data[tail];
    tail = static_cast<uint8_t>((tail + 1) & (kSize - 1));
    return true;
  }
};

Ring<128> g_link_rx;
// Each received byte's time (Micros() in the RX ISR), by its ring slot: the failsafe timeout
// counts from a frame's last byte, not from when the main loop gets to it.
volatile uint32_t g_link_rx_us[128];
Ring<256> g_link_tx;
Ring<64> g_dxl_rx;
uint8_t g_dxl_tx[32];
volatile uint8_t g_dxl_tx_size = 0;
volatile uint8_t g_dxl_tx_next = 0;
volatile bool g_dxl_sending = false;
uint32_t g_dxl_tx_start_us = 0;  // written with interrupts off, read by the main loop only
uint32_t g_dxl_tx_bound_us = 0;
uint16_t g_dxl_tx_timeouts = 0;
volatile uint16_t g_link_rx_overruns = 0;
uint16_t g_link_tx_dropped = 0;

void DxlDirTransmit(bool transmit) {
  if (transmit) {
    PORTG |= _BV(board::kDynamixelDirBit);
  } else {
    PORTG &= static_cast<uint8_t>(~_BV(board::kDynamixelDirBit));
  }
}

}  // namespace

void LinkUartInit() {
  // U2X before UBRR: the rate is the same on the chip, and simavr derives its byte time from
  // UBRR with the U2X bit it sees at that write.
  UCSR0A = _BV(U2X0);
  UBRR0 = kLinkUbrr;
  UCSR0C = _BV(UCSZ01) | _BV(UCSZ00);  // 8N1
  UCSR0B = _BV(RXEN0) | _BV(TXEN0) | _BV(RXCIE0);
}

size_t LinkRead(uint8_t* out, uint32_t* times_us, size_t cap) {
  size_t n = 0;
  for (; n < cap; ++n) {
    // The ISR writes the slot's time before it publishes the slot (head), so it is complete.
    const uint8_t slot = g_link_rx.tail;
    if (!g_link_rx.Pop(&out[n])) break;
    times_us[n] = g_link_rx_us[slot];
  }
  return n;
}

bool LinkWrite(const uint8_t* data, size_t n) {
  bool ok = true;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    if (n > g_link_tx.Free()) {
      ok = false;
    } else {
      for (size_t i = 0; i < n; ++i) g_link_tx.Push(data[i]);
      UCSR0B |= _BV(UDRIE0);
    }
  }
  if (!ok && g_link_tx_dropped != 0xffff) ++g_link_tx_dropped;
  return ok;
}

uint16_t LinkTxDropped() { return g_link_tx_dropped; }

uint16_t LinkRxOverruns() {
  uint16_t n;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { n = g_link_rx_overruns; }
  return n;
}

void DxlUartInit() {
  DDRG |= _BV(board::kDynamixelDirBit);
  DxlDirTransmit(false);
  UCSR2A = _BV(U2X2);  // before UBRR, as for UART0
  UBRR2 = kDxlUbrr;
  UCSR2C = _BV(UCSZ21) | _BV(UCSZ20);
  UCSR2B = _BV(RXEN2) | _BV(TXEN2) | _BV(RXCIE2);
}

namespace {

// Turns the bus round to receive: the last byte has left the shift register (or the bound for it
// has passed). Called from the TXC ISR, or from DxlIdle with interrupts off.
void DxlTurnRound() {
  DxlDirTransmit(false);
  UCSR2B = static_cast<uint8_t>((UCSR2B & ~(_BV(TXCIE2) | _BV(UDRIE2))) | _BV(RXEN2) | _BV(RXCIE2));
  g_dxl_sending = false;
}

}  // namespace

bool DxlIdle() {
  if (!g_dxl_sending) return true;
  // Backstop for a TXC interrupt that never comes: the packet's wire time has certainly passed.
  const uint32_t now_us = Micros();
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    if (g_dxl_sending && now_us - g_dxl_tx_start_us > g_dxl_tx_bound_us) {
      DxlTurnRound();
      if (g_dxl_tx_timeouts != 0xffff) ++g_dxl_tx_timeouts;
    }
  }
  return !g_dxl_sending;
}

uint16_t DxlTxTimeouts() { return g_dxl_tx_timeouts; }

void DxlSend(const uint8_t* data, size_t n) {
  if (n == 0 || n > sizeof(g_dxl_tx) || g_dxl_sending) return;
  for (size_t i = 0; i < n; ++i) g_dxl_tx[i] = data[i];
  const uint32_t now_us = Micros();
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    g_dxl_tx_size = static_cast<uint8_t>(n);
    g_dxl_tx_next = 0;
    g_dxl_sending = true;
    g_dxl_tx_start_us = now_us;
    g_dxl_tx_bound_us = static_cast<uint32_t>(n + 2) * kDxlByteUs + kDxlTurnRoundSlackUs;
    // Receiver off while we drive the bus: no echo of our own packet.
    UCSR2B =
        static_cast<uint8_t>((UCSR2B & ~(_BV(RXEN2) | _BV(RXCIE2) | _BV(TXCIE2))) | _BV(UDRIE2));
    DxlDirTransmit(true);
  }
}

bool DxlRead(uint8_t* byte) { return g_dxl_rx.Pop(byte); }

}  // namespace hal
}  // namespace firmware
}  // namespace autopilot

namespace hal = autopilot::firmware::hal;

ISR(USART0_RX_vect) {
  const uint32_t now_us = hal::Micros();
  const uint8_t status = UCSR0A;
  const uint8_t b = UDR0;
  hal::g_link_rx_us[hal::g_link_rx.head] = now_us;  // the slot Push fills, if it has room
  // A framing error byte is still passed on: the frame's CRC rejects it.
  if ((status & _BV(DOR0)) || !hal::g_link_rx.Push(b)) ++hal::g_link_rx_overruns;
}

ISR(USART0_UDRE_vect) {
  uint8_t b;
  if (hal::g_link_tx.Pop(&b)) {
    UDR0 = b;
  } else {
    UCSR0B &= static_cast<uint8_t>(~_BV(UDRIE0));
  }
}

ISR(USART2_RX_vect) {
  const uint8_t b = UDR2;
  hal::g_dxl_rx.Push(b);
}

ISR(USART2_UDRE_vect) {
  const uint8_t next = hal::g_dxl_tx_next;
  if (next >= hal::g_dxl_tx_size) {  // nothing queued (not reached: the last byte stops UDRIE)
    UCSR2B = static_cast<uint8_t>(UCSR2B & ~_BV(UDRIE2));
    return;
  }
  UDR2 = hal::g_dxl_tx[next];
  hal::g_dxl_tx_next = static_cast<uint8_t>(next + 1);
  if (next + 1 < hal::g_dxl_tx_size) return;
  // The last byte is in UDR2: it cannot have left for a byte time, so a TXC still set now is the
  // previous byte's. Clear it (write one; FE/DOR/UPE written zero, U2X kept) and only then arm
  // TXCIE, so the TX interrupt comes from this byte's TXC edge, not from a flag already set.
  UCSR2A = static_cast<uint8_t>(_BV(TXC2) | _BV(U2X2));
  UCSR2B = static_cast<uint8_t>((UCSR2B & ~_BV(UDRIE2)) | _BV(TXCIE2));
}

ISR(USART2_TX_vect) { hal::DxlTurnRound(); }
