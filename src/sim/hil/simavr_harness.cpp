#include "simavr_harness.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>

extern "C" {
#include <avr_adc.h>
#include <avr_ioport.h>
#include <avr_twi.h>
#include <avr_uart.h>
#include <sim_avr.h>
#include <sim_cycle_timers.h>
#include <sim_elf.h>
#include <sim_io.h>
#include <sim_irq.h>
}

namespace autopilot::hil {

namespace {

// ATmega2560 data-space addresses (data sheet, register summary).
constexpr std::uint16_t kPind = 0x29;
constexpr std::uint16_t kMcusr = 0x54;
constexpr std::uint16_t kTccr4a = 0xA0;
constexpr std::uint16_t kTccr4b = 0xA1;
constexpr std::uint16_t kIcr4l = 0xA6;
constexpr std::uint16_t kOcr4al = 0xA8;
constexpr std::uint16_t kTwsr = 0xB9;
constexpr std::uint16_t kTwcr = 0xBC;
constexpr std::uint8_t kTwint = 1 << 7;
constexpr std::uint16_t kUcsr0b = 0xC1;
constexpr std::uint8_t kRxen = 1 << 4;
constexpr std::uint8_t kPorf = 1 << 0;
constexpr std::uint8_t kExtrf = 1 << 1;

constexpr std::size_t kMaxMotorTrace = 1 << 16;
constexpr int kBitsPerByte = 10;  // 8N1

// Replaces simavr's default sleep callback, which usleep()s to pace the core to wall time.
void NoWallClockSleep(avr_t* /*avr*/, avr_cycle_count_t /*how_long*/) {}

avr_ioport_state_t PortState(avr_t* avr, char port) {
  avr_ioport_state_t state{};
  avr_ioctl(avr, static_cast<std::uint32_t>(AVR_IOCTL_IOPORT_GETSTATE(port)), &state);
  return state;
}

bool PinDriven(const avr_ioport_state_t& s, int bit) {
  return ((s.ddr >> bit) & 1) && ((s.port >> bit) & 1);
}

}  // namespace

int MotorOutput::signed_duty_permille() const {
  const auto permille = static_cast<int>(std::lround(duty * 1000.0));
  if (in1 && !in2) return permille;
  if (!in1 && in2) return -permille;
  return 0;
}

core::Status HarnessOptions::Validate() const {
  if (firmware_elf.empty())
    return core::InvalidArgumentError("HarnessOptions.firmware_elf is empty");
  if (cpu_hz < 1000000 || cpu_hz > 20000000) {
    return core::InvalidArgumentError("HarnessOptions.cpu_hz must be in [1 MHz, 20 MHz]");
  }
  if (link_baud < 1200 || link_baud > 2000000 || servo_baud < 1200 || servo_baud > 2000000) {
    return core::InvalidArgumentError("HarnessOptions baud rates must be in [1200, 2000000]");
  }
  if (motor_sample_period_us <= 0 || motor_sample_period_us > 10000) {
    return core::InvalidArgumentError(
        "HarnessOptions.motor_sample_period_us must be in (0, 10000]");
  }
  if (max_captured_bytes == 0) {
    return core::InvalidArgumentError("HarnessOptions.max_captured_bytes must be > 0");
  }
  AUTOPILOT_RETURN_IF_ERROR(servo.Validate());
  return magnetometer.Validate();
}

double SimavrHarness::IrVoltage(double range_m) {
  if (range_m < 0) return 0.25;  // nothing in range: the sensor's floor
  // GP2Y0A41SK0F data-sheet fit, inverted: V = (12.08 / d_cm)^(1 / 1.058).
  const auto volts_at = [](double d_cm) { return std::pow(12.08 / d_cm, 1.0 / 1.058); };
  const double d_cm = range_m * 100.0;
  if (d_cm >= 4.0) return volts_at(d_cm);
  // Nearer than 4 cm the output falls again towards 0 (the curve's left branch).
  return volts_at(4.0) * std::max(d_cm, 0.0) / 4.0;
}

SimavrHarness::SimavrHarness(const HarnessOptions& options)
    : options_(options), servo_(options.servo), ak_(&mpu_, options.magnetometer) {
  // Idle board: 25 V main, 12 V aux, 0.5 A, 30 C, nothing near the IR sensors, bump released.
  for (int i = 0; i < 3; ++i) adc_mv_[i] = static_cast<std::uint32_t>(IrVoltage(-1) * 1000.0);
  adc_mv_[3] = 25000 / 6;
  adc_mv_[4] = 12000 / 3;
  adc_mv_[5] = 2550;
  adc_mv_[6] = 800;
}

SimavrHarness::~SimavrHarness() {
  if (avr_ != nullptr) {
    if (!terminated_) avr_terminate(avr_);
    std::free(avr_);
  }
}

core::StatusOr<std::unique_ptr<SimavrHarness>> SimavrHarness::Create(
    const HarnessOptions& options) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  std::unique_ptr<SimavrHarness> harness(new SimavrHarness(options));
  AUTOPILOT_RETURN_IF_ERROR(harness->Load());
  return harness;
}

