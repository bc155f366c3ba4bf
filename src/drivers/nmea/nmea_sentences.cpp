// Sentence decoders: one checksum-valid sentence body in, typed fields out. Field layouts follow
// "NMEA Revealed" (GPSD) and the u-blox M8 receiver description; see specs/ in the shared notes.

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <string_view>

#include "autopilot/drivers/nmea.hpp"

namespace autopilot::drivers {
namespace {

constexpr double kMpsPerKnot = 1852.0 / 3600.0;
constexpr double kMpsPerKmh = 1000.0 / 3600.0;
constexpr std::size_t kMaxFields = 32;  // GSV with 4 satellites and a signal id has 21

bool IsDigit(char c) { return c >= '0' && c <= '9'; }

bool AllDigits(std::string_view s) {
  for (char c : s) {
    if (!IsDigit(c)) return false;
  }
  return true;
}

// Callers pass at most 3 digits.
int DigitsValue(std::string_view s) {
  int v = 0;
  for (char c : s) v = v * 10 + (c - '0');
  return v;
}

// The comma-separated fields of a body; a field past the end reads as empty, so sentences of
// older NMEA versions (without the trailing mode fields) decode with those fields absent.
// A field that is present but cannot be parsed sets `bad`.
class Fields {
 public:
  // False when the body has more fields than any supported sentence.
  bool Split(std::string_view body) {
    n_ = 0;
    std::size_t start = 0;
    while (true) {
      const std::size_t comma = body.find(',', start);
      if (n_ == kMaxFields) return false;
      if (comma == std::string_view::npos) {
        f_[n_++] = body.substr(start);
        return true;
      }
      f_[n_++] = body.substr(start, comma - start);
      start = comma + 1;
    }
  }

  std::size_t size() const { return n_; }
  std::string_view Get(std::size_t i) const { return i < n_ ? f_[i] : std::string_view(); }
  bool bad() const { return bad_; }
  void MarkBad() { bad_ = true; }

  std::optional<double> Double(std::size_t i) {
    const std::string_view s = Get(i);
    if (s.empty()) return std::nullopt;
    double v = 0.0;
    const auto [end, ec] =
        std::from_chars(s.data(), s.data() + s.size(), v, std::chars_format::fixed);
    if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(v)) {
      bad_ = true;
      return std::nullopt;
    }
    return v;
  }

  // A number in [lo, hi].
  std::optional<double> Double(std::size_t i, double lo, double hi) {
    const std::optional<double> v = Double(i);
    if (v && (*v < lo || *v > hi)) {
      bad_ = true;
      return std::nullopt;
    }
    return v;
  }

  std::optional<int> Int(std::size_t i, int lo, int hi) {
    const std::string_view s = Get(i);
    if (s.empty()) return std::nullopt;
    int v = 0;
    const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || end != s.data() + s.size() || v < lo || v > hi) {
      bad_ = true;
      return std::nullopt;
    }
    return v;
  }

  // A one-letter field out of `allowed`.
  std::optional<char> Letter(std::size_t i, std::string_view allowed) {
    const std::string_view s = Get(i);
    if (s.empty()) return std::nullopt;
    if (s.size() != 1 || allowed.find(s[0]) == std::string_view::npos) {
      bad_ = true;
      return std::nullopt;
    }
    return s[0];
  }

  // hhmmss[.s...]: microseconds since midnight; digits beyond microseconds are ignored.
  std::optional<core::DurationUs> TimeOfDay(std::size_t i) {
    const std::string_view s = Get(i);
    if (s.empty()) return std::nullopt;
    const std::string_view whole = s.substr(0, 6);
    if (whole.size() != 6 || !AllDigits(whole)) {
      bad_ = true;
      return std::nullopt;
    }
    core::DurationUs fraction_us = 0;
    if (s.size() > 6) {
      const std::string_view frac = s.substr(7);
      if (s[6] != '.' || !AllDigits(frac)) {
        bad_ = true;
        return std::nullopt;
      }
      core::DurationUs scale = 100'000;
      for (std::size_t k = 0; k < frac.size() && scale > 0; ++k) {
        fraction_us += (frac[k] - '0') * scale;
        scale /= 10;
      }
    }
    const int hh = DigitsValue(whole.substr(0, 2));
    const int mm = DigitsValue(whole.substr(2, 2));
    const int ss = DigitsValue(whole.substr(4, 2));
    if (hh > 23 || mm > 59 || ss > 60) {  // 60: a leap second
      bad_ = true;
      return std::nullopt;
    }
    return (static_cast<core::DurationUs>(hh) * 3600 + mm * 60 + ss) * core::kUsPerSecond +
           fraction_us;
  }

