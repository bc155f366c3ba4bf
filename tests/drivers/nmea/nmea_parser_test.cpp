#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/nmea_encoder.hpp"

namespace autopilot::drivers {
namespace {

// One u-blox epoch from the NEO-M8N capture (tests/data/gnss_neo_m8n), shortened to one GSV
// per constellation.
constexpr const char* kEpoch =
    "$GNRMC,171926.00,A,4404.14063,N,12118.85478,W,0.117,,180315,,,A*76\r\n"
    "$GNVTG,,T,,M,0.117,N,0.216,K,A*3F\r\n"
    "$GNGGA,171926.00,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,*44\r\n"
    "$GNGSA,A,3,01,11,31,14,22,32,04,25,03,,,,1.56,0.91,1.27*15\r\n"
    "$GNGSA,A,3,67,83,76,82,68,,,,,,,,1.56,0.91,1.27*1D\r\n"
    "$GPGSV,4,4,13,32,76,331,31*48\r\n"
    "$GLGSV,3,3,10,83,27,309,29,84,01,353,*63\r\n"
    "$GNGLL,4404.14063,N,12118.85478,W,171926.00,A,A*66\r\n";

std::vector<GnssFix> ParseAll(const std::string& bytes, NmeaParser* parser) {
  std::vector<GnssFix> fixes;
  parser->Feed(bytes, 0, &fixes);
  parser->Flush(&fixes);
  return fixes;
}

std::string Frame(const std::string& body) { return NmeaFrame(body); }

TEST(NmeaChecksumTest, MatchesTheCapture) {
  EXPECT_EQ(NmeaChecksum("GNRMC,171926.00,A,4404.14063,N,12118.85478,W,0.117,,180315,,,A"), 0x76);
  EXPECT_EQ(NmeaChecksum(""), 0);
}

TEST(NmeaSentenceTest, DecodesGgaOfTheCapture) {
  NmeaSentence s;
  ASSERT_EQ(DecodeNmeaSentence(
                "GNGGA,171926.00,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,", &s),
            NmeaDecodeResult::kOk);
  EXPECT_EQ(s.talker, GnssSystem::kMulti);
  const auto& gga = std::get<GgaSentence>(s.data);
  EXPECT_EQ(*gga.time_of_day_us, ((17 * 60 + 19) * 60 + 26) * core::kUsPerSecond);
  // The spec's worked example: 44 + 4.14063/60, -(121 + 18.85478/60).
  EXPECT_NEAR(*gga.lat_deg, 44.0690105, 1e-9);
  EXPECT_NEAR(*gga.lon_deg, -121.3142463333, 1e-9);
  EXPECT_EQ(*gga.quality, 1);
  EXPECT_EQ(*gga.sats_used, 12);
  EXPECT_DOUBLE_EQ(*gga.hdop, 0.91);
  EXPECT_DOUBLE_EQ(*gga.alt_msl_m, 1147.2);
  EXPECT_DOUBLE_EQ(*gga.geoid_separation_m, -21.3);
}

TEST(NmeaSentenceTest, EmptyFieldsAreAbsentNotZero) {
  NmeaSentence s;
  ASSERT_EQ(DecodeNmeaSentence("GPGGA,,,,,,0,00,99.99,,,,,,", &s), NmeaDecodeResult::kOk);
  const auto& gga = std::get<GgaSentence>(s.data);
  EXPECT_FALSE(gga.time_of_day_us);
  EXPECT_FALSE(gga.lat_deg);
  EXPECT_FALSE(gga.lon_deg);
  EXPECT_FALSE(gga.alt_msl_m);
  EXPECT_EQ(*gga.quality, 0);
  ASSERT_EQ(DecodeNmeaSentence("GNRMC,,V,,,,,,,,,,N", &s), NmeaDecodeResult::kOk);
  const auto& rmc = std::get<RmcSentence>(s.data);
  EXPECT_EQ(*rmc.status, 'V');
  EXPECT_EQ(*rmc.mode, 'N');
  EXPECT_FALSE(rmc.speed_mps);
  EXPECT_FALSE(rmc.course_deg);
  EXPECT_FALSE(rmc.date);
  ASSERT_EQ(DecodeNmeaSentence("GNVTG,,T,,M,0.117,N,0.216,K,A", &s), NmeaDecodeResult::kOk);
  const auto& vtg = std::get<VtgSentence>(s.data);
  EXPECT_FALSE(vtg.course_deg);  // u-blox leaves course empty when stationary
  EXPECT_NEAR(*vtg.speed_mps, 0.117 * 1852.0 / 3600.0, 1e-12);
}

TEST(NmeaSentenceTest, TalkersAndTypes) {
  NmeaSentence s;
  EXPECT_EQ(DecodeNmeaSentence("GPGSV,1,1,00", &s), NmeaDecodeResult::kOk);
  EXPECT_EQ(s.talker, GnssSystem::kGps);
  EXPECT_EQ(DecodeNmeaSentence("GLGSV,1,1,00", &s), NmeaDecodeResult::kOk);
  EXPECT_EQ(s.talker, GnssSystem::kGlonass);
  EXPECT_EQ(DecodeNmeaSentence("GAGSV,1,1,00", &s), NmeaDecodeResult::kOk);
  EXPECT_EQ(s.talker, GnssSystem::kGalileo);
  EXPECT_EQ(DecodeNmeaSentence("GBGSV,1,1,00", &s), NmeaDecodeResult::kOk);
  EXPECT_EQ(s.talker, GnssSystem::kBeidou);
  EXPECT_EQ(DecodeNmeaSentence("GPTXT,01,01,02,u-blox ag - www.u-blox.com", &s),
            NmeaDecodeResult::kUnsupported);
  EXPECT_EQ(DecodeNmeaSentence("XXGGA,,,,,,0,00,99.99,,,,,,", &s), NmeaDecodeResult::kUnsupported);
  EXPECT_EQ(DecodeNmeaSentence("PUBX,00", &s), NmeaDecodeResult::kUnsupported);
}

TEST(NmeaSentenceTest, ImpossibleFieldsAreMalformed) {
  NmeaSentence s;
  for (const char* body : {
           "GNGGA,171926.00,9404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,",  // lat 94
           "GNGGA,171926.00,4464.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,",  // 64 min
           "GNGGA,171926.00,4404.14063,X,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,",  // hemi
           "GNGGA,171926.00,4404.14063,,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,",   // no hemi
           "GNGGA,251926.00,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,",  // hour 25
           "GNGGA,171926.00,4404.14063,N,12118.85478,W,1,12,0.9x,1147.2,M,-21.3,M,,",  // hdop
           "GNGGA,171926.00,4404.14063,N,12118.85478,W,1,12,nan,1147.2,M,-21.3,M,,",   // nan
           "GNRMC,171926.00,A,4404.14063,N,12118.85478,W,0.117,,310215,,,A",           // 31 Feb
           "GNRMC,171926.00,A,4404.14063,N,12118.85478,W,-0.117,,180315,,,A",          // speed<0
           "GNRMC,171926.00,Q,4404.14063,N,12118.85478,W,0.117,,180315,,,A",           // status
           "GPGSV,2,3,08",                                                             // 3 of 2
           "GPGSV,1,1,01,01,53,280",                                                   // cut sat
       }) {
    EXPECT_EQ(DecodeNmeaSentence(body, &s), NmeaDecodeResult::kMalformed) << body;
  }
}

TEST(NmeaSentenceTest, OldVtgAndNmea41Fields) {
  NmeaSentence s;
  ASSERT_EQ(DecodeNmeaSentence("GPVTG,054.7,034.4,005.5,010.2", &s), NmeaDecodeResult::kOk);
  const auto& vtg = std::get<VtgSentence>(s.data);
  EXPECT_DOUBLE_EQ(*vtg.course_deg, 54.7);
  EXPECT_NEAR(*vtg.speed_mps, 5.5 * 1852.0 / 3600.0, 1e-12);
  // NMEA 4.1: GSA system id (2 = GLONASS), GSV signal id after the satellites.
  ASSERT_EQ(DecodeNmeaSentence("GNGSA,A,3,67,83,,,,,,,,,,,1.56,0.91,1.27,2", &s),
            NmeaDecodeResult::kOk);
  EXPECT_EQ(std::get<GsaSentence>(s.data).system, GnssSystem::kGlonass);
  EXPECT_EQ(std::get<GsaSentence>(s.data).prns, (std::vector<int>{67, 83}));
  ASSERT_EQ(DecodeNmeaSentence("GPGSV,1,1,02,01,53,280,36,03,29,301,,1", &s),
            NmeaDecodeResult::kOk);
  const auto& gsv = std::get<GsvSentence>(s.data);
  ASSERT_EQ(gsv.satellites.size(), 2u);
  EXPECT_EQ(gsv.satellites[1].prn, 3);
  EXPECT_EQ(*gsv.satellites[1].elevation_deg, 29);
  EXPECT_EQ(*gsv.satellites[1].azimuth_deg, 301);
  EXPECT_FALSE(gsv.satellites[1].snr_dbhz);
}

TEST(NmeaTimeTest, UnixTimeOfTheCaptureDate) {
  const auto t = UnixTimeUs({2015, 3, 18}, ((17 * 60 + 19) * 60 + 26) * core::kUsPerSecond);
  ASSERT_TRUE(t);
  EXPECT_EQ(*t, 1426699166LL * core::kUsPerSecond);  // date -u -d 2015-03-18T17:19:26 +%s
  UtcDate d;
  core::DurationUs tod = 0;
  SplitUnixTimeUs(*t + 250'000, &d, &tod);
  EXPECT_EQ(d.year, 2015);
  EXPECT_EQ(d.month, 3);
  EXPECT_EQ(d.day, 18);
  EXPECT_EQ(tod, ((17 * 60 + 19) * 60 + 26) * core::kUsPerSecond + 250'000);
  EXPECT_FALSE(UnixTimeUs({2015, 2, 29}, 0));
}

TEST(NmeaParserTest, AssemblesOneEpoch) {
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  parser.Feed(kEpoch, 1234, &fixes);
  ASSERT_EQ(fixes.size(), 1u);  // GLL closes the epoch without waiting for the next one
  const GnssFix& f = fixes[0];
  EXPECT_EQ(f.receive_time_us, 1234);
  EXPECT_EQ(*f.unix_time_us, 1426699166LL * core::kUsPerSecond);
  EXPECT_NEAR(*f.lat_deg, 44.0690105, 1e-9);
  EXPECT_NEAR(*f.lon_deg, -121.3142463333, 1e-9);
  EXPECT_DOUBLE_EQ(*f.alt_msl_m, 1147.2);
  EXPECT_EQ(*f.quality, 1);
  EXPECT_EQ(*f.sats_used, 12);
  EXPECT_DOUBLE_EQ(*f.hdop, 0.91);
  EXPECT_DOUBLE_EQ(*f.pdop, 1.56);
  EXPECT_DOUBLE_EQ(*f.vdop, 1.27);
  EXPECT_EQ(*f.fix_type, 3);
  EXPECT_EQ(*f.rmc_status, 'A');
  EXPECT_EQ(*f.mode, 'A');
  EXPECT_NEAR(*f.speed_mps, 0.0601898, 1e-6);
  EXPECT_FALSE(f.course_deg);
  EXPECT_EQ(*f.sats_in_view, 23);  // 13 GPS + 10 GLONASS totals
  ASSERT_EQ(f.satellites.size(), 3u);
  EXPECT_EQ(f.satellites[0].system, GnssSystem::kGps);
  EXPECT_EQ(f.satellites[0].prn, 32);
  EXPECT_TRUE(f.satellites[0].used);
  EXPECT_EQ(f.satellites[1].system, GnssSystem::kGlonass);
  EXPECT_TRUE(f.satellites[1].used);   // 83 is in the second GSA
  EXPECT_FALSE(f.satellites[2].used);  // 84 is not
  EXPECT_FALSE(f.satellites[2].snr_dbhz);
  EXPECT_EQ(parser.counters().sentences, 8u);
  EXPECT_EQ(parser.counters().fixes, 1u);
  EXPECT_EQ(parser.counters().skipped_bytes, 0u);
}

TEST(NmeaParserTest, AnySplitOfTheStreamGivesTheSameFixes) {
  const std::string stream = std::string(kEpoch) + kEpoch;
  NmeaParser whole;
  const std::vector<GnssFix> expected = ParseAll(stream, &whole);
  ASSERT_EQ(expected.size(), 2u);
  std::mt19937_64 rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    NmeaParser parser;
    std::vector<GnssFix> fixes;
    std::size_t pos = 0;
    while (pos < stream.size()) {
      const std::size_t n = std::min<std::size_t>(rng() % 9, stream.size() - pos);
      parser.Feed(std::string_view(stream).substr(pos, n), 0, &fixes);
      pos += n;
    }
    parser.Flush(&fixes);
    ASSERT_EQ(fixes.size(), expected.size());
    for (std::size_t i = 0; i < fixes.size(); ++i) {
      EXPECT_EQ(*fixes[i].lat_deg, *expected[i].lat_deg);
      EXPECT_EQ(fixes[i].satellites.size(), expected[i].satellites.size());
    }
    EXPECT_EQ(parser.counters().sentences, whole.counters().sentences);
  }
}

TEST(NmeaParserTest, EpochClosesOnNewTimeQuietGapOrFlush) {
  NmeaParserOptions options;
  options.epoch_end_sentence = "";  // a receiver that does not send GLL
  NmeaParser parser(options);
  std::vector<GnssFix> fixes;
  parser.Feed(Frame("GNGGA,171926.00,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,"),
              1'000, &fixes);
  parser.Feed(Frame("GNGSA,A,3,01,11,,,,,,,,,,,1.56,0.91,1.27"), 2'000, &fixes);
  EXPECT_TRUE(fixes.empty());
  parser.Poll(50'000, &fixes);  // 48 ms after the last sentence: still open
  EXPECT_TRUE(fixes.empty());
  parser.Feed(Frame("GNGGA,171927.00,4404.14058,N,12118.85475,W,1,12,0.91,1147.0,M,-21.3,M,,"),
              1'000'000, &fixes);  // another time: the first epoch is done
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_EQ(fixes[0].receive_time_us, 2'000);  // its last sentence's receive time
  EXPECT_DOUBLE_EQ(*fixes[0].pdop, 1.56);
  EXPECT_FALSE(fixes[0].unix_time_us);  // no RMC yet: no date
  parser.Poll(1'100'000, &fixes);       // 100 ms quiet
  ASSERT_EQ(fixes.size(), 2u);
  EXPECT_DOUBLE_EQ(*fixes[1].alt_msl_m, 1147.0);
  EXPECT_FALSE(fixes[1].pdop);  // nothing leaks from the epoch before
  parser.Feed(Frame("GNRMC,,V,,,,,,,,,,N"), 2'000'000, &fixes);
  parser.Feed(Frame("GNRMC,,V,,,,,,,,,,N"), 3'000'000, &fixes);  // a repeat starts an epoch
  ASSERT_EQ(fixes.size(), 3u);
  parser.Flush(&fixes);
  ASSERT_EQ(fixes.size(), 4u);
  EXPECT_FALSE(fixes[3].lat_deg);
  EXPECT_EQ(*fixes[3].rmc_status, 'V');
}

TEST(NmeaParserTest, DateCarriesOverMidnight) {
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  parser.Feed(Frame("GNRMC,235959.00,A,4404.14063,N,12118.85478,W,0.117,,311215,,,A"), 0, &fixes);
  parser.Feed(Frame("GNGGA,235959.50,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,"), 0,
              &fixes);
  parser.Feed(Frame("GNGGA,000000.00,4404.14063,N,12118.85478,W,1,12,0.91,1147.2,M,-21.3,M,,"), 0,
              &fixes);
  parser.Flush(&fixes);
  ASSERT_EQ(fixes.size(), 3u);
  EXPECT_EQ(*fixes[1].unix_time_us, *UnixTimeUs({2015, 12, 31}, 86'399'500'000));
  EXPECT_EQ(*fixes[2].unix_time_us, *UnixTimeUs({2016, 1, 1}, 0));
}

TEST(NmeaParserTest, BadChecksumIsCountedAndTheNextSentenceParses) {
  std::string bad = kEpoch;
  bad[20] = '5';  // a digit of the RMC latitude
  NmeaParser parser;
  const std::vector<GnssFix> fixes = ParseAll(bad, &parser);
  EXPECT_EQ(parser.counters().bad_checksum, 1u);
  EXPECT_EQ(parser.counters().sentences, 7u);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_NEAR(*fixes[0].lat_deg, 44.0690105, 1e-9);  // from GGA
  EXPECT_FALSE(fixes[0].date);                       // RMC was lost
}

TEST(NmeaParserTest, GarbageTruncationAndOverlongLinesAreSkipped) {
  NmeaParser parser;
  std::vector<GnssFix> fixes;
  const std::string garbage = "\x01\xff noise ";
  const std::string cut = "$GNGGA,171926.00,44";  // cut by the next '$'
  const std::string overlong = "$GPTXT," + std::string(200, 'x') + "\r\n";
  const std::string binary = std::string("$GNGSA,A\xb5\x62", 10);  // UBX bytes inside
  parser.Feed(garbage + cut + overlong + binary + kEpoch, 0, &fixes);
  parser.Flush(&fixes);
  EXPECT_EQ(parser.counters().truncated, 2u);
  EXPECT_EQ(parser.counters().overlong, 1u);
  EXPECT_EQ(parser.counters().skipped_bytes,
            garbage.size() + cut.size() + (overlong.size() - 2) + binary.size());
  EXPECT_EQ(parser.counters().sentences, 8u);
  EXPECT_EQ(fixes.size(), 1u);
}

TEST(NmeaParserTest, RandomBytesNeverStopTheParser) {
  std::mt19937_64 rng(42);
  for (int trial = 0; trial < 50; ++trial) {
    std::string noise(2000, '\0');
    for (char& c : noise) {
      // Bias towards NMEA's own characters so that framing paths are exercised.
      const std::uint64_t r = rng() % 16;
      c = r == 0 ? '$' : r == 1 ? '*' : r == 2 ? ',' : r == 3 ? '\n' : static_cast<char>(rng());
    }
    NmeaParser parser;
    std::vector<GnssFix> fixes;
    parser.Feed(noise, 0, &fixes);
    const NmeaCounters before = parser.counters();
    EXPECT_GT(before.skipped_bytes + before.bad_checksum + before.truncated, 0u);
    parser.Feed(std::string("\r\n") + kEpoch, 1, &fixes);
    ASSERT_FALSE(fixes.empty());
    EXPECT_NEAR(*fixes.back().lat_deg, 44.0690105, 1e-9) << "trial " << trial;
    EXPECT_EQ(parser.counters().sentences - before.sentences, 8u);
    EXPECT_EQ(parser.counters().bytes, noise.size() + 2 + std::string(kEpoch).size());
  }
}

TEST(NmeaParserTest, SatellitesAreBounded) {
  NmeaParserOptions options;
  options.max_satellites = 2;
  NmeaParser parser(options);
  const std::vector<GnssFix> fixes = ParseAll(kEpoch, &parser);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_EQ(fixes[0].satellites.size(), 2u);
  EXPECT_EQ(parser.counters().dropped_satellites, 1u);
}

TEST(NmeaParserTest, ChecksumCanBeOptional) {
  NmeaParserOptions options;
  options.require_checksum = false;
  NmeaParser parser(options);
  const std::vector<GnssFix> fixes =
      ParseAll("$GPGGA,171926.00,4404.14063,N,12118.85478,W,1,05,1.5,10.0,M,,M,,\r\n", &parser);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_EQ(*fixes[0].sats_used, 5);
  NmeaParser strict;
  EXPECT_TRUE(
      ParseAll("$GPGGA,171926.00,4404.14063,N,12118.85478,W,1,05,1.5,10.0,M,,M,,\r\n", &strict)
          .empty());
  EXPECT_EQ(strict.counters().truncated, 1u);
}

TEST(NmeaParserTest, OptionsValidate) {
  EXPECT_TRUE(NmeaParserOptions{}.Validate().ok());
  NmeaParserOptions o;
  o.max_sentence_bytes = 8;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.epoch_end_sentence = "GSV";
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.epoch_quiet_gap_us = 0;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::drivers