core::Status SimavrHarness::Load() {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(options_.firmware_elf, ec)) {
    return core::NotFoundError("firmware ELF not found: " + options_.firmware_elf);
  }
  elf_firmware_t firmware{};
  if (elf_read_firmware(options_.firmware_elf.c_str(), &firmware) != 0) {
    return core::InvalidArgumentError("cannot read firmware ELF: " + options_.firmware_elf);
  }
  avr_ = avr_make_mcu_by_name("atmega2560");
  if (avr_ == nullptr) {
    std::free(firmware.flash);
    std::free(firmware.eeprom);
    return core::InternalError("libsimavr has no atmega2560 core");
  }
  avr_init(avr_);
  avr_->log = LOG_ERROR;
  avr_load_firmware(avr_, &firmware);
  std::free(firmware.flash);
  std::free(firmware.eeprom);
  avr_->frequency = options_.cpu_hz;
  avr_->vcc = avr_->avcc = avr_->aref = 5000;
  avr_->sleep = NoWallClockSleep;

  for (avr_irq_t* irq : {avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT),
                         avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('2'), UART_IRQ_INPUT),
                         avr_io_getirq(avr_, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT),
                         avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, ADC_IRQ_ADC0),
                         avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('D'), 2)}) {
    if (irq == nullptr) return core::InternalError("libsimavr's atmega2560 lacks a peripheral irq");
  }
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUTPUT),
                          OnLinkByte, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XON),
                          OnLinkXon, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_OUT_XOFF),
                          OnLinkXoff, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('2'), UART_IRQ_OUTPUT),
                          OnServoByte, this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_OUTPUT), OnTwi,
                          this);
  avr_irq_register_notify(avr_io_getirq(avr_, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_STATUS), OnTwiStatus,
                          this);
  // Registered after the TWI's own TWCR handler, so it runs after it (libsimavr chains them).
  avr_register_io_write(avr_, kTwcr, OnTwcrWrite, this);
  ConfigurePeripherals();
  avr_->data[kMcusr] = kPorf;
  SampleMotor();
  next_motor_sample_cycle_ = avr_->cycle + UsToCycles(options_.motor_sample_period_us);
  return core::Status::Ok();
}

void SimavrHarness::ConfigurePeripherals() {
  // No console echo and no poll-sleep (a wall-clock usleep) on any UART.
  for (char uart : {'0', '1', '2', '3'}) {
    std::uint32_t flags = 0;
    avr_ioctl(avr_, static_cast<std::uint32_t>(AVR_IOCTL_UART_SET_FLAGS(uart)), &flags);
  }
  // The bump switch is the only external driver of PD2: simavr then keeps it over the pull-up.
  avr_ioport_external_t external{};
  external.name = 'D';
  external.mask = 1 << 2;
  external.value = bump_pressed_ ? 0 : 1 << 2;
  avr_ioctl(avr_, AVR_IOCTL_IOPORT_SET_EXTERNAL('D'), &external);
  link_xoff_ = false;
  ApplyInputs();
}

