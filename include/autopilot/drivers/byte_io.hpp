#pragma once
// Where a driver's bytes come from and go to: a real ByteSource (serial port, TCP, UDP) on the
// robot, or the simulated device's byte channels in `autopilot sim`. The driver above it is the
// same code either way.
// Thread-safety: one driver task uses one ByteIo.

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "autopilot/core/channel.hpp"
#include "autopilot/core/time.hpp"
#include "autopilot/drivers/byte_source.hpp"

namespace autopilot::drivers {

// Bytes with the arrival time of the last of them on the process clock.
struct ByteChunk {
  core::TimeUs time_us = 0;
  std::vector<std::uint8_t> bytes;
};

class ByteIo {
 public:
  virtual ~ByteIo() = default;
  // Everything that arrived up to `now_us`, without waiting.
  virtual void Read(core::TimeUs now_us, std::vector<ByteChunk>* out) = 0;
  virtual void Write(std::span<const std::uint8_t> bytes, core::TimeUs now_us) = 0;
  virtual std::string Describe() const = 0;
  virtual std::string State() const = 0;
  virtual std::int64_t reopens() const = 0;
};

// The simulator's side: `rx` carries what the simulated device sent, `tx` what the driver wrote.
class ChannelByteIo final : public ByteIo {
 public:
  ChannelByteIo(core::FifoChannel<ByteChunk>* rx, core::FifoChannel<ByteChunk>* tx)
      : rx_(rx), tx_(tx) {}
  void Read(core::TimeUs now_us, std::vector<ByteChunk>* out) override;
  void Write(std::span<const std::uint8_t> bytes, core::TimeUs now_us) override;
  std::string Describe() const override { return "sim"; }
  std::string State() const override { return "open"; }
  std::int64_t reopens() const override { return 0; }

 private:
  core::FifoChannel<ByteChunk>* const rx_;
  core::FifoChannel<ByteChunk>* const tx_;
};

// The robot's side: reads whatever the source has (never blocks), stamped with `now_us`.
class SourceByteIo final : public ByteIo {
 public:
  explicit SourceByteIo(std::unique_ptr<drivers::ByteSource> source) : source_(std::move(source)) {}
  void Read(core::TimeUs now_us, std::vector<ByteChunk>* out) override;
  void Write(std::span<const std::uint8_t> bytes, core::TimeUs now_us) override;
  std::string Describe() const override { return source_->Describe(); }
  std::string State() const override { return drivers::SourceStateName(source_->state()); }
  std::int64_t reopens() const override {
    return static_cast<std::int64_t>(source_->counters().reopens);
  }

 private:
  std::unique_ptr<drivers::ByteSource> source_;
  std::vector<std::uint8_t> buffer_ = std::vector<std::uint8_t>(4096);
};

}  // namespace autopilot::drivers
