#include "autopilot/drivers/byte_io.hpp"

namespace autopilot::drivers {

void ChannelByteIo::Read(core::TimeUs now_us, std::vector<ByteChunk>* out) {
  (void)now_us;  // the simulator publishes chunks when they have arrived
  while (auto m = rx_->Pop()) out->push_back(m->payload);
}

void ChannelByteIo::Write(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  tx_->Publish(now_us, ByteChunk{now_us, {bytes.begin(), bytes.end()}});
}

void SourceByteIo::Read(core::TimeUs now_us, std::vector<ByteChunk>* out) {
  // Bounded: a flood cannot keep the task here for more than a few buffers.
  for (int i = 0; i < 8; ++i) {
    const drivers::IoResult r = source_->ReadSome(buffer_, 0);
    if (r.status != drivers::IoStatus::kData || r.bytes == 0) return;
    out->push_back(ByteChunk{
        now_us, {buffer_.begin(), buffer_.begin() + static_cast<std::ptrdiff_t>(r.bytes)}});
  }
}

void SourceByteIo::Write(std::span<const std::uint8_t> bytes, core::TimeUs now_us) {
  (void)now_us;
  source_->Write(bytes, 2'000);
}

}  // namespace autopilot::drivers
