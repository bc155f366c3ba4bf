// The ATmega2560 drivers the firmware's main loop uses (avr-libc only, no Arduino core): the
// 200 Hz tick and microsecond clock (Timer1), the link UART0 and the Dynamixel half-duplex UART2
// (interrupt-driven rings), TWI with bounded waits, ADC round robin, bump pin, L298 + Timer4 PWM,
// EEPROM writes spread over ticks. Pins and rates from firmware/board.h.
// Thread-safety: the ISRs own the ring heads they write; the main loop reads through these
// functions, which copy multi-byte values with interrupts off.
// Edges: a full TX ring drops the whole frame (counted) rather than block; every TWI wait is
// bounded, a failure resets the TWI unit and returns false.
#ifndef AUTOPILOT_FIRMWARE_SRC_HAL_H_
#define AUTOPILOT_FIRMWARE_SRC_HAL_H_

#include <stddef.h>
#include <stdint.h>

#include "firmware/core/motor.h"

namespace autopilot {
namespace firmware {
namespace hal {

// Timer1: CTC at board::kControlHz; micros() from its count.
void ClockInit();
uint32_t Ticks();
uint32_t Micros();

// UART0, the link.
void LinkUartInit();
// Up to `cap` received bytes, each with its receive time (Micros() in the RX interrupt).
size_t LinkRead(uint8_t* out, uint32_t* times_us, size_t cap);
bool LinkWrite(const uint8_t* data, size_t n);  // false (dropped) when it does not fit
uint16_t LinkTxDropped();
uint16_t LinkRxOverruns();

// UART2, the Dynamixel bus; direction pin per board.h.
void DxlUartInit();
// Half duplex: DxlSend drives PG5 high and the UDRE ISR feeds the bytes; the TX-complete ISR of
// the last byte turns the bus round (PG5 low, receiver on). TXC is cleared right after the last
// byte is written to UDR2 and TXCIE2 armed only then, so the turn-round never depends on an
// interrupt for a flag that was already set. DxlIdle also turns round once the packet's wire
// time plus a slack has passed without TXC (counted in DxlTxTimeouts), so the bus never stalls.
bool DxlIdle();  // nothing being transmitted
void DxlSend(const uint8_t* data, size_t n);
bool DxlRead(uint8_t* byte);
uint16_t DxlTxTimeouts();

// TWI at board::kTwiHz.
void TwiInit();
bool TwiWriteReg(uint8_t address, uint8_t reg, uint8_t value);
bool TwiReadRegs(uint8_t address, uint8_t reg, uint8_t* out, uint8_t n);

// ADC, round robin over the board's channels in the background.
void AdcInit();
void AdcRead(uint16_t* out, uint8_t n);

void BumpInit();
bool BumpRawPressed();

// L298: motor off at init.
void MotorInit();
void MotorApply(const MotorOutput& out);

// EEPROM: reads at once; writes one byte per call while the EEPROM is ready.
void EepromRead(uint16_t address, uint8_t* out, size_t n);
void EepromQueueWrite(uint16_t address, const uint8_t* data, size_t n);
void EepromService();

}  // namespace hal
}  // namespace firmware
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_SRC_HAL_H_