void SimavrHarness::ApplyInputs() {
  for (int ch = 0; ch < 16; ++ch) {
    avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, static_cast<int>(ADC_IRQ_ADC0) + ch),
                  adc_mv_[ch]);
  }
  avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_IOPORT_GETIRQ('D'), 2), bump_pressed_ ? 0 : 1);
  // The irq is filtered on equal values, and a reset clears PIND: set the pin level directly.
  if (bump_pressed_) {
    avr_->data[kPind] = static_cast<std::uint8_t>(avr_->data[kPind] & ~(1u << 2));
  } else {
    avr_->data[kPind] = static_cast<std::uint8_t>(avr_->data[kPind] | (1u << 2));
  }
}

std::uint64_t SimavrHarness::UsToCycles(core::TimeUs us) const {
  return us <= 0 ? 0 : static_cast<std::uint64_t>(us) * (options_.cpu_hz / 1000000u);
}

core::TimeUs SimavrHarness::now_us() const {
  return static_cast<core::TimeUs>(avr_->cycle / (options_.cpu_hz / 1000000u));
}

core::Status SimavrHarness::RunUntil(core::TimeUs until_us) {
  if (halted_) return core::FailedPreconditionError("the simulated core has halted");
  const std::uint64_t target = UsToCycles(until_us);
  const std::uint64_t sample_cycles = UsToCycles(options_.motor_sample_period_us);
  while (avr_->cycle < target) {
    const std::uint64_t chunk_end = std::min(target, next_motor_sample_cycle_);
    while (avr_->cycle < chunk_end) {
      const int state = avr_run(avr_);
      if (state == cpu_Done || state == cpu_Crashed || state == cpu_Stopped) {
        halted_ = true;
        terminated_ = state == cpu_Done;  // simavr freed the core itself
        return core::InternalError(state == cpu_Done
                                       ? "firmware slept with interrupts off (core done)"
                                       : "firmware crashed the simulated core");
      }
    }
    if (avr_->cycle >= next_motor_sample_cycle_) {
      SampleMotor();
      while (next_motor_sample_cycle_ <= avr_->cycle) next_motor_sample_cycle_ += sample_cycles;
    }
    // A reset from inside (the watchdog) cancels every cycle timer, ours included.
    if ((!host_tx_.empty() || !servo_tx_.empty()) &&
        avr_cycle_timer_status(avr_, OnEventTimer, this) == 0) {
      ArmEventTimer();
    }
  }
  return core::Status::Ok();
}

void SimavrHarness::Reset() {
  if (halted_) return;
  avr_reset(avr_);
  ++counters_.resets;
  avr_->data[kMcusr] = kExtrf;
  ConfigurePeripherals();
  // The servo and the IMU keep their power; what the firmware had queued is gone.
  servo_tx_.clear();
  twi_peer_ = nullptr;
  ArmEventTimer();
}

void SimavrHarness::SendToFirmware(std::span<const std::uint8_t> bytes) {
  if (halted_ || bytes.empty()) return;
  // A byte reaches the receiver with its stop bit, one byte time after it starts.
  const std::uint64_t byte_cycles =
      static_cast<std::uint64_t>(kBitsPerByte) * options_.cpu_hz / options_.link_baud;
  if (host_tx_.empty()) {
    next_host_byte_cycle_ = std::max(next_host_byte_cycle_, avr_->cycle + byte_cycles);
  }
  host_tx_.insert(host_tx_.end(), bytes.begin(), bytes.end());
  ArmEventTimer();
}

std::vector<TimedByte> SimavrHarness::TakeFromFirmware() {
  std::vector<TimedByte> out;
  out.swap(captured_);
  return out;
}

void SimavrHarness::SetAdcMillivolts(int channel, std::uint32_t millivolts) {
  if (channel < 0 || channel >= 16) return;
  adc_mv_[channel] = std::min<std::uint32_t>(millivolts, 5000);
  if (!halted_) {
    avr_raise_irq(
        avr_io_getirq(avr_, AVR_IOCTL_ADC_GETIRQ, static_cast<int>(ADC_IRQ_ADC0) + channel),
        adc_mv_[channel]);
  }
}

