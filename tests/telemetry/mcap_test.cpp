// LCM definitions read at run time (telemetry::LcmTypes) and the MCAP writer and export: the
// fingerprints against lcm-gen's, messages decoded against what the generated classes encoded,
// corrupt bytes refused, and the MCAP file walked record by record against the specification.

#include <gtest/gtest.h>
#include <json/reader.h>
#include <zstd.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <string>
#include <vector>

#include "lcm_log_writer.hpp"
#include "autopilot/channel_stats_t.hpp"
#include "autopilot/costmap_t.hpp"
#include "autopilot/drive_command_t.hpp"
#include "autopilot/driver_stats_t.hpp"
#include "autopilot/estimator_source_t.hpp"
#include "autopilot/estop_t.hpp"
#include "autopilot/gnss_fix_t.hpp"
#include "autopilot/header_t.hpp"
#include "autopilot/imu_t.hpp"
#include "autopilot/initial_pose_t.hpp"
#include "autopilot/lidar_odometry_t.hpp"
#include "autopilot/local_path_t.hpp"
#include "autopilot/map_match_t.hpp"
#include "autopilot/mega_state_t.hpp"
#include "autopilot/mission_state_t.hpp"
#include "autopilot/operator_command_t.hpp"
#include "autopilot/pose_estimate_t.hpp"
#include "autopilot/road_segmentation_t.hpp"
#include "autopilot/route_t.hpp"
#include "autopilot/run_info_t.hpp"
#include "autopilot/runtime_stats_t.hpp"
#include "autopilot/safety_status_t.hpp"
#include "autopilot/scan_t.hpp"
#include "autopilot/sim_truth_t.hpp"
#include "autopilot/task_stats_t.hpp"
#include "autopilot/telemetry/foxglove_view.hpp"
#include "autopilot/telemetry/lcm_types.hpp"
#include "autopilot/telemetry/mcap_export.hpp"
#include "autopilot/telemetry/mcap_writer.hpp"

