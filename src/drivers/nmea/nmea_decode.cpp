#include "autopilot/drivers/nmea_decode.hpp"

#include <array>
#include <charconv>
#include <istream>
#include <ostream>
#include <vector>

namespace autopilot::drivers {
namespace {

void AppendNumber(const char* key, double value, int decimals, std::string* out) {
  std::array<char, 64> buf{};
  const auto [end, ec] =
      std::to_chars(buf.data(), buf.data() + buf.size(), value, std::chars_format::fixed, decimals);
  if (ec != std::errc()) return;
  out->append(",\"").append(key).append("\":").append(buf.data(), end);
}

void AppendPadded(int value, int width, std::string* out) {
  const std::string digits = std::to_string(value);
  for (int i = static_cast<int>(digits.size()); i < width; ++i) out->push_back('0');
  out->append(digits);
}

}  // namespace

std::string FormatIsoUtc(core::TimeUs unix_time_us) {
  UtcDate date;
  core::DurationUs tod = 0;
  SplitUnixTimeUs(unix_time_us, &date, &tod);
  const auto ms = static_cast<int>(tod / 1000);
  std::string s;
  AppendPadded(date.year, 4, &s);
  s.push_back('-');
  AppendPadded(date.month, 2, &s);
  s.push_back('-');
  AppendPadded(date.day, 2, &s);
  s.push_back('T');
  AppendPadded(ms / 3'600'000, 2, &s);
  s.push_back(':');
  AppendPadded(ms / 60'000 % 60, 2, &s);
  s.push_back(':');
  AppendPadded(ms / 1000 % 60, 2, &s);
  s.push_back('.');
  AppendPadded(ms % 1000, 3, &s);
  s.push_back('Z');
  return s;
}

std::string FixToJson(const GnssFix& fix) {
  std::string s = "{";
  if (fix.unix_time_us) s.append(",\"time\":\"").append(FormatIsoUtc(*fix.unix_time_us)) += '"';
  if (fix.lat_deg) AppendNumber("lat_deg", *fix.lat_deg, 9, &s);
  if (fix.lon_deg) AppendNumber("lon_deg", *fix.lon_deg, 9, &s);
  if (fix.alt_msl_m) AppendNumber("alt_msl_m", *fix.alt_msl_m, 4, &s);
  if (fix.quality) s.append(",\"quality\":").append(std::to_string(*fix.quality));
  if (fix.sats_used) s.append(",\"sats\":").append(std::to_string(*fix.sats_used));
  if (fix.hdop) AppendNumber("hdop", *fix.hdop, 2, &s);
  if (fix.speed_mps) AppendNumber("speed_mps", *fix.speed_mps, 3, &s);
  if (fix.course_deg) AppendNumber("course_deg", *fix.course_deg, 4, &s);
  if (s.size() > 1) s.erase(1, 1);  // the first key's leading comma
  s.push_back('}');
  return s;
}

int DecodeNmea(std::istream& in, std::ostream& out, const NmeaParserOptions& options) {
  if (const core::Status status = options.Validate(); !status.ok()) {
    out << "error: " << status.ToString() << "\n";
    return 1;
  }
  NmeaParser parser(options);
  std::vector<GnssFix> fixes;
  std::array<char, 4096> buf{};
  // Receive times are byte offsets: a capture file has no clock, and the parser needs none.
  core::TimeUs offset = 0;
  auto print = [&] {
    for (const GnssFix& fix : fixes) out << FixToJson(fix) << "\n";
    fixes.clear();
  };
  while (in) {
    in.read(buf.data(), static_cast<std::streamsize>(buf.size()));
    const std::streamsize n = in.gcount();
    if (n <= 0) break;
    parser.Feed(std::string_view(buf.data(), static_cast<std::size_t>(n)), offset, &fixes);
    offset += n;
    print();
  }
  const bool read_failed = in.bad();
  parser.Flush(&fixes);
  print();
  const NmeaCounters& c = parser.counters();
  out << "sentences=" << c.sentences << " fixes=" << c.fixes << " bad_checksum=" << c.bad_checksum
      << " skipped_bytes=" << c.skipped_bytes << "\n";
  if (read_failed) {
    out << "error: reading the input failed\n";
    return 1;
  }
  return 0;
}

}  // namespace autopilot::drivers
