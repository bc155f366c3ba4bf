#include "autopilot/telemetry/mcap_export.hpp"

#include <json/writer.h>

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <sstream>
#include <utility>

#include "autopilot/telemetry/lcm_types.hpp"

namespace autopilot::telemetry {

core::StatusOr<McapExportStats> ExportMcap(const std::string& lcm_log_path,
                                           const std::string& mcap_path,
                                           const McapWriter::Options& options) {
  lcm::LogFile log(lcm_log_path, "r");
  if (!log.good()) return core::NotFoundError("cannot open LCM log " + lcm_log_path);
  auto writer = McapWriter::Open(mcap_path, options);
  if (!writer.ok()) return writer.status();
  const LcmTypes& types = LcmTypes::Project();

  Json::StreamWriterBuilder builder;
  builder["indentation"] = "";
  builder["emitUTF8"] = true;
  const std::unique_ptr<Json::StreamWriter> json(builder.newStreamWriter());

  std::map<std::string, std::uint16_t> schemas;  // by LCM type
  // MCAP channel by (LCM channel, type; "" = raw), and its message count (the sequence).
  std::map<std::pair<std::string, std::string>, std::pair<std::uint16_t, std::uint32_t>> channels;
  auto channel_of = [&](const std::string& topic, const LcmStruct* type) {
    const std::string type_name = type == nullptr ? "" : type->full_name;
    auto it = channels.find({topic, type_name});
    if (it != channels.end()) return it;
    std::uint16_t schema = 0;
    if (type != nullptr) {
      auto s = schemas.find(type_name);
      if (s == schemas.end()) {
        const std::string text = Json::writeString(builder, types.JsonSchema(*type));
        s = schemas.emplace(type_name, writer->AddSchema(type_name, "jsonschema", text)).first;
      }
      schema = s->second;
    }
    const std::uint16_t id = writer->AddChannel(schema, topic, type == nullptr ? "lcm" : "json");
    return channels.emplace(std::make_pair(topic, type_name), std::make_pair(id, 0U)).first;
  };

  McapExportStats stats;
  std::ostringstream text;
  while (const lcm::LogEvent* e = log.readNextEvent()) {
    ++stats.events;
    ++stats.per_channel[e->channel];
    const std::span<const std::uint8_t> bytes(static_cast<const std::uint8_t*>(e->data),
                                              static_cast<std::size_t>(e->datalen));
    const LcmStruct* type = nullptr;
    auto decoded = types.Decode(bytes, &type);
    const std::uint64_t t_ns =
        e->timestamp < 0 ? 0 : static_cast<std::uint64_t>(e->timestamp) * 1000U;
    core::Status written;
    if (decoded.ok()) {
      text.str("");
      json->write(*decoded, &text);
      const std::string s = text.str();
      auto ch = channel_of(e->channel, type);
      written = writer->Write(ch->second.first, ch->second.second++, t_ns, t_ns,
                              {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()});
      ++stats.json;
    } else {
      if (stats.raw == 0) stats.first_raw_reason = e->channel + ": " + decoded.status().message();
      auto ch = channel_of(e->channel, nullptr);
      written = writer->Write(ch->second.first, ch->second.second++, t_ns, t_ns, bytes);
      ++stats.raw;
    }
    if (!written.ok()) return written;
  }
  if (auto s = writer->Close(); !s.ok()) return s;
  return stats;
}

}  // namespace autopilot::telemetry
