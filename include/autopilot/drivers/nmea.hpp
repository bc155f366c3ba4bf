#pragma once
// NMEA 0183 parser core for GNSS receivers (u-blox NEO-M8N and alike): frames a byte stream into
// checksum-valid sentences, decodes GGA/RMC/VTG/GSA/GSV/GLL from talkers GP/GN/GL/GA/GB/BD, and
// assembles the sentences of one fix epoch into a GnssFix.
// Units: degrees (WGS84 lat/lon, course true), metres (altitude above MSL), m/s (speed over
// ground), unix microseconds (UTC); receive times are process-clock microseconds given by the
// caller. No I/O, no clock: time is an input.
// Thread-safety: none; one parser per byte stream, used from one thread.
// Edges: bad bytes are counted and skipped, never fatal; an empty field leaves the value absent
// (std::nullopt), never zero; a receiver without a fix yields a GnssFix with quality 0 and no
// position; memory is bounded by Options (line length, satellites per epoch).

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <variant>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::drivers {

// The constellation a satellite or a sentence's talker belongs to. kMulti is the "GN" talker
// (a fix from several constellations).
enum class GnssSystem : std::uint8_t { kUnknown, kGps, kGlonass, kGalileo, kBeidou, kMulti };

// "GP", "GL", "GA", "GB" (and "BD"), "GN"; kUnknown for anything else.
GnssSystem GnssSystemFromTalker(std::string_view talker);
// The two-letter talker of a system ("GP", "GL", "GA", "GB", "GN"); "GP" for kUnknown.
std::string_view TalkerOfSystem(GnssSystem system);

struct GnssSatellite {
  GnssSystem system = GnssSystem::kUnknown;  // from the GSV talker
  int prn = 0;                               // as printed (NMEA 4.0 numbering: GLONASS 65-96)
  std::optional<int> elevation_deg;          // 0..90
  std::optional<int> azimuth_deg;            // 0..359, true
  std::optional<int> snr_dbhz;               // C/N0, dB-Hz; absent when not tracked
  bool used = false;                         // listed in a GSA of the same epoch
};

// The calendar date of a fix (UTC).
struct UtcDate {
  int year = 1970;  // four digits; two-digit NMEA years map to 1980..2079
  int month = 1;    // 1..12
  int day = 1;      // 1..31
};

// One fix epoch as the receiver reported it. Every optional is absent when no sentence of the
// epoch carried it (an empty field counts as not carried).
struct GnssFix {
  core::TimeUs receive_time_us = 0;  // receive time of the epoch's last byte, process clock
  std::optional<core::DurationUs> time_of_day_us;  // UTC microseconds since midnight
  std::optional<UtcDate> date;                     // from RMC (or carried from an earlier RMC)
  std::optional<core::TimeUs> unix_time_us;        // UTC unix microseconds; needs date and time
  std::optional<double> lat_deg;                   // WGS84, north positive
  std::optional<double> lon_deg;                   // WGS84, east positive
  std::optional<double> alt_msl_m;                 // GGA altitude above mean sea level
  std::optional<double> geoid_separation_m;        // GGA: height above ellipsoid - above MSL
  std::optional<int> quality;                      // GGA: 0 none, 1 GPS, 2 DGPS, 4 RTK, 6 DR...
  std::optional<int> sats_used;                    // GGA satellites used
  std::optional<double> hdop;                      // GGA (else GSA)
  std::optional<double> pdop;                      // GSA
  std::optional<double> vdop;                      // GSA
  std::optional<int> fix_type;                     // GSA: 1 none, 2 2D, 3 3D
  std::optional<double> speed_mps;                 // RMC (else VTG) speed over ground
  std::optional<double> course_deg;                // RMC (else VTG) course over ground, true
  std::optional<char> rmc_status;                  // 'A' valid, 'V' void
  std::optional<char> mode;                        // FAA mode: A, D, E, M, S, N (RMC/VTG/GLL)
  std::optional<int> sats_in_view;                 // sum of the GSV totals of all talkers
  std::vector<GnssSatellite> satellites;           // from GSV, bounded by Options
};

struct GgaSentence {
  std::optional<core::DurationUs> time_of_day_us;
  std::optional<double> lat_deg, lon_deg, alt_msl_m, geoid_separation_m, hdop;
  std::optional<int> quality, sats_used;
};
struct RmcSentence {
  std::optional<core::DurationUs> time_of_day_us;
  std::optional<char> status, mode;
  std::optional<double> lat_deg, lon_deg, speed_mps, course_deg;
  std::optional<UtcDate> date;
};
struct VtgSentence {
  std::optional<double> course_deg, speed_mps;
  std::optional<char> mode;
};
struct GsaSentence {
  std::optional<int> fix_type;
  std::vector<int> prns;  // at most 12
  std::optional<double> pdop, hdop, vdop;
  GnssSystem system = GnssSystem::kUnknown;  // NMEA 4.1 system id, else the talker's
};
struct GsvSentence {
  int total_messages = 0;
  int message_number = 0;
  std::optional<int> sats_in_view;
  std::vector<GnssSatellite> satellites;  // at most 4
};
struct GllSentence {
  std::optional<core::DurationUs> time_of_day_us;
  std::optional<double> lat_deg, lon_deg;
  std::optional<char> status, mode;
};

struct NmeaSentence {
  GnssSystem talker = GnssSystem::kUnknown;
  std::variant<GgaSentence, RmcSentence, VtgSentence, GsaSentence, GsvSentence, GllSentence> data;
};

enum class NmeaDecodeResult : std::uint8_t { kOk, kUnsupported, kMalformed };

// Decodes the body of one checksum-valid sentence: the text between '$' and '*', e.g.
// "GNGGA,171926.00,4404.14063,N,...". kUnsupported: unknown talker or sentence type; kMalformed:
// a field that cannot be what the sentence says (bad number, latitude > 90, hour 25...).
NmeaDecodeResult DecodeNmeaSentence(std::string_view body, NmeaSentence* out);

// 8-bit XOR of the characters of `body` (between '$' and '*').
std::uint8_t NmeaChecksum(std::string_view body);

struct NmeaParserOptions {
  // A line longer than this (from '$' to the checksum's last digit) is dropped as garbage.
  // NMEA says 82 with CR LF; u-blox NMEA 4.1 lines run a little longer. Bytes, in [16, 4096].
  int max_sentence_bytes = 128;
  // Lines without "*hh" are rejected (counted as truncated, their bytes as skipped) when true;
  // when false they end at CR or LF and are accepted unchecked.
  bool require_checksum = true;
  // Most satellites kept per epoch; further GSV entries are counted and dropped. In [0, 256].
  int max_satellites = 64;
  // The sentence a receiver sends last in each epoch, which closes the epoch at once. u-blox's
  // default order is RMC VTG GGA GSA.. GSV.. GLL, so GLL. Empty: epochs close only when the next
  // epoch starts, on Poll() after the quiet gap, or on Flush(). One of "", "GLL", "GGA", "RMC".
  std::string epoch_end_sentence = "GLL";
  // Poll() closes an open epoch when no sentence arrived for this long. Microseconds, > 0.
  core::DurationUs epoch_quiet_gap_us = 100'000;
  // Epochs without an RMC take the date of the last RMC seen (rolled over at midnight).
  bool carry_date = true;
  core::Status Validate() const;
};

// All counters only grow. A framed sentence runs from '$' to the checksum's last digit (or to the
// end of line when require_checksum is false); skipped_bytes counts every other byte (garbage
// between sentences, cut and overlong lines), CR and LF excepted. A framed sentence with a wrong
// checksum counts once in bad_checksum and not in skipped_bytes.
struct NmeaCounters {
  std::uint64_t bytes = 0;          // every byte fed
  std::uint64_t sentences = 0;      // checksum-valid sentences
  std::uint64_t bad_checksum = 0;   // framed sentences whose checksum is wrong
  std::uint64_t skipped_bytes = 0;  // see above
  std::uint64_t overlong = 0;       // lines dropped for exceeding max_sentence_bytes
  std::uint64_t truncated = 0;      // lines cut before their checksum (new '$', line end, binary)
  std::uint64_t unsupported = 0;    // valid sentences of an unknown talker or type (e.g. TXT)
  std::uint64_t malformed = 0;      // valid sentences with an impossible field
  std::uint64_t dropped_satellites = 0;  // GSV entries beyond max_satellites
  std::uint64_t fixes = 0;               // epochs emitted
};

// Bytes in, fix epochs out. Feed() accepts any split of the stream (one byte at a time works).
// A fix epoch is emitted when the epoch-end sentence arrives, when a time-bearing sentence with
// another UTC time (or a second GGA/RMC/GLL/VTG) starts the next epoch, on Poll() after the quiet
// gap, or on Flush(). Only epochs holding at least one GGA, RMC or GLL are emitted. Options
// should pass Validate(); out-of-range sizes are clamped to their ranges.
class NmeaParser {
 public:
  explicit NmeaParser(NmeaParserOptions options = {});

  // Feeds bytes that arrived at `receive_time_us`; appends completed epochs to `fixes`.
  void Feed(std::string_view bytes, core::TimeUs receive_time_us, std::vector<GnssFix>* fixes);
  // Closes the open epoch if nothing arrived since `now_us - epoch_quiet_gap_us`.
  void Poll(core::TimeUs now_us, std::vector<GnssFix>* fixes);
  // End of stream: closes the open epoch. A partial line is dropped (counted as skipped).
  void Flush(std::vector<GnssFix>* fixes);

  const NmeaCounters& counters() const { return counters_; }
  const NmeaParserOptions& options() const { return options_; }

 private:
  enum class FrameState : std::uint8_t { kHunt, kBody, kChecksum1, kChecksum2 };

  void OnByte(char c, core::TimeUs receive_time_us, std::vector<GnssFix>* fixes);
  void DropLine();
  void OnSentence(std::string_view body, core::TimeUs receive_time_us, std::vector<GnssFix>* fixes);
  void Merge(const NmeaSentence& sentence);
  void CloseEpoch(std::vector<GnssFix>* fixes);

  NmeaParserOptions options_;
  NmeaCounters counters_;

  FrameState state_ = FrameState::kHunt;
  std::string line_;  // body between '$' and '*', capacity max_sentence_bytes
  int checksum_hi_ = 0;

  // The open epoch.
  bool epoch_open_ = false;
  bool epoch_has_fix_sentence_ = false;
  unsigned epoch_seen_mask_ = 0;  // bit per sentence type
  GnssFix epoch_;
  std::vector<std::pair<GnssSystem, int>> epoch_used_prns_;  // from GSA, bounded
  std::vector<GnssSystem> epoch_gsv_talkers_;                // talkers whose GSV total counted
  core::TimeUs last_sentence_time_us_ = 0;

  std::optional<UtcDate> last_date_;
  std::optional<core::DurationUs> last_date_time_of_day_us_;
};

// UTC unix microseconds of a date and a time of day; nullopt for an impossible date.
std::optional<core::TimeUs> UnixTimeUs(const UtcDate& date, core::DurationUs time_of_day_us);
// The date and time of day of UTC unix microseconds (inverse of UnixTimeUs).
void SplitUnixTimeUs(core::TimeUs unix_time_us, UtcDate* date, core::DurationUs* time_of_day_us);

}  // namespace autopilot::drivers
