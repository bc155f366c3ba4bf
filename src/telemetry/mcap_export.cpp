#include "autopilot/telemetry/mcap_export.hpp"

#include <json/writer.h>

#include <lcm/lcm-cpp.hpp>
#include <memory>
#include <sstream>
#include <utility>

#include "autopilot/telemetry/foxglove_view.hpp"
#include "autopilot/telemetry/lcm_types.hpp"

namespace autopilot::telemetry {

core::StatusOr<McapExportStats> ExportMcap(const std::string& lcm_log_path,
                                           const std::string& mcap_path,
                                           const McapExportOptions& options) {
  lcm::LogFile log(lcm_log_path, "r");
  if (!log.good()) return core::NotFoundError("cannot open LCM log " + lcm_log_path);
  auto writer = McapWriter::Open(mcap_path, options.writer);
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

  // Foxglove's topics: one schema each, one channel per topic.
  FoxgloveView view(options.view);
  std::map<std::string, std::uint16_t> foxglove_schemas;
  std::map<std::string, std::pair<std::uint16_t, std::uint32_t>> foxglove_channels;
  auto foxglove_channel = [&](const FoxgloveMessage& m) {
    auto it = foxglove_channels.find(m.topic);
    if (it != foxglove_channels.end()) return it;
    auto s = foxglove_schemas.find(m.schema);
    if (s == foxglove_schemas.end()) {
      const std::string text = Json::writeString(builder, FoxgloveView::Schema(m.schema));
      s = foxglove_schemas.emplace(m.schema, writer->AddSchema(m.schema, "jsonschema", text)).first;
    }
    const std::uint16_t id = writer->AddChannel(s->second, m.topic, "json");
    return foxglove_channels.emplace(m.topic, std::make_pair(id, 0U)).first;
  };

  McapExportStats stats;
  std::ostringstream text;
  auto write_json = [&](std::uint16_t channel, std::uint32_t seq, std::uint64_t t_ns,
                        const Json::Value& v) {
    text.str("");
    json->write(v, &text);
    const std::string s = text.str();
    return writer->Write(channel, seq, t_ns, t_ns,
                         {reinterpret_cast<const std::uint8_t*>(s.data()), s.size()});
  };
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
      auto ch = channel_of(e->channel, type);
      written = write_json(ch->second.first, ch->second.second++, t_ns, *decoded);
      ++stats.json;
      if (options.foxglove) {
        for (const FoxgloveMessage& m : view.From(e->channel, *decoded)) {
          if (!written.ok()) break;
          auto fc = foxglove_channel(m);
          written = write_json(fc->second.first, fc->second.second++, t_ns, m.message);
          ++stats.foxglove;
        }
      }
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