  // ddmmyy; two-digit years 80..99 are 19xx, 00..79 are 20xx.
  std::optional<UtcDate> Date(std::size_t i) {
    const std::string_view s = Get(i);
    if (s.empty()) return std::nullopt;
    if (s.size() != 6 || !AllDigits(s)) {
      bad_ = true;
      return std::nullopt;
    }
    UtcDate date;
    date.day = DigitsValue(s.substr(0, 2));
    date.month = DigitsValue(s.substr(2, 2));
    const int yy = DigitsValue(s.substr(4, 2));
    date.year = yy < 80 ? 2000 + yy : 1900 + yy;
    if (!UnixTimeUs(date, 0)) {
      bad_ = true;
      return std::nullopt;
    }
    return date;
  }

  // (d)ddmm.mmmm at i with its hemisphere letter at i + 1: signed degrees. Both empty: absent.
  std::optional<double> Angle(std::size_t i, char positive, char negative, double max_deg) {
    const std::string_view s = Get(i);
    const std::string_view hemi = Get(i + 1);
    if (s.empty() && hemi.empty()) return std::nullopt;
    if (s.empty() || hemi.size() != 1 || (hemi[0] != positive && hemi[0] != negative)) {
      bad_ = true;
      return std::nullopt;
    }
    const std::size_t dot = std::min(s.find('.'), s.size());
    // Minutes are the last two integer digits; the degrees are what stands before them.
    if (dot < 2 || !AllDigits(s.substr(0, dot))) {
      bad_ = true;
      return std::nullopt;
    }
    if (dot - 2 > 3) {
      bad_ = true;
      return std::nullopt;
    }
    const int degrees = DigitsValue(s.substr(0, dot - 2));
    const std::string_view min_text = s.substr(dot - 2);
    double minutes = 0.0;
    const auto [end, ec] = std::from_chars(min_text.data(), min_text.data() + min_text.size(),
                                           minutes, std::chars_format::fixed);
    if (ec != std::errc() || end != min_text.data() + min_text.size() || !(minutes < 60.0)) {
      bad_ = true;
      return std::nullopt;
    }
    const double value = degrees + minutes / 60.0;
    if (value > max_deg) {
      bad_ = true;
      return std::nullopt;
    }
    return hemi[0] == negative ? -value : value;
  }

  std::optional<double> CourseDeg(std::size_t i) {
    std::optional<double> c = Double(i, 0.0, 360.0);
    if (c && *c >= 360.0) c = 0.0;
    return c;
  }

 private:
  std::array<std::string_view, kMaxFields> f_{};
  std::size_t n_ = 0;
  bool bad_ = false;
};

constexpr std::string_view kFaaModes = "ADEFMNPRSV";

GgaSentence DecodeGga(Fields& f) {
  GgaSentence s;
  s.time_of_day_us = f.TimeOfDay(1);
  s.lat_deg = f.Angle(2, 'N', 'S', 90.0);
  s.lon_deg = f.Angle(4, 'E', 'W', 180.0);
  s.quality = f.Int(6, 0, 9);
  s.sats_used = f.Int(7, 0, 99);
  s.hdop = f.Double(8, 0.0, 1000.0);
  s.alt_msl_m = f.Double(9, -10'000.0, 100'000.0);
  s.geoid_separation_m = f.Double(11, -1000.0, 1000.0);
  return s;
}

