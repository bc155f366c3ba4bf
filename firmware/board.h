// The robot's Arduino Mega 2560 board: which ATmega2560 pin does what, and the fixed constants
// of the hardware. Shared by the firmware, its host-built core, and the simavr HIL harness (which
// wires its device models to exactly these pins). avr-gcc (C++14, avr-libc) and the host compile it.
#ifndef AUTOPILOT_FIRMWARE_BOARD_H_
#define AUTOPILOT_FIRMWARE_BOARD_H_

#include <stdint.h>

namespace autopilot {
namespace board {

constexpr uint32_t kCpuHz = 16000000;

// Serial0 (USB, to the Jetson): the link, firmware/link_protocol.h, 500000 baud with U2X.
// Serial2 (USART2, TXD2 = PH1, RXD2 = PH0): Dynamixel MX-28, Protocol 1.0, 1 Mbps half duplex
// through a 74LS241 tri-state buffer whose direction is PG5 (high = transmit, low = receive).
constexpr uint32_t kDynamixelBaud = 1000000;
constexpr uint8_t kDynamixelId = 1;
constexpr char kDynamixelDirPort = 'G';
constexpr uint8_t kDynamixelDirBit = 5;

// Drive motor through the L298: enable/PWM on OC4A = PH3 (Arduino D6), Timer4 fast PWM 8-bit
// (prescaler 8: 7.8 kHz); IN1 = PA0 (D22),
// IN2 = PA1 (D23). Forward: IN1 high, IN2 low; reverse: IN1 low, IN2 high; brake: both high;
// coast: both low.
constexpr char kMotorPwmPort = 'H';
constexpr uint8_t kMotorPwmBit = 3;
constexpr char kMotorDirPort = 'A';
constexpr uint8_t kMotorIn1Bit = 0;
constexpr uint8_t kMotorIn2Bit = 1;

// Bump switch: PD2 (INT2, D19) with the internal pull-up; pressed = low.
constexpr char kBumpPort = 'D';
constexpr uint8_t kBumpBit = 2;

// ADC channels (AVcc = 5 V reference, 10-bit).
constexpr uint8_t kAdcIrLeft = 0;      // A0, SHARP GP2Y0A41SK0F
constexpr uint8_t kAdcIrCentre = 1;    // A1
constexpr uint8_t kAdcIrRight = 2;     // A2
constexpr uint8_t kAdcBatteryMain = 3;  // A3, 6S through a 1:6 divider (30 V full scale)
constexpr uint8_t kAdcBatteryAux = 4;   // A4, 3S through a 1:3 divider (15 V full scale)
constexpr uint8_t kAdcCurrent = 5;      // A5, ACS712-20A: 2.5 V at 0 A, 100 mV/A
constexpr uint8_t kAdcBoardTemp = 6;    // A6, TMP36: 0.5 V at 0 C, 10 mV/C
constexpr float kAdcRefV = 5.0f;
constexpr float kBatteryMainDivider = 6.0f;
constexpr float kBatteryAuxDivider = 3.0f;

// MPU9250 on TWI (SDA = PD1, SCL = PD0) at 400 kHz; AD0 low: address 0x68; the AK8963 at 0x0C in
// bypass mode.
constexpr uint8_t kMpuAddress = 0x68;
constexpr uint8_t kAk8963Address = 0x0C;
constexpr uint32_t kTwiHz = 400000;

// Loop rates.
constexpr uint16_t kControlHz = 200;
constexpr uint16_t kTelemetryHz = 100;

}  // namespace board
}  // namespace autopilot

#endif  // AUTOPILOT_FIRMWARE_BOARD_H_
