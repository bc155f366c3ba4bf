// Field formats as the NEO-M8N prints them (checked against the capture in
// tests/data/gnss_neo_m8n): hhmmss.ss, ddmm.mmmmm / dddmm.mmmmm, speed %.3f, course %.2f,
// ddmmyy, satellites %02d, DOP %.2f, altitude and separation %.1f, GSV %02d,%02d,%03d,%02d.

#include "autopilot/drivers/nmea_encoder.hpp"

#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdlib>

namespace autopilot::drivers {
namespace {

constexpr double kKnotsPerMps = 3600.0 / 1852.0;
constexpr double kKmhPerMps = 3.6;
constexpr double kNoDop = 99.99;  // what the receiver prints for an unknown DOP
constexpr GnssSystem kSystemOrder[] = {GnssSystem::kGps, GnssSystem::kGlonass, GnssSystem::kGalileo,
                                       GnssSystem::kBeidou};

void AppendFixed(double value, int decimals, std::string* out) {
  std::array<char, 64> buf{};
  const auto [end, ec] =
      std::to_chars(buf.data(), buf.data() + buf.size(), value, std::chars_format::fixed, decimals);
  if (ec == std::errc()) out->append(buf.data(), end);
}

void AppendInt(long long value, int width, std::string* out) {
  std::array<char, 32> buf{};
  const auto [end, ec] = std::to_chars(buf.data(), buf.data() + buf.size(), std::llabs(value));
  if (ec != std::errc()) return;
  if (value < 0) out->push_back('-');
  const auto digits = static_cast<int>(end - buf.data());
  for (int i = digits; i < width; ++i) out->push_back('0');
  out->append(buf.data(), end);
}

// ddmm.mmmmm,N (or dddmm.mmmmm,E); rounding carries into the degrees.
void AppendAngle(const std::optional<double>& value_deg, int degree_digits, char positive,
                 char negative, std::string* out) {
  if (!value_deg) {
    out->append(",");
    return;
  }
  constexpr long long kUnitsPerMinute = 100'000;
  const long long units = std::llround(std::fabs(*value_deg) * 60.0 * kUnitsPerMinute);
  const long long degrees = units / (60 * kUnitsPerMinute);
  const long long rem = units % (60 * kUnitsPerMinute);
  AppendInt(degrees, degree_digits, out);
  AppendInt(rem / kUnitsPerMinute, 2, out);
  out->push_back('.');
  AppendInt(rem % kUnitsPerMinute, 5, out);
  out->push_back(',');
  out->push_back(*value_deg < 0.0 ? negative : positive);
}

struct PrintedTime {
  std::optional<core::DurationUs> time_of_day_us;  // rounded to 10 ms
  std::optional<UtcDate> date;
};

PrintedTime TimeToPrint(const GnssFix& fix) {
  constexpr core::DurationUs kStepUs = 10'000;
  PrintedTime t;
  if (fix.unix_time_us) {
    const core::TimeUs rounded =
        (*fix.unix_time_us >= 0 ? (*fix.unix_time_us + kStepUs / 2) / kStepUs
                                : -((-*fix.unix_time_us + kStepUs / 2) / kStepUs)) *
        kStepUs;
    UtcDate date;
    core::DurationUs tod = 0;
    SplitUnixTimeUs(rounded, &date, &tod);
    t.date = date;
    t.time_of_day_us = tod;
    return t;
  }
  if (fix.time_of_day_us) {
    constexpr core::DurationUs kUsPerDay = 86'400 * core::kUsPerSecond;
    t.time_of_day_us = ((*fix.time_of_day_us + kStepUs / 2) / kStepUs * kStepUs) % kUsPerDay;
  }
  t.date = fix.date;
  return t;
}

void AppendTime(const PrintedTime& t, std::string* out) {
  if (!t.time_of_day_us) return;
  const core::DurationUs centis = *t.time_of_day_us / 10'000;
  AppendInt(centis / 360'000, 2, out);
  AppendInt(centis / 6'000 % 60, 2, out);
  AppendInt(centis / 100 % 60, 2, out);
  out->push_back('.');
  AppendInt(centis % 100, 2, out);
}

void AppendDate(const PrintedTime& t, std::string* out) {
  if (!t.date) return;
  AppendInt(t.date->day, 2, out);
  AppendInt(t.date->month, 2, out);
  AppendInt(t.date->year % 100, 2, out);
}

void AppendOptFixed(const std::optional<double>& v, int decimals, std::string* out) {
  if (v) AppendFixed(*v, decimals, out);
}

void AppendOptInt(const std::optional<int>& v, int width, std::string* out) {
  if (v) AppendInt(*v, width, out);
}

void AppendSentence(const std::string& body, std::string* out) { out->append(NmeaFrame(body)); }

bool HasFix(const GnssFix& fix) {
  return fix.quality.value_or(0) >= 1 && fix.lat_deg.has_value() && fix.lon_deg.has_value();
}

char ModeOf(const GnssFix& fix) {
  if (fix.mode) return *fix.mode;
  if (!HasFix(fix)) return 'N';
  switch (*fix.quality) {
    case 2:
      return 'D';
    case 6:
      return 'E';
    default:
      return 'A';
  }
}

}  // namespace

core::Status NmeaEncoderOptions::Validate() const {
  if (GnssSystemFromTalker(fix_talker) == GnssSystem::kUnknown) {
    return core::InvalidArgumentError("nmea encoder: fix_talker must be GN, GP, GL, GA or GB");
  }
  return core::Status::Ok();
}

std::string NmeaFrame(std::string_view body) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  const std::uint8_t sum = NmeaChecksum(body);
  std::string s;
  s.reserve(body.size() + 6);
  s.push_back('$');
  s.append(body);
  s.push_back('*');
  s.push_back(kHex[sum >> 4]);
  s.push_back(kHex[sum & 0xF]);
  s.append("\r\n");
  return s;
}

void EncodeNmeaEpoch(const GnssFix& fix, const NmeaEncoderOptions& options, std::string* out) {
  const std::string& talker = options.fix_talker;
  const PrintedTime t = TimeToPrint(fix);
  const bool has_fix = HasFix(fix);
  const char mode = ModeOf(fix);
  const char status = fix.rmc_status.value_or(has_fix ? 'A' : 'V');
  std::optional<double> speed_kn, speed_kmh;
  if (fix.speed_mps) {
    speed_kn = *fix.speed_mps * kKnotsPerMps;
    speed_kmh = *fix.speed_mps * kKmhPerMps;
  }

  std::string b;
  // RMC: time, status, lat, N/S, lon, E/W, knots, course, date, magvar, E/W, mode.
  b = talker + "RMC,";
  AppendTime(t, &b);
  b.push_back(',');
  b.push_back(status);
  b.push_back(',');
  AppendAngle(fix.lat_deg, 2, 'N', 'S', &b);
  b.push_back(',');
  AppendAngle(fix.lon_deg, 3, 'E', 'W', &b);
  b.push_back(',');
  AppendOptFixed(speed_kn, 3, &b);
  b.push_back(',');
  AppendOptFixed(fix.course_deg, 2, &b);
  b.push_back(',');
  AppendDate(t, &b);
  b.append(",,,");
  b.push_back(mode);
  AppendSentence(b, out);

  if (options.emit_vtg) {
    b = talker + "VTG,";
    if (mode == 'N' && !speed_kn && !fix.course_deg) {
      b.append(",,,,,,,,N");  // the receiver drops the unit letters without a fix
    } else {
      AppendOptFixed(fix.course_deg, 2, &b);
      b.append(",T,,M,");
      AppendOptFixed(speed_kn, 3, &b);
      b.append(",N,");
      AppendOptFixed(speed_kmh, 3, &b);
      b.append(",K,");
      b.push_back(mode);
    }
    AppendSentence(b, out);
  }

  // GGA: time, lat, N/S, lon, E/W, quality, sats, hdop, alt, M, sep, M, age, station.
  b = talker + "GGA,";
  AppendTime(t, &b);
  b.push_back(',');
  AppendAngle(fix.lat_deg, 2, 'N', 'S', &b);
  b.push_back(',');
  AppendAngle(fix.lon_deg, 3, 'E', 'W', &b);
  b.push_back(',');
  AppendInt(fix.quality.value_or(0), 1, &b);
  b.push_back(',');
  AppendInt(fix.sats_used.value_or(0), 2, &b);
  b.push_back(',');
  AppendFixed(fix.hdop.value_or(kNoDop), 2, &b);
  b.push_back(',');
  AppendOptFixed(fix.alt_msl_m, 1, &b);
  b.append(fix.alt_msl_m ? ",M," : ",,");
  AppendOptFixed(fix.geoid_separation_m, 1, &b);
  b.append(fix.geoid_separation_m ? ",M,," : ",,,");
  AppendSentence(b, out);

  if (options.emit_gsa) {
    const int fix_type = fix.fix_type.value_or(has_fix ? (fix.alt_msl_m ? 3 : 2) : 1);
    auto gsa = [&](const std::vector<int>& prns) {
      b = talker + "GSA,A,";
      AppendInt(fix_type, 1, &b);
      for (std::size_t i = 0; i < 12; ++i) {
        b.push_back(',');
        if (i < prns.size()) AppendInt(prns[i], 2, &b);
      }
      b.push_back(',');
      AppendFixed(fix.pdop.value_or(kNoDop), 2, &b);
      b.push_back(',');
      AppendFixed(fix.hdop.value_or(kNoDop), 2, &b);
      b.push_back(',');
      AppendFixed(fix.vdop.value_or(kNoDop), 2, &b);
      AppendSentence(b, out);
    };
    int sentences = 0;
    for (GnssSystem system : kSystemOrder) {
      std::vector<int> prns;
      for (const GnssSatellite& sat : fix.satellites) {
        const GnssSystem s = sat.system == GnssSystem::kUnknown ? GnssSystem::kGps : sat.system;
        if (sat.used && s == system && prns.size() < 12) prns.push_back(sat.prn);
      }
      if (prns.empty()) continue;
      gsa(prns);
      ++sentences;
    }
    if (sentences == 0) gsa({});
  }

  if (options.emit_gsv) {
    int sentences = 0;
    for (GnssSystem system : kSystemOrder) {
      std::vector<const GnssSatellite*> sats;
      for (const GnssSatellite& sat : fix.satellites) {
        const GnssSystem s = sat.system == GnssSystem::kUnknown ? GnssSystem::kGps : sat.system;
        if (s == system) sats.push_back(&sat);
      }
      if (sats.empty()) continue;
      const std::size_t messages = (sats.size() + 3) / 4;
      for (std::size_t m = 0; m < messages; ++m) {
        b = std::string(TalkerOfSystem(system)) + "GSV,";
        AppendInt(static_cast<long long>(messages), 1, &b);
        b.push_back(',');
        AppendInt(static_cast<long long>(m + 1), 1, &b);
        b.push_back(',');
        AppendInt(static_cast<long long>(sats.size()), 2, &b);
        for (std::size_t k = 4 * m; k < sats.size() && k < 4 * m + 4; ++k) {
          b.push_back(',');
          AppendInt(sats[k]->prn, 2, &b);
          b.push_back(',');
          AppendOptInt(sats[k]->elevation_deg, 2, &b);
          b.push_back(',');
          AppendOptInt(sats[k]->azimuth_deg, 3, &b);
          b.push_back(',');
          AppendOptInt(sats[k]->snr_dbhz, 2, &b);
        }
        AppendSentence(b, out);
        ++sentences;
      }
    }
    if (sentences == 0) AppendSentence("GPGSV,1,1,00", out);
  }

  if (options.emit_gll) {
    // GLL: lat, N/S, lon, E/W, time, status, mode.
    b = talker + "GLL,";
    AppendAngle(fix.lat_deg, 2, 'N', 'S', &b);
    b.push_back(',');
    AppendAngle(fix.lon_deg, 3, 'E', 'W', &b);
    b.push_back(',');
    AppendTime(t, &b);
    b.push_back(',');
    b.push_back(status);
    b.push_back(',');
    b.push_back(mode);
    AppendSentence(b, out);
  }
}

}  // namespace autopilot::drivers