void SimavrHarness::SetIrRangeM(int sensor, double range_m) {
  if (sensor < 0 || sensor > 2) return;
  SetAdcMillivolts(sensor, static_cast<std::uint32_t>(std::lround(IrVoltage(range_m) * 1000.0)));
}

void SimavrHarness::SetBatteryMainV(double volts) {
  SetAdcMillivolts(3, static_cast<std::uint32_t>(std::lround(std::max(volts, 0.0) / 6.0 * 1000.0)));
}

void SimavrHarness::SetBatteryAuxV(double volts) {
  SetAdcMillivolts(4, static_cast<std::uint32_t>(std::lround(std::max(volts, 0.0) / 3.0 * 1000.0)));
}

void SimavrHarness::SetCurrentA(double amps) {
  SetAdcMillivolts(5,
                   static_cast<std::uint32_t>(std::lround(std::max(2500.0 + 100.0 * amps, 0.0))));
}

void SimavrHarness::SetBoardTempC(double celsius) {
  SetAdcMillivolts(6,
                   static_cast<std::uint32_t>(std::lround(std::max(500.0 + 10.0 * celsius, 0.0))));
}

void SimavrHarness::SetBumpPressed(bool pressed) {
  bump_pressed_ = pressed;
  if (halted_) return;
  avr_ioport_external_t external{};
  external.name = 'D';
  external.mask = 1 << 2;
  external.value = pressed ? 0 : 1 << 2;
  avr_ioctl(avr_, AVR_IOCTL_IOPORT_SET_EXTERNAL('D'), &external);
  ApplyInputs();
}

MotorOutput SimavrHarness::motor() const {
  MotorOutput out;
  if (halted_) return out;
  const avr_ioport_state_t a = PortState(avr_, 'A');
  out.in1 = PinDriven(a, 0);
  out.in2 = PinDriven(a, 1);
  const avr_ioport_state_t h = PortState(avr_, 'H');
  const std::uint8_t* d = avr_->data;
  const unsigned wgm = static_cast<unsigned>((d[kTccr4a] & 0x03) | ((d[kTccr4b] >> 1) & 0x0c));
  const unsigned com = (d[kTccr4a] >> 6) & 0x03;
  const bool clock_on = (d[kTccr4b] & 0x07) != 0;
  const bool pin_output = (h.ddr >> 3) & 1;
  const unsigned ocr = static_cast<unsigned>(d[kOcr4al] | (d[kOcr4al + 1] << 8));
  const unsigned icr = static_cast<unsigned>(d[kIcr4l] | (d[kIcr4l + 1] << 8));
  unsigned top = 0;
  switch (wgm) {
    case 1:
    case 5:
      top = 0xff;
      break;
    case 2:
    case 6:
      top = 0x1ff;
      break;
    case 3:
    case 7:
      top = 0x3ff;
      break;
    case 8:
    case 10:
    case 14:
      top = icr;
      break;
    default:
      top = 0;  // not a PWM mode with OCR4A as compare (or OCR4A is TOP)
  }
  if (!pin_output) return out;
  if (com == 0 || top == 0 || !clock_on) {
    // OC4A disconnected (or no PWM): the pin is a plain output.
    out.duty = (h.port >> 3) & 1 ? 1.0 : 0.0;
    return out;
  }
  out.pwm_enabled = com >= 2;
  double duty = std::min(1.0, static_cast<double>(ocr) / static_cast<double>(top));
  if (com == 3) duty = 1.0 - duty;   // inverting
  out.duty = com >= 2 ? duty : 0.5;  // com 1: toggle on match, a square wave
  return out;
}

void SimavrHarness::SampleMotor() {
  const MotorOutput m = motor();
  if (motor_trace_.empty() || !(motor_trace_.back().output == m)) {
    if (motor_trace_.size() < kMaxMotorTrace) motor_trace_.push_back({now_us(), m});
  }
}

