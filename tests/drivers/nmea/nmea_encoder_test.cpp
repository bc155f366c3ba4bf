#include "autopilot/drivers/nmea_encoder.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "autopilot/drivers/nmea.hpp"

namespace autopilot::drivers {
namespace {

std::vector<std::string> SplitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (!line.empty()) lines.push_back(line);
  }
  return lines;
}

std::vector<GnssFix> Parse(const std::string& bytes, NmeaCounters* counters = nullptr) {
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  parser.Feed(bytes, 0, &fixes);
  parser.Flush(&fixes);
  if (counters) *counters = parser.counters();
  return fixes;
}

TEST(NmeaEncoderTest, ColdStartPrintsTheReceiversNoFixForms) {
  std::string out;
  EncodeNmeaEpoch(GnssFix{}, {}, &out);
  EXPECT_EQ(SplitLines(out), (std::vector<std::string>{
                                 "$GNRMC,,V,,,,,,,,,,N*4D",
                                 "$GNVTG,,,,,,,,,N*2E",
                                 "$GNGGA,,,,,,0,00,99.99,,,,,,*56",
                                 "$GNGSA,A,1,,,,,,,,,,,,,99.99,99.99,99.99*2E",
                                 "$GPGSV,1,1,00*79",
                                 "$GNGLL,,,,,,V,N*7A",
                             }));
  // The parser reads them back as "receiver alive, no fix": nothing made up.
  const std::vector<GnssFix> fixes = Parse(out);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_EQ(*fixes[0].quality, 0);
  EXPECT_EQ(*fixes[0].rmc_status, 'V');
  EXPECT_EQ(*fixes[0].mode, 'N');
  EXPECT_FALSE(fixes[0].lat_deg);
  EXPECT_FALSE(fixes[0].time_of_day_us);
  EXPECT_FALSE(fixes[0].speed_mps);
  EXPECT_EQ(*fixes[0].sats_in_view, 0);
}

TEST(NmeaEncoderTest, TimeKnownNoFix) {
  GnssFix fix;
  fix.unix_time_us = *UnixTimeUs({2015, 3, 18}, 61'000'000);
  fix.quality = 0;
  std::string out;
  NmeaEncoderOptions options;
  options.emit_gsa = options.emit_gsv = options.emit_vtg = false;
  EncodeNmeaEpoch(fix, options, &out);
  const std::vector<std::string> lines = SplitLines(out);
  ASSERT_EQ(lines.size(), 3u);
  EXPECT_EQ(lines[0].substr(0, lines[0].find('*')), "$GNRMC,000101.00,V,,,,,,,180315,,,N");
  EXPECT_EQ(lines[1].substr(0, lines[1].find('*')), "$GNGGA,000101.00,,,,,0,00,99.99,,,,,,");
  EXPECT_EQ(lines[2].substr(0, lines[2].find('*')), "$GNGLL,,,,,000101.00,V,N");
}

