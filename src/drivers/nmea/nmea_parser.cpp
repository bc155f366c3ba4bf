// Byte framing and fix-epoch assembly. Framing: '$' body '*' hex hex (CR LF optional: a sentence
// is complete at its checksum's last digit, so a stream without line ends still parses).

#include <algorithm>
#include <string>
#include <type_traits>

#include "autopilot/drivers/nmea.hpp"

namespace autopilot::drivers {
namespace {

constexpr core::DurationUs kUsPerDay = 86'400 * core::kUsPerSecond;
constexpr std::size_t kMaxUsedPrns = 64;

enum SentenceBit : unsigned {
  kBitGga = 1u << 0,
  kBitRmc = 1u << 1,
  kBitVtg = 1u << 2,
  kBitGsa = 1u << 3,
  kBitGsv = 1u << 4,
  kBitGll = 1u << 5,
};
// A second one of these in an epoch means the next epoch has started.
constexpr unsigned kOncePerEpoch = kBitGga | kBitRmc | kBitVtg | kBitGll;
constexpr unsigned kFixSentences = kBitGga | kBitRmc | kBitGll;

int HexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

unsigned BitOf(const NmeaSentence& s) {
  static constexpr unsigned kBits[] = {kBitGga, kBitRmc, kBitVtg, kBitGsa, kBitGsv, kBitGll};
  return kBits[s.data.index()];
}

unsigned BitOfName(std::string_view name) {
  if (name == "GGA") return kBitGga;
  if (name == "RMC") return kBitRmc;
  if (name == "GLL") return kBitGll;
  return 0;
}

std::optional<core::DurationUs> TimeOf(const NmeaSentence& s) {
  if (const auto* gga = std::get_if<GgaSentence>(&s.data)) return gga->time_of_day_us;
  if (const auto* rmc = std::get_if<RmcSentence>(&s.data)) return rmc->time_of_day_us;
  if (const auto* gll = std::get_if<GllSentence>(&s.data)) return gll->time_of_day_us;
  return std::nullopt;
}

template <class T>
void Fill(std::optional<T>& field, const std::optional<T>& value) {
  if (!field && value) field = value;
}

UtcDate NextDay(const UtcDate& date) {
  UtcDate next;
  core::DurationUs tod = 0;
  SplitUnixTimeUs(*UnixTimeUs(date, 0) + kUsPerDay, &next, &tod);
  return next;
}

}  // namespace

core::Status NmeaParserOptions::Validate() const {
  if (max_sentence_bytes < 16 || max_sentence_bytes > 4096) {
    return core::InvalidArgumentError("nmea: max_sentence_bytes must be in [16, 4096]");
  }
  if (max_satellites < 0 || max_satellites > 256) {
    return core::InvalidArgumentError("nmea: max_satellites must be in [0, 256]");
  }
  if (!epoch_end_sentence.empty() && BitOfName(epoch_end_sentence) == 0) {
    return core::InvalidArgumentError(
        "nmea: epoch_end_sentence must be one of \"\", GLL, GGA, RMC");
  }
  if (epoch_quiet_gap_us <= 0) {
    return core::InvalidArgumentError("nmea: epoch_quiet_gap_us must be > 0");
  }
  return core::Status::Ok();
}

NmeaParser::NmeaParser(NmeaParserOptions options) : options_(std::move(options)) {
  // Out-of-range options are clamped rather than trusted: memory stays bounded either way.
  options_.max_sentence_bytes = std::clamp(options_.max_sentence_bytes, 16, 4096);
  options_.max_satellites = std::clamp(options_.max_satellites, 0, 256);
  line_.reserve(static_cast<std::size_t>(options_.max_sentence_bytes));
}

void NmeaParser::Feed(std::string_view bytes, core::TimeUs receive_time_us,
                      std::vector<GnssFix>* fixes) {
  counters_.bytes += bytes.size();
  for (char c : bytes) OnByte(c, receive_time_us, fixes);
}

void NmeaParser::DropLine() {
  // '$', the body, and '*' and the first hex digit when already read.
  std::uint64_t n = 1 + line_.size();
  if (state_ == FrameState::kChecksum1) n += 1;
  if (state_ == FrameState::kChecksum2) n += 2;
  counters_.skipped_bytes += n;
  line_.clear();
  state_ = FrameState::kHunt;
}

void NmeaParser::OnByte(char c, core::TimeUs receive_time_us, std::vector<GnssFix>* fixes) {
  const bool line_end = c == '\r' || c == '\n';
  if (c == '$') {
    if (state_ != FrameState::kHunt) {
      ++counters_.truncated;
      DropLine();
    }
    line_.clear();
    state_ = FrameState::kBody;
    return;
  }
  switch (state_) {
    case FrameState::kHunt:
      if (!line_end) ++counters_.skipped_bytes;
      return;
    case FrameState::kBody:
      if (c == '*') {
        state_ = FrameState::kChecksum1;
        return;
      }
      if (line_end) {
        if (options_.require_checksum) {
          ++counters_.truncated;  // cut before its checksum: not a framed sentence
          DropLine();
        } else {
          state_ = FrameState::kHunt;
          ++counters_.sentences;
          OnSentence(line_, receive_time_us, fixes);
          line_.clear();
        }
        return;
      }
      if (c < 0x20 || c > 0x7e) {  // binary (UBX, noise): not NMEA text
        ++counters_.truncated;
        DropLine();
        ++counters_.skipped_bytes;
        return;
      }
      // '$' + body + '*hh' must fit.
      if (line_.size() + 1 + 3 >= static_cast<std::size_t>(options_.max_sentence_bytes)) {
        ++counters_.overlong;
        DropLine();
        ++counters_.skipped_bytes;
        return;
      }
      line_.push_back(c);
      return;
    case FrameState::kChecksum1: {
      const int v = HexValue(c);
      if (v < 0) {
        ++counters_.bad_checksum;
        line_.clear();
        state_ = FrameState::kHunt;
        if (!line_end) ++counters_.skipped_bytes;
        return;
      }
      checksum_hi_ = v;
      state_ = FrameState::kChecksum2;
      return;
    }
    case FrameState::kChecksum2: {
      const int v = HexValue(c);
      state_ = FrameState::kHunt;
      if (v < 0 || checksum_hi_ * 16 + v != NmeaChecksum(line_)) {
        ++counters_.bad_checksum;
        line_.clear();
        if (v < 0 && !line_end) ++counters_.skipped_bytes;
        return;
      }
      ++counters_.sentences;
      OnSentence(line_, receive_time_us, fixes);
      line_.clear();
      return;
    }
  }
}

void NmeaParser::OnSentence(std::string_view body, core::TimeUs receive_time_us,
                            std::vector<GnssFix>* fixes) {
  NmeaSentence sentence;
  switch (DecodeNmeaSentence(body, &sentence)) {
    case NmeaDecodeResult::kUnsupported:
      ++counters_.unsupported;
      return;
    case NmeaDecodeResult::kMalformed:
      ++counters_.malformed;
      return;
    case NmeaDecodeResult::kOk:
      break;
  }
  last_sentence_time_us_ = receive_time_us;
  const unsigned bit = BitOf(sentence);
  const std::optional<core::DurationUs> time = TimeOf(sentence);
  if (epoch_open_) {
    bool next_epoch = (bit & kOncePerEpoch & epoch_seen_mask_) != 0;
    if (time && epoch_.time_of_day_us && *time != *epoch_.time_of_day_us) next_epoch = true;
    if (const auto* gsv = std::get_if<GsvSentence>(&sentence.data)) {
      // A new GSV cycle of a talker already listed.
      if (gsv->message_number == 1 &&
          std::find(epoch_gsv_talkers_.begin(), epoch_gsv_talkers_.end(), sentence.talker) !=
              epoch_gsv_talkers_.end()) {
        next_epoch = true;
      }
    }
    if (next_epoch) CloseEpoch(fixes);
  }
  if (!epoch_open_) {
    epoch_open_ = true;
    epoch_has_fix_sentence_ = false;
    epoch_seen_mask_ = 0;
    epoch_ = GnssFix{};
    epoch_used_prns_.clear();
    epoch_gsv_talkers_.clear();
  }
  epoch_seen_mask_ |= bit;
  if ((bit & kFixSentences) != 0) epoch_has_fix_sentence_ = true;
  Fill(epoch_.time_of_day_us, time);
  epoch_.receive_time_us = receive_time_us;
  Merge(sentence);
  if (bit == BitOfName(options_.epoch_end_sentence)) CloseEpoch(fixes);
}

void NmeaParser::Merge(const NmeaSentence& sentence) {
  GnssFix& e = epoch_;
  if (const auto* gga = std::get_if<GgaSentence>(&sentence.data)) {
    Fill(e.lat_deg, gga->lat_deg);
    Fill(e.lon_deg, gga->lon_deg);
    Fill(e.alt_msl_m, gga->alt_msl_m);
    Fill(e.geoid_separation_m, gga->geoid_separation_m);
    Fill(e.quality, gga->quality);
    Fill(e.sats_used, gga->sats_used);
    Fill(e.hdop, gga->hdop);
  } else if (const auto* rmc = std::get_if<RmcSentence>(&sentence.data)) {
    Fill(e.lat_deg, rmc->lat_deg);
    Fill(e.lon_deg, rmc->lon_deg);
    Fill(e.speed_mps, rmc->speed_mps);
    Fill(e.course_deg, rmc->course_deg);
    Fill(e.date, rmc->date);
    Fill(e.rmc_status, rmc->status);
    Fill(e.mode, rmc->mode);
  } else if (const auto* vtg = std::get_if<VtgSentence>(&sentence.data)) {
    Fill(e.speed_mps, vtg->speed_mps);
    Fill(e.course_deg, vtg->course_deg);
    Fill(e.mode, vtg->mode);
  } else if (const auto* gsa = std::get_if<GsaSentence>(&sentence.data)) {
    Fill(e.fix_type, gsa->fix_type);
    Fill(e.pdop, gsa->pdop);
    Fill(e.hdop, gsa->hdop);
    Fill(e.vdop, gsa->vdop);
    for (int prn : gsa->prns) {
      if (epoch_used_prns_.size() >= kMaxUsedPrns) break;
      epoch_used_prns_.emplace_back(gsa->system, prn);
    }
  } else if (const auto* gsv = std::get_if<GsvSentence>(&sentence.data)) {
    const bool counted = std::find(epoch_gsv_talkers_.begin(), epoch_gsv_talkers_.end(),
                                   sentence.talker) != epoch_gsv_talkers_.end();
    if (!counted) {
      epoch_gsv_talkers_.push_back(sentence.talker);  // at most one per GnssSystem value
      if (gsv->sats_in_view) e.sats_in_view = e.sats_in_view.value_or(0) + *gsv->sats_in_view;
    }
    for (const GnssSatellite& sat : gsv->satellites) {
      if (e.satellites.size() >= static_cast<std::size_t>(options_.max_satellites)) {
        ++counters_.dropped_satellites;
        continue;
      }
      e.satellites.push_back(sat);
    }
  } else if (const auto* gll = std::get_if<GllSentence>(&sentence.data)) {
    Fill(e.lat_deg, gll->lat_deg);
    Fill(e.lon_deg, gll->lon_deg);
    Fill(e.mode, gll->mode);
  }
}

void NmeaParser::CloseEpoch(std::vector<GnssFix>* fixes) {
  if (!epoch_open_) return;
  epoch_open_ = false;
  if (!epoch_has_fix_sentence_) return;
  for (GnssSatellite& sat : epoch_.satellites) {
    for (const auto& [system, prn] : epoch_used_prns_) {
      if (prn == sat.prn && (system == GnssSystem::kUnknown || system == sat.system)) {
        sat.used = true;
        break;
      }
    }
  }
  if (epoch_.date) {
    last_date_ = epoch_.date;
    last_date_time_of_day_us_ = epoch_.time_of_day_us;
  } else if (options_.carry_date && last_date_ && epoch_.time_of_day_us) {
    // The clock went back by more than half a day: midnight passed since the last RMC.
    if (last_date_time_of_day_us_ &&
        *epoch_.time_of_day_us + kUsPerDay / 2 < *last_date_time_of_day_us_) {
      last_date_ = NextDay(*last_date_);
    }
    last_date_time_of_day_us_ = epoch_.time_of_day_us;
    epoch_.date = last_date_;
  }
  if (epoch_.date && epoch_.time_of_day_us) {
    epoch_.unix_time_us = UnixTimeUs(*epoch_.date, *epoch_.time_of_day_us);
  }
  ++counters_.fixes;
  fixes->push_back(std::move(epoch_));
  epoch_ = GnssFix{};
}

void NmeaParser::Poll(core::TimeUs now_us, std::vector<GnssFix>* fixes) {
  if (epoch_open_ && now_us - last_sentence_time_us_ >= options_.epoch_quiet_gap_us) {
    CloseEpoch(fixes);
  }
}

void NmeaParser::Flush(std::vector<GnssFix>* fixes) {
  if (state_ != FrameState::kHunt) DropLine();
  CloseEpoch(fixes);
}

}  // namespace autopilot::drivers
