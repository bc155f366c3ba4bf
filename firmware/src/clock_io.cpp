// Timer1 tick and clock, ADC round robin, bump pin, L298 and Timer4 PWM, EEPROM.
#include <avr/eeprom.h>
#include <avr/interrupt.h>
#include <avr/io.h>
#include <util/atomic.h>

#include "firmware/board.h"
#include "firmware/core/firmware_core.h"
#include "firmware/src/hal.h"

namespace autopilot {
namespace firmware {
namespace hal {

namespace {

// Prescaler 8: 0.5 us per count.
constexpr uint32_t kCountsPerTick = board::kCpuHz / 8 / board::kControlHz;
constexpr uint32_t kUsPerTick = 1000000ul / board::kControlHz;
static_assert(kCountsPerTick <= 65536, "Timer1 period");

volatile uint32_t g_ticks = 0;
volatile uint16_t g_adc[kAdcChannels] = {};
volatile uint8_t g_adc_channel = 0;

uint8_t g_eeprom_data[32];
uint16_t g_eeprom_address = 0;
uint8_t g_eeprom_size = 0;
uint8_t g_eeprom_next = 0;

void AdcStart(uint8_t channel) {
  ADMUX = static_cast<uint8_t>(_BV(REFS0) | (channel & 0x07));  // AVcc reference
  ADCSRA |= _BV(ADSC);
}

}  // namespace

void ClockInit() {
  TCCR1A = 0;
  TCNT1 = 0;
  OCR1A = static_cast<uint16_t>(kCountsPerTick - 1);
  TCCR1B = _BV(WGM12) | _BV(CS11);  // CTC on OCR1A, /8
  TIMSK1 = _BV(OCIE1A);
}

uint32_t Ticks() {
  uint32_t t;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) { t = g_ticks; }
  return t;
}

uint32_t Micros() {
  uint32_t t;
  uint16_t c;
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    t = g_ticks;
    c = TCNT1;
    // A compare match not yet serviced: the count has wrapped.
    if ((TIFR1 & _BV(OCF1A)) && c < kCountsPerTick / 2) ++t;
  }
  return t * kUsPerTick + c / 2;
}

void AdcInit() {
  ADCSRB = 0;
  DIDR0 = 0x7f;  // digital inputs off on A0..A6
  ADCSRA = _BV(ADEN) | _BV(ADIE) | _BV(ADPS2) | _BV(ADPS1) | _BV(ADPS0);  // 125 kHz
  g_adc_channel = 0;
  AdcStart(0);
}

void AdcRead(uint16_t* out, uint8_t n) {
  ATOMIC_BLOCK(ATOMIC_RESTORESTATE) {
    for (uint8_t i = 0; i < n && i < kAdcChannels; ++i) out[i] = g_adc[i];
  }
}

void BumpInit() {
  DDRD &= static_cast<uint8_t>(~_BV(board::kBumpBit));
  PORTD |= _BV(board::kBumpBit);  // pull-up: pressed pulls low
}

bool BumpRawPressed() { return (PIND & _BV(board::kBumpBit)) == 0; }

void MotorInit() {
  PORTA &= static_cast<uint8_t>(~(_BV(board::kMotorIn1Bit) | _BV(board::kMotorIn2Bit)));
  DDRA |= _BV(board::kMotorIn1Bit) | _BV(board::kMotorIn2Bit);
  PORTH &= static_cast<uint8_t>(~_BV(board::kMotorPwmBit));
  DDRH |= _BV(board::kMotorPwmBit);
  OCR4A = 0;
  TCCR4A = _BV(WGM40);              // fast PWM 8-bit (WGM4 = 5), OC4A disconnected
  TCCR4B = _BV(WGM42) | _BV(CS41);  // /8: 7.8 kHz
}

void MotorApply(const MotorOutput& out) {
  const uint8_t in1 = _BV(board::kMotorIn1Bit);
  const uint8_t in2 = _BV(board::kMotorIn2Bit);
  uint8_t pins = 0;
  switch (out.mode) {
    case kMotorForward:
      pins = in1;
      break;
    case kMotorReverse:
      pins = in2;
      break;
    case kMotorBrake:
      pins = static_cast<uint8_t>(in1 | in2);
      break;
    case kMotorCoast:
      break;
  }
  const uint16_t permille = out.enable_permille > 1000 ? 1000 : out.enable_permille;
  const uint8_t duty =
      static_cast<uint8_t>((static_cast<uint32_t>(permille) * 255u + 500u) / 1000u);
  if (duty == 0 || out.mode == kMotorCoast) {
    // Fast PWM still pulses at OCR = 0: disconnect and hold the pin low for a true zero.
    TCCR4A = _BV(WGM40);
    PORTH &= static_cast<uint8_t>(~_BV(board::kMotorPwmBit));
    OCR4A = 0;
  } else {
    OCR4A = duty;
    TCCR4A = _BV(WGM40) | _BV(COM4A1);
  }
  PORTA = static_cast<uint8_t>((PORTA & ~(in1 | in2)) | pins);
}

void EepromRead(uint16_t address, uint8_t* out, size_t n) {
  eeprom_read_block(out, reinterpret_cast<const void*>(address), n);
}

void EepromQueueWrite(uint16_t address, const uint8_t* data, size_t n) {
  if (n > sizeof(g_eeprom_data)) n = sizeof(g_eeprom_data);
  for (size_t i = 0; i < n; ++i) g_eeprom_data[i] = data[i];
  g_eeprom_address = address;
  g_eeprom_size = static_cast<uint8_t>(n);
  g_eeprom_next = 0;
}

void EepromService() {
  // One byte per call, only when the EEPROM is idle: a write takes 3.3 ms, never wait for it.
  if (g_eeprom_next >= g_eeprom_size || !eeprom_is_ready()) return;
  eeprom_update_byte(reinterpret_cast<uint8_t*>(g_eeprom_address + g_eeprom_next),
                     g_eeprom_data[g_eeprom_next]);
  ++g_eeprom_next;
}

}  // namespace hal
}  // namespace firmware
}  // namespace autopilot

ISR(TIMER1_COMPA_vect) { ++autopilot::firmware::hal::g_ticks; }

ISR(ADC_vect) {
  using autopilot::firmware::kAdcChannels;
  namespace hal = autopilot::firmware::hal;
  uint8_t ch = hal::g_adc_channel;
  hal::g_adc[ch] = ADC;
  ch = static_cast<uint8_t>(ch + 1 >= kAdcChannels ? 0 : ch + 1);
  hal::g_adc_channel = ch;
  hal::AdcStart(ch);
}
