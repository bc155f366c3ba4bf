// The real NEO-M8N capture against gpsd's reference decode (tests/data/gnss_neo_m8n/README.md).

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/nmea_decode.hpp"

namespace autopilot::drivers {
namespace {

const std::string kDir = std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/";

std::string ReadFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

std::vector<std::string> Lines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    lines.push_back(line);
  }
  return lines;
}

// The raw text of "key":value in a flat JSON object (quotes stripped), if present.
std::optional<std::string> Field(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) return std::nullopt;
  std::size_t begin = at + tag.size();
  std::size_t end = json.find_first_of(",}", begin);
  if (json[begin] == '"') {
    ++begin;
    end = json.find('"', begin);
  }
  return json.substr(begin, end - begin);
}

int Decimals(const std::string& number) {
  const std::size_t dot = number.find('.');
  return dot == std::string::npos ? 0 : static_cast<int>(number.size() - dot - 1);
}

// Our printed value agrees with the reference to the reference's printed precision (one unit
// of its last digit), and we print at least as many decimals.
::testing::AssertionResult SameToPrecision(const std::string& key, const std::string& ref,
                                           const std::optional<std::string>& ours) {
  if (!ours) return ::testing::AssertionFailure() << key << " missing";
  if (Decimals(*ours) < Decimals(ref)) {
    return ::testing::AssertionFailure() << key << " printed with fewer decimals: " << *ours;
  }
  const double tolerance = std::pow(10.0, -Decimals(ref)) * (1.0 + 1e-9);
  if (std::fabs(std::stod(*ours) - std::stod(ref)) > tolerance) {
    return ::testing::AssertionFailure() << key << " " << *ours << " vs reference " << ref;
  }
  return ::testing::AssertionSuccess();
}

class NeoM8nCaptureTest : public ::testing::Test {
 protected:
  void SetUp() override {
    log_ = ReadFile(kDir + "neo-m8n.log");
    chk_ = Lines(ReadFile(kDir + "neo-m8n.log.chk"));
    ASSERT_FALSE(log_.empty());
    ASSERT_FALSE(chk_.empty());
    std::istringstream in(log_);
    std::ostringstream out;
    ASSERT_EQ(DecodeNmea(in, out), 0);
    decoded_ = Lines(out.str());
    ASSERT_GE(decoded_.size(), 2u);
  }

  std::string log_;
  std::vector<std::string> chk_;
  std::vector<std::string> decoded_;
};

TEST_F(NeoM8nCaptureTest, EveryReferenceFixIsDecoded) {
  // gpsd's harness prints 2034 for the capture's year; the RMC date is 2015-03-18. The time of
  // day is compared as printed, and the date is checked to be the RMC's.
  std::size_t next = 0;  // matches must come in the reference's order
  int matched = 0;
  for (const std::string& ref : chk_) {
    if (ref.rfind("{\"class\":\"TPV\"", 0) != 0) continue;
    const std::optional<std::string> lat = Field(ref, "lat");
    const std::optional<std::string> lon = Field(ref, "lon");
    ASSERT_TRUE(lat && lon) << ref;
    bool found = false;
    for (std::size_t i = next; i < decoded_.size() - 1 && !found; ++i) {
      const std::string& line = decoded_[i];
      if (!SameToPrecision("lat", *lat, Field(line, "lat_deg")) ||
          !SameToPrecision("lon", *lon, Field(line, "lon_deg"))) {
        continue;
      }
      if (const auto time = Field(ref, "time")) {
        const auto ours = Field(line, "time");
        if (!ours || ours->substr(10) != time->substr(10)) continue;
        EXPECT_EQ(ours->substr(0, 10), "2015-03-18") << line;
      }
      found = true;
      next = i + 1;
      if (const auto alt = Field(ref, "altMSL")) {
        EXPECT_TRUE(SameToPrecision("alt", *alt, Field(line, "alt_msl_m"))) << line;
      }
      if (const auto speed = Field(ref, "speed")) {
        EXPECT_TRUE(SameToPrecision("speed", *speed, Field(line, "speed_mps"))) << line;
      }
      if (const auto track = Field(ref, "track")) {
        EXPECT_TRUE(SameToPrecision("track", *track, Field(line, "course_deg"))) << line;
      }
    }
    EXPECT_TRUE(found) << "reference fix not in the decode: " << ref;
    matched += found ? 1 : 0;
  }
  EXPECT_EQ(matched, 23);
}

