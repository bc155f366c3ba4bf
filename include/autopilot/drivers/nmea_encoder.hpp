#pragma once
// NMEA encoder for the simulator: turns one GnssFix into the sentence set a u-blox NEO-M8N sends
// per epoch (RMC VTG GGA GSA.. GSV.. GLL, CR LF, checksummed), with the receiver's field widths
// and decimals (ddmm.mmmmm, knots to 3 decimals, HDOP to 2, altitude to 0.1 m).
// Units: as GnssFix (degrees, metres MSL, m/s, UTC unix microseconds).
// Thread-safety: pure functions.
// Edges: an absent field prints empty; a fix with quality 0 (or none) prints the receiver's
// no-fix forms (status V, mode N, quality 0, "00" satellites, DOPs 99.99, letter-less VTG);
// times round to 10 ms as the receiver prints them.

#include <string>
#include <string_view>

#include "autopilot/core/status.hpp"
#include "autopilot/drivers/nmea.hpp"

namespace autopilot::drivers {

struct NmeaEncoderOptions {
  // Talker of RMC, VTG, GGA, GSA and GLL: "GN" for a multi-constellation receiver (the NEO-M8N's
  // default, GPS + GLONASS), "GP" for GPS only. GSV always uses each satellite's own system.
  std::string fix_talker = "GN";
  bool emit_vtg = true;
  bool emit_gsa = true;
  bool emit_gsv = true;
  bool emit_gll = true;
  core::Status Validate() const;
};

// "$" body "*hh\r\n".
std::string NmeaFrame(std::string_view body);

// Appends the epoch's sentences to `out`. Fields the fix leaves out are derived where the
// receiver would derive them: RMC status A and mode A when quality >= 1 and a position is
// present; GSA fix type 3 with altitude, 2 without; satellites' `used` flags give the GSA lists
// (at most 12 per constellation).
void EncodeNmeaEpoch(const GnssFix& fix, const NmeaEncoderOptions& options, std::string* out);

}  // namespace autopilot::drivers