void SimavrHarness::ArmEventTimer() {
  if (halted_) return;
  std::uint64_t due = 0;
  if (!host_tx_.empty() && !link_xoff_) due = std::max(next_host_byte_cycle_, avr_->cycle);
  if (!servo_tx_.empty()) {
    const std::uint64_t s = std::max(servo_tx_.front().cycle, avr_->cycle);
    due = due == 0 ? s : std::min(due, s);
  }
  if (due == 0) {
    avr_cycle_timer_cancel(avr_, OnEventTimer, this);
    return;
  }
  avr_cycle_timer_register(avr_, std::max<std::uint64_t>(due - avr_->cycle, 1), OnEventTimer, this);
}

std::uint64_t SimavrHarness::OnEventTimer(avr_t* /*avr*/, std::uint64_t /*when*/, void* param) {
  return static_cast<SimavrHarness*>(param)->ServiceEvents();
}

std::uint64_t SimavrHarness::ServiceEvents() {
  const std::uint64_t now = avr_->cycle;
  const std::uint64_t link_byte_cycles =
      static_cast<std::uint64_t>(kBitsPerByte) * options_.cpu_hz / options_.link_baud;
  if (!host_tx_.empty() && !link_xoff_ && next_host_byte_cycle_ <= now) {
    const std::uint8_t b = host_tx_.front();
    host_tx_.pop_front();
    if ((avr_->data[kUcsr0b] & kRxen) != 0) {
      ++counters_.host_bytes_sent;
    } else {
      ++counters_.host_bytes_dropped;
    }
    avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('0'), UART_IRQ_INPUT), b);
    next_host_byte_cycle_ = std::max(next_host_byte_cycle_ + link_byte_cycles, now + 1);
  }
  while (!servo_tx_.empty() && servo_tx_.front().cycle <= now) {
    const avr_ioport_state_t g = PortState(avr_, 'G');
    if (PinDriven(g, 5)) {
      ++counters_.servo_reply_bytes_lost;  // the buffer still points to transmit
    } else {
      ++counters_.servo_reply_bytes;
      avr_raise_irq(avr_io_getirq(avr_, AVR_IOCTL_UART_GETIRQ('2'), UART_IRQ_INPUT),
                    servo_tx_.front().byte);
    }
    servo_tx_.pop_front();
  }
  std::uint64_t due = 0;
  if (!host_tx_.empty() && !link_xoff_) due = std::max(next_host_byte_cycle_, now + 1);
  if (!servo_tx_.empty()) {
    const std::uint64_t s = std::max(servo_tx_.front().cycle, now + 1);
    due = due == 0 ? s : std::min(due, s);
  }
  return due;
}

void SimavrHarness::OnLinkByte(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* self = static_cast<SimavrHarness*>(param);
  ++self->counters_.firmware_bytes;
  if (self->captured_.size() >= self->options_.max_captured_bytes) {
    ++self->counters_.firmware_bytes_dropped;
    return;
  }
  self->captured_.push_back({self->now_us(), static_cast<std::uint8_t>(value & 0xff)});
}

void SimavrHarness::OnLinkXon(avr_irq_t* /*irq*/, std::uint32_t /*value*/, void* param) {
  auto* self = static_cast<SimavrHarness*>(param);
  if (!self->link_xoff_) return;
  self->link_xoff_ = false;
  self->ArmEventTimer();
}

void SimavrHarness::OnLinkXoff(avr_irq_t* /*irq*/, std::uint32_t /*value*/, void* param) {
  static_cast<SimavrHarness*>(param)->link_xoff_ = true;
}

void SimavrHarness::OnServoByte(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* self = static_cast<SimavrHarness*>(param);
  if (!PinDriven(PortState(self->avr_, 'G'), 5)) {
    ++self->counters_.servo_bytes_unheard;  // the buffer does not pass TXD2 to the bus
    return;
  }
  ++self->counters_.servo_bytes_heard;
  self->servo_reply_scratch_.clear();
  const core::TimeUs now = self->now_us();
  self->servo_.Receive(static_cast<std::uint8_t>(value & 0xff), now, &self->servo_reply_scratch_);
  if (self->servo_reply_scratch_.empty()) return;
  // simavr reports a byte when it is written to UDR2; on the wire it ends one byte time later.
  const std::uint64_t byte_cycles =
      static_cast<std::uint64_t>(kBitsPerByte) * self->options_.cpu_hz / self->options_.servo_baud;
  std::uint64_t at =
      self->avr_->cycle + byte_cycles + self->UsToCycles(self->servo_.return_delay_us());
  if (!self->servo_tx_.empty()) at = std::max(at, self->servo_tx_.back().cycle + byte_cycles);
  for (const std::uint8_t b : self->servo_reply_scratch_) {
    self->servo_tx_.push_back({at, b});
    at += byte_cycles;
  }
  self->ArmEventTimer();
}