TEST_F(NeoM8nCaptureTest, CountersLine) {
  // 293 sentences, all checksums valid (shared/data/README); the 5 "#" header lines are the
  // only skipped bytes. 24 epochs: 171925 (GLL only, before the first RMC: no date) to 171948
  // (cut before its GSA/GSV/GLL, closed at the end of the file).
  std::size_t header_bytes = 0;
  for (const std::string& line : Lines(log_)) {
    if (!line.empty() && line[0] == '#') header_bytes += line.size();
  }
  EXPECT_EQ(decoded_.back(),
            "sentences=293 fixes=24 bad_checksum=0 skipped_bytes=" + std::to_string(header_bytes));
  EXPECT_EQ(decoded_.size(), 25u);
  EXPECT_EQ(decoded_.front(), "{\"lat_deg\":44.069011000,\"lon_deg\":-121.314246833}");
  EXPECT_EQ(decoded_[1],
            "{\"time\":\"2015-03-18T17:19:26.000Z\",\"lat_deg\":44.069010500,"
            "\"lon_deg\":-121.314246333,\"alt_msl_m\":1147.2000,\"quality\":1,\"sats\":12,"
            "\"hdop\":0.91,\"speed_mps\":0.060}");
}

TEST_F(NeoM8nCaptureTest, SatellitesMatchTheReferenceSkyReports) {
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  parser.Feed(log_, 0, &fixes);
  parser.Flush(&fixes);
  ASSERT_EQ(fixes.size(), 24u);
  // gpsd prints a SKY report with the satellite list once per GSV cycle; the k-th one belongs
  // to our k-th epoch (the last epoch of the file has no GSV).
  std::size_t k = 0;
  for (const std::string& ref : chk_) {
    if (ref.rfind("{\"class\":\"SKY\"", 0) != 0 ||
        ref.find("\"satellites\"") == std::string::npos) {
      continue;
    }
    ASSERT_LT(k, fixes.size());
    const GnssFix& fix = fixes[k++];
    EXPECT_EQ(std::to_string(*fix.sats_in_view), *Field(ref, "nSat"));
    std::vector<std::string> sats;
    for (std::size_t at = ref.find("{\"PRN\""); at != std::string::npos;
         at = ref.find("{\"PRN\"", at + 1)) {
      sats.push_back(ref.substr(at, ref.find('}', at) - at + 1));
    }
    ASSERT_EQ(sats.size(), fix.satellites.size()) << ref;
    for (std::size_t i = 0; i < sats.size(); ++i) {
      const GnssSatellite& s = fix.satellites[i];
      EXPECT_EQ(std::to_string(s.prn), *Field(sats[i], "PRN"));
      EXPECT_EQ(*s.elevation_deg, std::stod(*Field(sats[i], "el")));
      EXPECT_EQ(*s.azimuth_deg, std::stod(*Field(sats[i], "az")));
      const auto ss = Field(sats[i], "ss");
      EXPECT_EQ(s.snr_dbhz.has_value(), ss.has_value()) << sats[i];
      if (ss && s.snr_dbhz) {
        EXPECT_EQ(*s.snr_dbhz, std::stod(*ss));
      }
      EXPECT_EQ(s.used ? "true" : "false", *Field(sats[i], "used")) << sats[i];
    }
  }
  EXPECT_EQ(k, 23u);
}

TEST_F(NeoM8nCaptureTest, TruncatedAndCorruptedCapturesRecover) {
  // Cut the capture at many points and flip bytes: never a crash, the counters account for
  // the damage, and the parser decodes the intact sentences after it.
  NmeaParser clean;
  std::vector<GnssFix> clean_fixes;
  clean.Feed(log_, 0, &clean_fixes);
  clean.Flush(&clean_fixes);
  for (std::size_t cut = 0; cut < log_.size(); cut += 997) {
    NmeaParser parser;
    std::vector<GnssFix> fixes;
    parser.Feed(std::string_view(log_).substr(0, cut), 0, &fixes);
    parser.Flush(&fixes);
    EXPECT_LE(fixes.size(), clean_fixes.size());
    EXPECT_LE(parser.counters().sentences, clean.counters().sentences);
  }
  std::string corrupted = log_;
  int flips = 0;
  for (std::size_t i = 500; i < corrupted.size(); i += 1500) {
    if (corrupted[i] == '\r' || corrupted[i] == '\n') continue;
    corrupted[i] = static_cast<char>(corrupted[i] ^ 0x04);
    ++flips;
  }
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  parser.Feed(corrupted, 0, &fixes);
  parser.Flush(&fixes);
  const NmeaCounters& c = parser.counters();
  // Each flip destroys at most one sentence (a flipped '$' or '*' loses one line).
  EXPECT_GE(c.sentences, clean.counters().sentences - static_cast<std::uint64_t>(flips));
  EXPECT_GT(c.bad_checksum + c.truncated, 0u);
  EXPECT_GE(fixes.size(), clean_fixes.size() - static_cast<std::size_t>(flips));
  EXPECT_DOUBLE_EQ(*fixes.back().alt_msl_m, *clean_fixes.back().alt_msl_m);
}

}  // namespace
}  // namespace autopilot::drivers