// Re-encoding what the parser read from the real receiver gives the receiver's bytes back. VTG
// (its km/h come from the receiver's unrounded speed) and GSA (PRNs in the receiver's internal
// order) are compared by value.
TEST(NmeaEncoderTest, ReproducesTheCaptureEpochs) {
  std::ifstream f(std::string(AUTOPILOT_SOURCE_DIR) + "/tests/data/gnss_neo_m8n/neo-m8n.log",
                  std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  const std::vector<std::string> log = SplitLines(ss.str());
  const std::vector<GnssFix> fixes = Parse(ss.str());
  ASSERT_EQ(fixes.size(), 24u);
  int compared = 0;
  // Complete epochs start at each RMC and end at the GLL with the same time (1..22).
  std::size_t at = 0;
  for (std::size_t e = 1; e + 1 < fixes.size(); ++e) {
    while (at < log.size() && log[at].rfind("$GNRMC", 0) != 0) ++at;
    ASSERT_LT(at, log.size());
    std::string encoded;
    EncodeNmeaEpoch(fixes[e], {}, &encoded);
    const std::vector<std::string> lines = SplitLines(encoded);
    ASSERT_LE(at + lines.size(), log.size());
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const std::string& real = log[at + i];
      const std::string type = real.substr(3, 3);
      ASSERT_EQ(lines[i].substr(0, 6), real.substr(0, 6)) << "sentence order, epoch " << e;
      if (type == "VTG" || type == "GSA") continue;
      EXPECT_EQ(lines[i], real);
      ++compared;
    }
    // VTG and GSA by value: the whole re-encoded epoch parses to the same fix.
    const std::vector<GnssFix> back = Parse(encoded);
    ASSERT_EQ(back.size(), 1u);
    EXPECT_EQ(*back[0].pdop, *fixes[e].pdop);
    EXPECT_EQ(*back[0].vdop, *fixes[e].vdop);
    EXPECT_NEAR(*back[0].speed_mps, *fixes[e].speed_mps, 1e-9);
    ASSERT_EQ(back[0].satellites.size(), fixes[e].satellites.size());
    for (std::size_t i = 0; i < back[0].satellites.size(); ++i) {
      EXPECT_EQ(back[0].satellites[i].used, fixes[e].satellites[i].used);
    }
    at += lines.size();
  }
  EXPECT_EQ(compared, 22 * 10);  // RMC, GGA, 4 GPGSV, 3 GLGSV, GLL per epoch
}