void SimavrHarness::OnTwiStatus(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* self = static_cast<SimavrHarness*>(param);
  if (!self->twi_sla_w_pending_) return;
  self->twi_sla_w_pending_ = false;
  // libsimavr 1.6 reports SLA+W as a data byte (0x28/0x30); the data sheet says 0x18/0x20.
  std::uint8_t fixed = 0;
  if (value == 0x28) fixed = 0x18;
  if (value == 0x30) fixed = 0x20;
  if (fixed != 0) {
    self->avr_->data[kTwsr] = static_cast<std::uint8_t>((self->avr_->data[kTwsr] & 0x07) | fixed);
    ++self->counters_.twi_status_fixes;
  }
}

void SimavrHarness::OnTwcrWrite(avr_t* avr, std::uint16_t /*addr*/, std::uint8_t value,
                                void* param) {
  // Data sheet: writing TWINT = 1 clears it, and the unit sets it again when the next status is
  // in TWSR. libsimavr 1.6 leaves it set, so a master polling TWINT reads the previous status.
  if ((value & kTwint) == 0 || (avr->data[kTwcr] & kTwint) == 0) return;
  avr->data[kTwcr] = static_cast<std::uint8_t>(avr->data[kTwcr] & ~kTwint);
  ++static_cast<SimavrHarness*>(param)->counters_.twi_twint_clears;
}

void SimavrHarness::OnTwi(avr_irq_t* /*irq*/, std::uint32_t value, void* param) {
  auto* self = static_cast<SimavrHarness*>(param);
  avr_twi_msg_irq_t msg{};
  msg.u.v = value;
  const std::uint8_t cond = static_cast<std::uint8_t>(msg.u.twi.msg);
  const std::uint8_t addr = static_cast<std::uint8_t>(msg.u.twi.addr);
  const std::uint8_t data = static_cast<std::uint8_t>(msg.u.twi.data);
  avr_irq_t* input = avr_io_getirq(self->avr_, AVR_IOCTL_TWI_GETIRQ(0), TWI_IRQ_INPUT);
  const core::TimeUs now = self->now_us();
  if (cond & TWI_COND_STOP) {
    if (self->twi_peer_ != nullptr) self->twi_peer_->Stop();
    self->twi_peer_ = nullptr;
  }
  if (cond & TWI_COND_START) {
    const std::uint8_t addr7 = addr >> 1;
    TwiDevice* device = addr7 == 0x68   ? static_cast<TwiDevice*>(&self->mpu_)
                        : addr7 == 0x0C ? static_cast<TwiDevice*>(&self->ak_)
                                        : nullptr;
    if (device == nullptr) ++self->counters_.twi_unknown_address;
    self->twi_peer_ = nullptr;
    self->twi_sla_w_pending_ = (addr & 1) == 0;
    if (device != nullptr && device->Address((addr & 1) != 0, now)) {
      self->twi_peer_ = device;
      self->twi_peer_address_ = addr;
      avr_raise_irq(input, avr_twi_irq_msg(TWI_COND_ACK, addr, 1));
    }
    return;
  }
  if (self->twi_peer_ == nullptr) return;
  if (cond & TWI_COND_WRITE) {
    if (self->twi_peer_->Write(data, now)) {
      avr_raise_irq(input, avr_twi_irq_msg(TWI_COND_ACK, self->twi_peer_address_, 1));
    }
  } else if (cond & TWI_COND_READ) {
    avr_raise_irq(
        input, avr_twi_irq_msg(TWI_COND_READ, self->twi_peer_address_, self->twi_peer_->Read(now)));
  }
}

}  // namespace autopilot::hil