RmcSentence DecodeRmc(Fields& f) {
  RmcSentence s;
  s.time_of_day_us = f.TimeOfDay(1);
  s.status = f.Letter(2, "AV");
  s.lat_deg = f.Angle(3, 'N', 'S', 90.0);
  s.lon_deg = f.Angle(5, 'E', 'W', 180.0);
  const std::optional<double> speed_kn = f.Double(7, 0.0, 100'000.0);
  if (speed_kn) s.speed_mps = *speed_kn * kMpsPerKnot;
  s.course_deg = f.CourseDeg(8);
  s.date = f.Date(9);
  s.mode = f.Letter(12, kFaaModes);
  return s;
}

VtgSentence DecodeVtg(Fields& f) {
  VtgSentence s;
  std::optional<double> speed_kn, speed_kmh;
  if (f.size() <= 5) {
    // The pre-2.3 form without unit letters: course true, course magnetic, knots, km/h.
    s.course_deg = f.CourseDeg(1);
    speed_kn = f.Double(3, 0.0, 100'000.0);
    speed_kmh = f.Double(4, 0.0, 200'000.0);
  } else {
    s.course_deg = f.CourseDeg(1);
    speed_kn = f.Double(5, 0.0, 100'000.0);
    speed_kmh = f.Double(7, 0.0, 200'000.0);
    s.mode = f.Letter(9, kFaaModes);
  }
  if (speed_kn) {
    s.speed_mps = *speed_kn * kMpsPerKnot;
  } else if (speed_kmh) {
    s.speed_mps = *speed_kmh * kMpsPerKmh;
  }
  return s;
}

GnssSystem SystemFromNmeaId(int id) {
  switch (id) {
    case 1:
      return GnssSystem::kGps;
    case 2:
      return GnssSystem::kGlonass;
    case 3:
      return GnssSystem::kGalileo;
    case 4:
      return GnssSystem::kBeidou;
    default:
      return GnssSystem::kUnknown;
  }
}

GsaSentence DecodeGsa(Fields& f, GnssSystem talker) {
  GsaSentence s;
  f.Letter(1, "AM");
  s.fix_type = f.Int(2, 1, 3);
  for (std::size_t i = 3; i < 15; ++i) {
    const std::optional<int> prn = f.Int(i, 1, 999);
    if (prn) s.prns.push_back(*prn);
  }
  s.pdop = f.Double(15, 0.0, 1000.0);
  s.hdop = f.Double(16, 0.0, 1000.0);
  s.vdop = f.Double(17, 0.0, 1000.0);
  const std::optional<int> system_id = f.Int(18, 0, 15);
  s.system = system_id ? SystemFromNmeaId(*system_id) : talker;
  if (s.system == GnssSystem::kMulti) s.system = GnssSystem::kUnknown;
  return s;
}

GsvSentence DecodeGsv(Fields& f, GnssSystem talker) {
  GsvSentence s;
  s.total_messages = f.Int(1, 1, 99).value_or(0);
  s.message_number = f.Int(2, 1, 99).value_or(0);
  s.sats_in_view = f.Int(3, 0, 999);
  if (s.total_messages == 0 || s.message_number == 0 || s.message_number > s.total_messages) {
    f.MarkBad();
    return s;
  }
  const std::size_t rest = f.size() > 4 ? f.size() - 4 : 0;
  // NMEA 4.1 appends a signal id: one field more than whole groups of four.
  if (rest % 4 != 0 && rest % 4 != 1) {
    f.MarkBad();
    return s;
  }
  for (std::size_t g = 0; g < rest / 4; ++g) {
    const std::size_t i = 4 + 4 * g;
    GnssSatellite sat;
    sat.system = talker;
    const std::optional<int> prn = f.Int(i, 1, 999);
    sat.elevation_deg = f.Int(i + 1, -90, 90);
    sat.azimuth_deg = f.Int(i + 2, 0, 360);
    if (sat.azimuth_deg && *sat.azimuth_deg == 360) sat.azimuth_deg = 0;
    sat.snr_dbhz = f.Int(i + 3, 0, 99);
    if (!prn) continue;  // an empty slot
    sat.prn = *prn;
    s.satellites.push_back(sat);
  }
  return s;
}

GllSentence DecodeGll(Fields& f) {
  GllSentence s;
  s.lat_deg = f.Angle(1, 'N', 'S', 90.0);
  s.lon_deg = f.Angle(3, 'E', 'W', 180.0);
  s.time_of_day_us = f.TimeOfDay(5);
  s.status = f.Letter(6, "AV");
  s.mode = f.Letter(7, kFaaModes);
  return s;
}

}  // namespace

GnssSystem GnssSystemFromTalker(std::string_view talker) {
  if (talker == "GP") return GnssSystem::kGps;
  if (talker == "GL") return GnssSystem::kGlonass;
  if (talker == "GA") return GnssSystem::kGalileo;
  if (talker == "GB" || talker == "BD") return GnssSystem::kBeidou;
  if (talker == "GN") return GnssSystem::kMulti;
  return GnssSystem::kUnknown;
}

std::string_view TalkerOfSystem(GnssSystem system) {
  switch (system) {
    case GnssSystem::kGlonass:
      return "GL";
    case GnssSystem::kGalileo:
      return "GA";
    case GnssSystem::kBeidou:
      return "GB";
    case GnssSystem::kMulti:
      return "GN";
    case GnssSystem::kGps:
    case GnssSystem::kUnknown:
      break;
  }
  return "GP";
}

std::uint8_t NmeaChecksum(std::string_view body) {
  std::uint8_t sum = 0;
  for (char c : body) sum = static_cast<std::uint8_t>(sum ^ static_cast<std::uint8_t>(c));
  return sum;
}

NmeaDecodeResult DecodeNmeaSentence(std::string_view body, NmeaSentence* out) {
  Fields f;
  if (!f.Split(body)) return NmeaDecodeResult::kMalformed;
  const std::string_view address = f.Get(0);
  if (address.size() != 5) return NmeaDecodeResult::kUnsupported;
  const GnssSystem talker = GnssSystemFromTalker(address.substr(0, 2));
  if (talker == GnssSystem::kUnknown) return NmeaDecodeResult::kUnsupported;
  const std::string_view type = address.substr(2);
  out->talker = talker;
  if (type == "GGA") {
    out->data = DecodeGga(f);
  } else if (type == "RMC") {
    out->data = DecodeRmc(f);
  } else if (type == "VTG") {
    out->data = DecodeVtg(f);
  } else if (type == "GSA") {
    out->data = DecodeGsa(f, talker);
  } else if (type == "GSV") {
    out->data = DecodeGsv(f, talker);
  } else if (type == "GLL") {
    out->data = DecodeGll(f);
  } else {
    return NmeaDecodeResult::kUnsupported;
  }
  return f.bad() ? NmeaDecodeResult::kMalformed : NmeaDecodeResult::kOk;
}

std::optional<core::TimeUs> UnixTimeUs(const UtcDate& date, core::DurationUs time_of_day_us) {
  namespace chrono = std::chrono;
  if (date.year < 1 || date.year > 9999 || date.month < 1 || date.month > 12 || date.day < 1 ||
      date.day > 31) {
    return std::nullopt;
  }
  const chrono::year_month_day ymd{chrono::year{date.year},
                                   chrono::month{static_cast<unsigned>(date.month)},
                                   chrono::day{static_cast<unsigned>(date.day)}};
  if (!ymd.ok()) return std::nullopt;
  const std::int64_t days = chrono::sys_days{ymd}.time_since_epoch().count();
  return days * 86'400 * core::kUsPerSecond + time_of_day_us;
}

void SplitUnixTimeUs(core::TimeUs unix_time_us, UtcDate* date, core::DurationUs* time_of_day_us) {
  namespace chrono = std::chrono;
  constexpr core::DurationUs kUsPerDay = 86'400 * core::kUsPerSecond;
  std::int64_t days = unix_time_us / kUsPerDay;
  core::DurationUs tod = unix_time_us % kUsPerDay;
  if (tod < 0) {
    tod += kUsPerDay;
    --days;
  }
  const chrono::year_month_day ymd{chrono::sys_days{chrono::days{days}}};
  date->year = static_cast<int>(ymd.year());
  date->month = static_cast<int>(static_cast<unsigned>(ymd.month()));
  date->day = static_cast<int>(static_cast<unsigned>(ymd.day()));
  *time_of_day_us = tod;
}

}  // namespace autopilot::drivers