TEST(NmeaEncoderTest, RoundTripGivesBackTheValuesToThePrintedPrecision) {
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  NmeaCounters counters;
  for (int trial = 0; trial < 300; ++trial) {
    GnssFix fix;
    fix.unix_time_us = 1'700'000'000LL * core::kUsPerSecond +
                       static_cast<core::TimeUs>(u(rng) * 4e14) / 10'000 * 10'000;
    fix.lat_deg = -90.0 + 180.0 * u(rng);
    fix.lon_deg = -180.0 + 360.0 * u(rng);
    fix.alt_msl_m = -100.0 + 5000.0 * u(rng);
    fix.geoid_separation_m = -50.0 + 100.0 * u(rng);
    fix.quality = trial % 3 == 0 ? 2 : 1;
    fix.sats_used = static_cast<int>(4 + rng() % 20);
    fix.hdop = 0.5 + 5.0 * u(rng);
    fix.pdop = *fix.hdop * 1.7;
    fix.vdop = *fix.hdop * 1.4;
    fix.speed_mps = 20.0 * u(rng);
    if (trial % 4 != 0) fix.course_deg = 359.99 * u(rng);
    const GnssSystem systems[] = {GnssSystem::kGps, GnssSystem::kGlonass, GnssSystem::kGalileo,
                                  GnssSystem::kBeidou};
    for (int k = 0; k < static_cast<int>(rng() % 30); ++k) {
      GnssSatellite s;
      s.system = systems[rng() % 4];
      s.prn = 1 + k;
      s.elevation_deg = static_cast<int>(rng() % 91);
      s.azimuth_deg = static_cast<int>(rng() % 360);
      if (rng() % 5 != 0) s.snr_dbhz = static_cast<int>(rng() % 55);
      fix.satellites.push_back(s);
    }
    // Sort by system as the receiver lists them; mark at most 12 used per system.
    std::stable_sort(fix.satellites.begin(), fix.satellites.end(),
                     [](const GnssSatellite& a, const GnssSatellite& b) {
                       return static_cast<int>(a.system) < static_cast<int>(b.system);
                     });
    int used_per_system[8] = {};
    for (GnssSatellite& s : fix.satellites) {
      s.used = rng() % 2 == 0 && used_per_system[static_cast<int>(s.system)]++ < 12;
    }
    std::string bytes;
    EncodeNmeaEpoch(fix, {}, &bytes);
    const std::vector<GnssFix> back = Parse(bytes, &counters);
    ASSERT_EQ(back.size(), 1u) << bytes;
    EXPECT_EQ(counters.sentences, SplitLines(bytes).size());
    EXPECT_EQ(counters.malformed + counters.bad_checksum + counters.skipped_bytes, 0u);
    const GnssFix& b = back[0];
    for (const std::string& line : SplitLines(bytes)) EXPECT_LE(line.size() + 2, 82u) << line;
    // Printed precisions: 1e-5 arc-minutes, 0.1 m, 1e-3 knots, 0.01 deg, 0.01 DOP, 10 ms.
    EXPECT_NEAR(*b.lat_deg, *fix.lat_deg, 0.5e-5 / 60.0 + 1e-12);
    EXPECT_NEAR(*b.lon_deg, *fix.lon_deg, 0.5e-5 / 60.0 + 1e-12);
    EXPECT_NEAR(*b.alt_msl_m, *fix.alt_msl_m, 0.05 + 1e-9);
    EXPECT_NEAR(*b.geoid_separation_m, *fix.geoid_separation_m, 0.05 + 1e-9);
    EXPECT_NEAR(*b.speed_mps, *fix.speed_mps, 0.5e-3 * 1852.0 / 3600.0 + 1e-12);
    EXPECT_EQ(b.course_deg.has_value(), fix.course_deg.has_value());
    if (fix.course_deg) {
      EXPECT_NEAR(*b.course_deg, *fix.course_deg, 0.005 + 1e-9);
    }
    EXPECT_NEAR(*b.hdop, *fix.hdop, 0.005 + 1e-9);
    EXPECT_NEAR(*b.pdop, *fix.pdop, 0.005 + 1e-9);
    EXPECT_NEAR(*b.vdop, *fix.vdop, 0.005 + 1e-9);
    EXPECT_EQ(*b.unix_time_us, *fix.unix_time_us);
    EXPECT_EQ(*b.quality, *fix.quality);
    EXPECT_EQ(*b.sats_used, *fix.sats_used);
    EXPECT_EQ(*b.rmc_status, 'A');
    EXPECT_EQ(*b.mode, *fix.quality == 2 ? 'D' : 'A');
    EXPECT_EQ(*b.fix_type, 3);
    EXPECT_EQ(b.sats_in_view.value_or(0), static_cast<int>(fix.satellites.size()));
    ASSERT_EQ(b.satellites.size(), fix.satellites.size());
    for (std::size_t i = 0; i < fix.satellites.size(); ++i) {
      const GnssSatellite& x = fix.satellites[i];
      const GnssSatellite& y = b.satellites[i];
      EXPECT_EQ(y.system, x.system);
      EXPECT_EQ(y.prn, x.prn);
      EXPECT_EQ(y.elevation_deg, x.elevation_deg);
      EXPECT_EQ(y.azimuth_deg, x.azimuth_deg);
      EXPECT_EQ(y.snr_dbhz, x.snr_dbhz);
      EXPECT_EQ(y.used, x.used);
    }
  }
}

TEST(NmeaEncoderTest, MinutesRoundingCarriesIntoDegrees) {
  GnssFix fix;
  fix.quality = 1;
  fix.lat_deg = 44.9999999999;
  fix.lon_deg = -0.5;
  NmeaEncoderOptions options;
  options.emit_gsa = options.emit_gsv = options.emit_vtg = options.emit_gll = false;
  std::string out;
  EncodeNmeaEpoch(fix, options, &out);
  EXPECT_NE(out.find(",4500.00000,N,00030.00000,W,"), std::string::npos) << out;
}

TEST(NmeaEncoderTest, OptionsValidate) {
  EXPECT_TRUE(NmeaEncoderOptions{}.Validate().ok());
  NmeaEncoderOptions o;
  o.fix_talker = "XX";
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::drivers