namespace autopilot::telemetry {
namespace {

namespace fs = std::filesystem;

std::uint64_t Fingerprint(const std::string& name) {
  const LcmStruct* s = LcmTypes::Project().Find(name);
  EXPECT_NE(s, nullptr) << name;
  return s == nullptr ? 0 : s->fingerprint;
}

// The hash lcm-gen computes (member names, primitive types, dimensions, nested types) for every
// type the project defines: a generated class's message is recognised by its first 8 bytes.
TEST(LcmTypesTest, FingerprintsAreLcmGens) {
  EXPECT_EQ(LcmTypes::Project().Names().size(), 25U);
  EXPECT_EQ(Fingerprint("autopilot.channel_stats_t"), static_cast<std::uint64_t>(autopilot::channel_stats_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.costmap_t"), static_cast<std::uint64_t>(autopilot::costmap_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.drive_command_t"), static_cast<std::uint64_t>(autopilot::drive_command_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.driver_stats_t"), static_cast<std::uint64_t>(autopilot::driver_stats_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.estimator_source_t"), static_cast<std::uint64_t>(autopilot::estimator_source_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.estop_t"), static_cast<std::uint64_t>(autopilot::estop_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.gnss_fix_t"), static_cast<std::uint64_t>(autopilot::gnss_fix_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.header_t"), static_cast<std::uint64_t>(autopilot::header_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.imu_t"), static_cast<std::uint64_t>(autopilot::imu_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.initial_pose_t"), static_cast<std::uint64_t>(autopilot::initial_pose_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.lidar_odometry_t"), static_cast<std::uint64_t>(autopilot::lidar_odometry_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.local_path_t"), static_cast<std::uint64_t>(autopilot::local_path_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.map_match_t"), static_cast<std::uint64_t>(autopilot::map_match_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.mega_state_t"), static_cast<std::uint64_t>(autopilot::mega_state_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.mission_state_t"), static_cast<std::uint64_t>(autopilot::mission_state_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.operator_command_t"), static_cast<std::uint64_t>(autopilot::operator_command_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.pose_estimate_t"), static_cast<std::uint64_t>(autopilot::pose_estimate_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.road_segmentation_t"), static_cast<std::uint64_t>(autopilot::road_segmentation_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.route_t"), static_cast<std::uint64_t>(autopilot::route_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.run_info_t"), static_cast<std::uint64_t>(autopilot::run_info_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.runtime_stats_t"), static_cast<std::uint64_t>(autopilot::runtime_stats_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.safety_status_t"), static_cast<std::uint64_t>(autopilot::safety_status_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.scan_t"), static_cast<std::uint64_t>(autopilot::scan_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.sim_truth_t"), static_cast<std::uint64_t>(autopilot::sim_truth_t::getHash()));
  EXPECT_EQ(Fingerprint("autopilot.task_stats_t"), static_cast<std::uint64_t>(autopilot::task_stats_t::getHash()));
}

template <class T>
std::vector<std::uint8_t> Encoded(const T& m) {
  std::vector<std::uint8_t> b(static_cast<std::size_t>(m.getEncodedSize()));
  EXPECT_EQ(m.encode(b.data(), 0, static_cast<int>(b.size())), static_cast<int>(b.size()));
  return b;
}

autopilot::scan_t AScan() {
  autopilot::scan_t s{};
  s.header.sample_time_us = 1'234'567'890'123LL;
  s.header.seq = 7;
  s.header.valid = true;
  s.scan_frequency_hz = 7.25F;
  s.complete = true;
  s.num_samples = 3;
  s.angle_rad = {-1.5F, 0.0F, 2.0F};
  s.range_m = {0.5F, 0.0F, 11.75F};
  s.time_offset_us = {0, 47'000, -3};
  return s;
}

TEST(LcmTypesTest, DecodesWhatTheGeneratedClassEncoded) {
  const LcmStruct* type = nullptr;
  auto j = LcmTypes::Project().Decode(Encoded(AScan()), &type);
  ASSERT_TRUE(j.ok()) << j.status().ToString();
  ASSERT_NE(type, nullptr);
  EXPECT_EQ(type->full_name, "autopilot.scan_t");
  const Json::Value& v = *j;
  EXPECT_EQ(v["header"]["sample_time_us"].asInt64(), 1'234'567'890'123LL);
  EXPECT_EQ(v["header"]["seq"].asInt64(), 7);
  EXPECT_TRUE(v["header"]["valid"].asBool());
  EXPECT_FLOAT_EQ(v["scan_frequency_hz"].asFloat(), 7.25F);
  EXPECT_EQ(v["num_samples"].asInt(), 3);
  ASSERT_EQ(v["range_m"].size(), 3U);
  EXPECT_FLOAT_EQ(v["range_m"][2].asFloat(), 11.75F);
  EXPECT_EQ(v["time_offset_us"][2].asInt(), -3);

  // Strings, fixed arrays, byte arrays (base64, as Foxglove's JSON carries bytes).
  autopilot::map_match_t m{};
  m.covariance[4] = 2.5F;
  m.quality = "no walls in view";
  auto mj = LcmTypes::Project().Decode(Encoded(m));
  ASSERT_TRUE(mj.ok()) << mj.status().ToString();
  EXPECT_EQ((*mj)["quality"].asString(), "no walls in view");
  ASSERT_EQ((*mj)["covariance"].size(), 9U);
  EXPECT_FLOAT_EQ((*mj)["covariance"][4].asFloat(), 2.5F);
  autopilot::costmap_t c{};
  c.num_cells = 4;
  c.cells = {0, 254, 255, 'M'};
  auto cj = LcmTypes::Project().Decode(Encoded(c));
  ASSERT_TRUE(cj.ok()) << cj.status().ToString();
  EXPECT_EQ((*cj)["cells"].asString(), "AP7/TQ==");
}

TEST(LcmTypesTest, RefusesCorruptBytes) {
  const std::vector<std::uint8_t> good = Encoded(AScan());
  const LcmTypes& t = LcmTypes::Project();
  for (std::size_t n = 0; n < good.size(); ++n) {  // every truncation
    EXPECT_FALSE(t.Decode({good.data(), n}).ok()) << n;
  }
  std::vector<std::uint8_t> longer = good;
  longer.push_back(0);
  EXPECT_FALSE(t.Decode(longer).ok());
  std::vector<std::uint8_t> unknown = good;
  unknown[0] ^= 0x5A;
  auto u = t.Decode(unknown);
  ASSERT_FALSE(u.ok());
  EXPECT_NE(u.status().message().find("unknown fingerprint"), std::string::npos);
  // num_samples (after the 8-byte fingerprint, the 25-byte header, float, boolean) negative.
  std::vector<std::uint8_t> negative = good;
  negative[8 + 25 + 4 + 1] = 0xFF;
  auto neg = t.Decode(negative);
  ASSERT_FALSE(neg.ok());
  EXPECT_NE(neg.status().message().find("negative array size"), std::string::npos)
      << neg.status().message();
}

TEST(LcmTypesTest, ParseNamesTheFileAndLineOfAMistake) {
  auto unknown = LcmTypes::Parse({{"a.lcm", "package p;\nstruct a {\n  nosuch_t x;\n}\n"}});
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("a.lcm: p.a.x: unknown type nosuch_t"),
            std::string::npos)
      << unknown.status().message();
  auto syntax = LcmTypes::Parse({{"b.lcm", "package p;\nstruct b {\n  int32_t x\n}\n"}});
  ASSERT_FALSE(syntax.ok());
  EXPECT_NE(syntax.status().message().find("b.lcm:4: ';' expected after member x"),
            std::string::npos)
      << syntax.status().message();
  auto late = LcmTypes::Parse(
      {{"c.lcm", "package p;\nstruct c {\n  float v[n];\n  int32_t n;\n}\n"}});
  EXPECT_FALSE(late.ok());
  // Across files, with constants and block comments.
  auto ok = LcmTypes::Parse({{"d.lcm",
                              "package p;\n/* two\nlines */ struct d {\n  const int8_t A = 1, B "
                              "= -2;\n  e inner[2];\n}\n"},
                             {"e.lcm", "package p;\nstruct e { string s; }\n"}});
  ASSERT_TRUE(ok.ok()) << ok.status().ToString();
  ASSERT_NE(ok->Find("p.d"), nullptr);
  EXPECT_EQ(ok->Find("p.d")->members.at(0).type, "p.e");
}

TEST(LcmTypesTest, JsonSchemaDescribesTheJsonForm) {
  const LcmTypes& t = LcmTypes::Project();
  const Json::Value s = t.JsonSchema(*t.Find("autopilot.scan_t"));
  EXPECT_EQ(s["type"].asString(), "object");
  EXPECT_EQ(s["properties"]["header"]["properties"]["seq"]["type"].asString(), "integer");
  EXPECT_EQ(s["properties"]["range_m"]["type"].asString(), "array");
  EXPECT_EQ(s["properties"]["range_m"]["items"]["type"].asString(), "number");
  EXPECT_EQ(s["properties"]["complete"]["type"].asString(), "boolean");
  EXPECT_FALSE(s["properties"]["range_m"]["description"].asString().empty());
  const Json::Value c = t.JsonSchema(*t.Find("autopilot.costmap_t"));
  EXPECT_EQ(c["properties"]["cells"]["contentEncoding"].asString(), "base64");
  const Json::Value m = t.JsonSchema(*t.Find("autopilot.map_match_t"));
  EXPECT_EQ(m["properties"]["covariance"]["maxItems"].asInt(), 9);
}

// A minimal MCAP reader for the test: records of a byte range.
struct Record {
  std::uint8_t op = 0;
  std::uint64_t offset = 0;  // of the opcode
  std::vector<std::uint8_t> body;
};

std::uint64_t Le(const std::vector<std::uint8_t>& b, std::size_t at, int n) {
  std::uint64_t v = 0;
  for (int i = n - 1; i >= 0; --i) v = (v << 8) | b.at(at + static_cast<std::size_t>(i));
  return v;
}

std::vector<Record> Records(const std::vector<std::uint8_t>& b, std::size_t from, std::size_t to) {
  std::vector<Record> out;
  std::size_t at = from;
  while (at < to) {
    Record r;
    r.op = b.at(at);
    r.offset = at;
    const std::uint64_t len = Le(b, at + 1, 8);
    r.body.assign(b.begin() + static_cast<std::ptrdiff_t>(at + 9),
                  b.begin() + static_cast<std::ptrdiff_t>(at + 9 + len));
    at += 9 + len;
    out.push_back(std::move(r));
  }
  EXPECT_EQ(at, to);
  return out;
}

std::vector<std::uint8_t> ReadFile(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}


class McapExportTest : public ::testing::TestWithParam<std::string> {};

// Every event of the log in the MCAP, in chunks of at most 2 KiB: JSON with its schema where the
// type is known, the bytes as they were otherwise; the summary's statistics, chunk indexes and
// summary offsets point where the records are, and each chunk's message index at its messages.
TEST_P(McapExportTest, KeepsEveryEventChunkedAndIndexed) {
  const fs::path dir = fs::temp_directory_path() / ("mcap_export_" + GetParam());
  fs::create_directories(dir);
  const std::string log = (dir / "in.lcm").string();
  const std::string out = (dir / "out.mcap").string();
  std::vector<std::tuple<std::string, std::int64_t, std::vector<std::uint8_t>>> events;
  for (int i = 0; i < 60; ++i) {
    autopilot::scan_t s = AScan();
    s.header.seq = i;
    events.emplace_back("SCAN", 1'000'000 + 100'000 * i, Encoded(s));
    if (i % 10 == 0) events.emplace_back("OTHER", 1'000'000 + 100'000 * i + 1, std::vector<std::uint8_t>(13, 0xAB));
  }
  WriteLcmLog(log, events);
  McapExportOptions options;
  options.writer.compression = GetParam() == "zstd" ? "zstd" : "";
  options.writer.chunk_size = 2048;
  auto stats = ExportMcap(log, out, options);
  ASSERT_TRUE(stats.ok()) << stats.status().ToString();
  EXPECT_EQ(stats->events, 66U);
  EXPECT_EQ(stats->json, 60U);
  EXPECT_EQ(stats->raw, 6U);
  EXPECT_EQ(stats->foxglove, 60U);  // a /scan (foxglove.LaserScan) for each SCAN

  const std::vector<std::uint8_t> b = ReadFile(out);
  const std::vector<std::uint8_t> magic = {0x89, 'M', 'C', 'A', 'P', 0x30, '\r', '\n'};
  ASSERT_GT(b.size(), 16U + 29U);
  ASSERT_TRUE(std::equal(magic.begin(), magic.end(), b.begin()));
  ASSERT_TRUE(std::equal(magic.begin(), magic.end(), b.end() - 8));
  const std::size_t footer = b.size() - 8 - 29;
  ASSERT_EQ(b[footer], 0x02);
  const std::uint64_t summary_start = Le(b, footer + 9, 8);
  const std::uint64_t summary_offset_start = Le(b, footer + 17, 8);
  ASSERT_GT(summary_start, 0U);
  ASSERT_GT(summary_offset_start, summary_start);

  std::map<std::uint8_t, int> summary_ops;
  std::vector<Record> chunk_indexes;
  std::uint64_t stats_messages = 0;
  for (const Record& r : Records(b, summary_start, summary_offset_start)) {
    ++summary_ops[r.op];
    if (r.op == 0x08) chunk_indexes.push_back(r);
    if (r.op == 0x0B) stats_messages = Le(r.body, 0, 8);
  }
  EXPECT_EQ(summary_ops[0x03], 2);  // autopilot.scan_t, foxglove.LaserScan
  EXPECT_EQ(summary_ops[0x04], 3);  // SCAN as JSON, OTHER as bytes, /scan
  EXPECT_EQ(summary_ops[0x0B], 1);
  EXPECT_EQ(stats_messages, 126U);
  EXPECT_GT(chunk_indexes.size(), 3U);  // 2 KiB chunks
  for (const Record& so : Records(b, summary_offset_start, footer)) {
    ASSERT_EQ(so.op, 0x0E);
    const std::uint64_t start = Le(so.body, 1, 8);
    EXPECT_EQ(b.at(start), so.body[0]) << "a summary offset points at its group";
  }

  // Each chunk: where its index says, its records decompress to their stated size, and the
  // message index of each channel points at that channel's messages in the records.
  std::uint64_t messages = 0;
  int json_ok = 0;
  for (const Record& ci : chunk_indexes) {
    const std::uint64_t at = Le(ci.body, 16, 8);
    ASSERT_EQ(b.at(at), 0x06);
    const std::vector<Record> chunk = Records(b, at, at + Le(ci.body, 24, 8));
    ASSERT_EQ(chunk.size(), 1U);
    const std::vector<std::uint8_t>& c = chunk[0].body;
    const std::uint64_t uncompressed = Le(c, 16, 8);
    const std::uint64_t clen = Le(c, 28, 4);
    const std::string compression(c.begin() + 32, c.begin() + 32 + static_cast<std::ptrdiff_t>(clen));
    const std::size_t rec_at = 32 + clen + 8;
    std::vector<std::uint8_t> records(c.begin() + static_cast<std::ptrdiff_t>(rec_at), c.end());
    EXPECT_EQ(compression, options.writer.compression);
    if (compression == "zstd") {
      std::vector<std::uint8_t> raw(uncompressed);
      ASSERT_EQ(ZSTD_decompress(raw.data(), raw.size(), records.data(), records.size()), uncompressed);
      records = raw;
    }
    ASSERT_EQ(records.size(), uncompressed);
    std::map<std::uint64_t, std::uint16_t> message_at;  // offset -> channel
    for (const Record& r : Records(records, 0, records.size())) {
      if (r.op != 0x05) continue;
      ++messages;
      message_at[r.offset] = static_cast<std::uint16_t>(Le(r.body, 0, 2));
      Json::Value v;
      std::string err;
      const std::string text(r.body.begin() + 22, r.body.end());
      std::istringstream in(text);
      if (Json::parseFromStream(Json::CharReaderBuilder(), in, &v, &err)) ++json_ok;
    }
    const std::uint64_t mi_len = Le(ci.body, 32 + Le(ci.body, 32, 4) + 4, 8);
    const std::uint64_t mi_start = at + Le(ci.body, 24, 8);
    std::size_t indexed = 0;
    for (const Record& mi : Records(b, mi_start, mi_start + mi_len)) {
      ASSERT_EQ(mi.op, 0x07);
      const auto channel = static_cast<std::uint16_t>(Le(mi.body, 0, 2));
      const std::uint64_t n = Le(mi.body, 2, 4) / 16;
      for (std::uint64_t k = 0; k < n; ++k) {
        const std::uint64_t off = Le(mi.body, 6 + 16 * k + 8, 8);
        ASSERT_EQ(message_at.count(off), 1U);
        EXPECT_EQ(message_at[off], channel);
        ++indexed;
      }
    }
    EXPECT_EQ(indexed, message_at.size());
  }
  EXPECT_EQ(messages, 126U);
  EXPECT_EQ(json_ok, 120);
  fs::remove_all(dir);
}

INSTANTIATE_TEST_SUITE_P(Compression, McapExportTest, ::testing::Values("zstd", "none"));

// The robot's pose as Foxglove's frames: map -> odom composed with odom -> base_link is the
// estimate's map pose; the fix and the estimate as LocationFix; /log only when the words change.
TEST(FoxgloveViewTest, FramesComposeToTheMapPoseAndTheLogSaysChanges) {
  FoxgloveView view;
  Json::Value pose(Json::objectValue);
  pose["header"]["sample_time_us"] = Json::Int64{2'500'000};
  pose["x_m"] = 10.0;
  pose["y_m"] = -4.0;
  pose["yaw_rad"] = 1.2;
  pose["odom_x_m"] = 3.0;
  pose["odom_y_m"] = 1.0;
  pose["odom_yaw_rad"] = 0.4;
  pose["lat_deg"] = 51.5;
  pose["lon_deg"] = -0.1;
  pose["position_initialised"] = true;
  pose["converged"] = true;
  for (int i = 0; i < 9; ++i) pose["covariance"].append(i == 0 ? 0.09 : i == 4 ? 0.04 : 0.0);
  const std::vector<FoxgloveMessage> out = view.From("POSE_ESTIMATE", pose);
  ASSERT_EQ(out.size(), 3U);
  EXPECT_EQ(out[0].topic, "/estimate");
  EXPECT_DOUBLE_EQ(out[0].message["latitude"].asDouble(), 51.5);
  EXPECT_DOUBLE_EQ(out[0].message["position_covariance"][0].asDouble(), 0.09);
  EXPECT_EQ(out[0].message["timestamp"]["sec"].asInt(), 2);
  EXPECT_EQ(out[0].message["timestamp"]["nsec"].asInt(), 500'000'000);
  ASSERT_EQ(out[1].topic, "/tf");
  const Json::Value& mo = out[1].message["transforms"][0];
  const Json::Value& ob = out[1].message["transforms"][1];
  EXPECT_EQ(mo["parent_frame_id"].asString(), "map");
  EXPECT_EQ(ob["child_frame_id"].asString(), "base_link");
  auto yaw = [](const Json::Value& q) {
    return 2.0 * std::atan2(q["z"].asDouble(), q["w"].asDouble());
  };
  const double a = yaw(mo["rotation"]);
  const double bx = ob["translation"]["x"].asDouble(), by = ob["translation"]["y"].asDouble();
  EXPECT_NEAR(mo["translation"]["x"].asDouble() + std::cos(a) * bx - std::sin(a) * by, 10.0, 1e-9);
  EXPECT_NEAR(mo["translation"]["y"].asDouble() + std::sin(a) * bx + std::cos(a) * by, -4.0, 1e-9);
  EXPECT_NEAR(a + yaw(ob["rotation"]), 1.2, 1e-9);
  EXPECT_EQ(out[2].topic, "/robot");

  Json::Value fix(Json::objectValue);
  fix["has_fix"] = false;
  EXPECT_TRUE(view.From("GNSS_FIX", fix).empty());
  fix["has_fix"] = true;
  fix["lat_deg"] = 51.4;
  fix["hdop"] = 0.8;
  const auto g = view.From("GNSS_FIX", fix);
  ASSERT_EQ(g.size(), 1U);
  EXPECT_NEAR(g[0].message["position_covariance"][0].asDouble(), 4.0, 1e-9);  // (0.8 * 2.5)^2

  Json::Value safety(Json::objectValue);
  safety["drive_allowed"] = false;
  safety["reason"] = "GNSS_FIX silent since 1.2 s";
  safety["action"] = "WAIT";
  const auto first = view.From("SAFETY_STATUS", safety);
  ASSERT_EQ(first.size(), 1U);
  EXPECT_EQ(first[0].message["level"].asInt(), 3);
  EXPECT_EQ(first[0].message["message"].asString(),
            "drive not allowed: GNSS_FIX silent since 1.2 s (WAIT)");
  EXPECT_TRUE(view.From("SAFETY_STATUS", safety).empty());  // the same words: nothing new
  safety["drive_allowed"] = true;
  safety["action"] = "NONE";
  EXPECT_EQ(view.From("SAFETY_STATUS", safety).size(), 1U);
  EXPECT_TRUE(view.From("IMU", safety).empty());
}

// The sensors' frames hang off base_link where [vehicle] mounts them: the camera's optical axis
// (z of camera_optical) looks ahead and down by the mount's pitch; the scan is in `laser`.
TEST(FoxgloveViewTest, SensorFramesAreTheMountsAndTheScanIsInTheLaserFrame) {
  FoxgloveView::Options o;
  o.lidar_x_m = 0.15;
  o.camera_x_m = 0.2;
  o.camera_z_m = 0.3;
  o.camera_pitch_rad = 0.25;
  o.gnss_z_m = 0.4;
  FoxgloveView view(o);
  Json::Value pose(Json::objectValue);
  pose["position_initialised"] = true;
  for (int i = 0; i < 9; ++i) pose["covariance"].append(0.0);
  const std::vector<FoxgloveMessage> out = view.From("POSE_ESTIMATE", pose);
  ASSERT_GE(out.size(), 2U);
  ASSERT_EQ(out[1].topic, "/tf");
  std::map<std::string, Json::Value> child;
  for (const Json::Value& t : out[1].message["transforms"]) {
    child[t["child_frame_id"].asString()] = t;
  }
  ASSERT_EQ(child.size(), 6U);  // odom, base_link, laser, gnss, camera, camera_optical
  EXPECT_EQ(child["laser"]["parent_frame_id"].asString(), "base_link");
  EXPECT_DOUBLE_EQ(child["laser"]["translation"]["x"].asDouble(), 0.15);
  EXPECT_DOUBLE_EQ(child["gnss"]["translation"]["z"].asDouble(), 0.4);
  EXPECT_DOUBLE_EQ(child["camera"]["translation"]["z"].asDouble(), 0.3);
  EXPECT_EQ(child["camera_optical"]["parent_frame_id"].asString(), "camera");
  // The optical z axis in base_link: rotate (0, 0, 1) by camera's then camera_optical's
  // quaternion.
  auto rotate = [](const Json::Value& q, const std::array<double, 3>& v) {
    const double w = q["w"].asDouble(), x = q["x"].asDouble(), y = q["y"].asDouble(),
                 z = q["z"].asDouble();
    const std::array<double, 3> u = {x, y, z};
    const std::array<double, 3> t = {2.0 * (u[1] * v[2] - u[2] * v[1]),
                                     2.0 * (u[2] * v[0] - u[0] * v[2]),
                                     2.0 * (u[0] * v[1] - u[1] * v[0])};
    return std::array<double, 3>{v[0] + w * t[0] + (u[1] * t[2] - u[2] * t[1]),
                                 v[1] + w * t[1] + (u[2] * t[0] - u[0] * t[2]),
                                 v[2] + w * t[2] + (u[0] * t[1] - u[1] * t[0])};
  };
  const auto in_camera = rotate(child["camera_optical"]["rotation"], {0.0, 0.0, 1.0});
  EXPECT_NEAR(in_camera[0], 1.0, 1e-9);  // optical z = the camera's forward x
  const auto axis = rotate(child["camera"]["rotation"], in_camera);
  EXPECT_NEAR(axis[0], std::cos(0.25), 1e-9);
  EXPECT_NEAR(axis[1], 0.0, 1e-9);
  EXPECT_NEAR(axis[2], -std::sin(0.25), 1e-9);  // down
  const auto x_right = rotate(child["camera_optical"]["rotation"], {1.0, 0.0, 0.0});
  EXPECT_NEAR(x_right[1], -1.0, 1e-9);  // optical x = right = -y

  Json::Value scan(Json::objectValue);
  scan["angle_rad"].append(0.5);
  scan["angle_rad"].append(-0.5);
  scan["range_m"].append(2.0);
  scan["range_m"].append(3.0);
  const auto s = view.From("SCAN", scan);
  ASSERT_EQ(s.size(), 1U);
  EXPECT_EQ(s[0].message["frame_id"].asString(), "laser");
  EXPECT_DOUBLE_EQ(s[0].message["start_angle"].asDouble(), -0.5);
  EXPECT_DOUBLE_EQ(s[0].message["ranges"][0].asDouble(), 3.0);
}

// A camera image: base64 of the bytes, with its format, frame and time.
TEST(FoxgloveViewTest, CompressedImageCarriesTheBytes) {
  const Json::Value m =
      FoxgloveView::CompressedImage(1'250'000, "camera_optical", "jpeg", {0xFF, 0xD8, 0x01, 0x02});
  EXPECT_EQ(m["data"].asString(), "/9gBAg==");
  EXPECT_EQ(m["format"].asString(), "jpeg");
  EXPECT_EQ(m["frame_id"].asString(), "camera_optical");
  EXPECT_EQ(m["timestamp"]["nsec"].asInt(), 250'000'000);
  EXPECT_TRUE(FoxgloveView::Schema("foxglove.CompressedImage").isObject());
  EXPECT_EQ(Base64(std::vector<std::uint8_t>{'M', 'a'}), "TWE=");
}

// Every topic the view gives has a schema, titled with its name.
TEST(FoxgloveViewTest, EveryTopicHasItsSchema) {
  for (const auto& [topic, schema] : FoxgloveView::Topics()) {
    const Json::Value s = FoxgloveView::Schema(schema);
    ASSERT_TRUE(s.isObject()) << topic;
    EXPECT_EQ(s["title"].asString(), schema);
  }
  EXPECT_TRUE(FoxgloveView::Schema("foxglove.Nope").isNull());
}

TEST(McapExportErrorTest, SaysWhatItCannotOpen) {
  auto missing = ExportMcap("/nonexistent/in.lcm", "/tmp/x.mcap");
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(missing.status().message().find("cannot open LCM log"), std::string::npos);
  McapWriter::Options bad;
  bad.compression = "lz5";
  EXPECT_FALSE(McapWriter::Open("/tmp/x.mcap", bad).ok());
}

}  // namespace
}  // namespace autopilot::telemetry
