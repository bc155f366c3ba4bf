#include "autopilot/safety/operator_commands.hpp"

#include <openssl/crypto.h>
#include <openssl/evp.h>
#include <openssl/hmac.h>

#include <array>
#include <cstdio>
#include <cstring>

#include "autopilot/core/private_file.hpp"

namespace autopilot::safety {

namespace {

constexpr std::size_t kMinKeyBytes = 32;
constexpr std::size_t kMaxKeyBytes = 128;
constexpr std::size_t kMaxKeyFileBytes = 1024;
constexpr std::size_t kMacBytes = 32;
constexpr std::size_t kMaxCommandBytes = 32;
constexpr std::size_t kMaxSourceBytes = 64;

int HexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// Decodes an even-length hex string; false on any other character.
bool DecodeHex(std::string_view hex, std::vector<std::uint8_t>* out) {
  if (hex.size() % 2 != 0) return false;
  out->clear();
  out->reserve(hex.size() / 2);
  for (std::size_t i = 0; i < hex.size(); i += 2) {
    const int hi = HexDigit(hex[i]);
    const int lo = HexDigit(hex[i + 1]);
    if (hi < 0 || lo < 0) return false;
    out->push_back(static_cast<std::uint8_t>(hi * 16 + lo));
  }
  return true;
}

std::string_view Trim(std::string_view s) {
  const char* ws = " \t\r\n";
  const std::size_t b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  return s.substr(b, s.find_last_not_of(ws) - b + 1);
}

bool ComputeMac(const HmacKey& key, std::string_view message,
                std::array<std::uint8_t, kMacBytes>* mac) {
  unsigned int n = 0;
  const unsigned char* r =
      HMAC(EVP_sha256(), key.bytes().data(), static_cast<int>(key.bytes().size()),
           reinterpret_cast<const unsigned char*>(message.data()), message.size(), mac->data(), &n);
  return r != nullptr && n == kMacBytes;
}

}  // namespace

core::StatusOr<HmacKey> HmacKey::FromHex(std::string_view hex) {
  const std::string_view t = Trim(hex);
  std::vector<std::uint8_t> bytes;
  if (!DecodeHex(t, &bytes))
    return core::InvalidArgumentError("HMAC key is not an even number of hex digits");
  if (bytes.size() < kMinKeyBytes || bytes.size() > kMaxKeyBytes) {
    return core::InvalidArgumentError("HMAC key has " + std::to_string(bytes.size()) +
                                      " bytes; need 32..128 (64..256 hex digits)");
  }
  return HmacKey(std::move(bytes));
}

core::StatusOr<HmacKey> HmacKey::LoadFile(const std::string& path) {
  const core::StatusOr<std::string> text =
      core::ReadPrivateFile(path, "HMAC key file", kMaxKeyFileBytes);
  if (!text.ok()) return text.status();
  core::StatusOr<HmacKey> key = FromHex(*text);
  if (!key.ok()) return core::InvalidArgumentError(path + ": " + key.status().message());
  return key;
}

const char* CommandKindName(CommandKind kind) {
  switch (kind) {
    case CommandKind::kArm:
      return "arm";
    case CommandKind::kDisarm:
      return "disarm";
    case CommandKind::kGoal:
      return "goal";
    case CommandKind::kResume:
      return "resume";
    case CommandKind::kCalibrate:
      return "calibrate";
    case CommandKind::kPose:
      return "pose";
    case CommandKind::kPause:
      return "pause";
    case CommandKind::kUnpause:
      return "unpause";
    case CommandKind::kCancel:
      return "cancel";
  }
  return "?";
}

const char* RejectionName(Rejection rejection) {
  switch (rejection) {
    case Rejection::kNone:
      return "none";
    case Rejection::kMalformed:
      return "malformed";
    case Rejection::kUnknownCommand:
      return "unknown command";
    case Rejection::kUnauthenticated:
      return "unauthenticated";
    case Rejection::kForged:
      return "forged";
    case Rejection::kStale:
      return "stale";
    case Rejection::kReplayed:
      return "replayed";
  }
  return "?";
}

core::Status CommandAuthOptions::Validate() const {
  if (!(time_window_s >= 1 && time_window_s <= 3600))
    return core::InvalidArgumentError("time_window_s must be in [1, 3600]");
  if (max_argument_bytes < 1 || max_argument_bytes > 4096)
    return core::InvalidArgumentError("max_argument_bytes must be in [1, 4096]");
  if (initial_counter < 0) return core::InvalidArgumentError("initial_counter must be >= 0");
  return core::Status::Ok();
}

std::string CommandSigningString(const OperatorCommand& c) {
  return "autopilot.operator_command.v1\n" + c.command + "\n" + c.argument + "\n" +
         std::to_string(c.counter) + "\n" + std::to_string(c.time_us);
}

std::string HmacSha256Hex(const HmacKey& key, std::string_view message) {
  std::array<std::uint8_t, kMacBytes> mac{};
  if (!ComputeMac(key, message, &mac)) return "";
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  out.reserve(2 * kMacBytes);
  for (std::uint8_t b : mac) {
    out.push_back(kHex[b >> 4]);
    out.push_back(kHex[b & 0xf]);
  }
  return out;
}

std::string SignCommand(const HmacKey& key, const OperatorCommand& command) {
  return HmacSha256Hex(key, CommandSigningString(command));
}

core::StatusOr<CommandAuthenticator> CommandAuthenticator::Create(const CommandAuthOptions& options,
                                                                  HmacKey key) {
  AUTOPILOT_RETURN_IF_ERROR(options.Validate());
  return CommandAuthenticator(options, std::move(key));
}

CommandDecision CommandAuthenticator::Check(const OperatorCommand& c, core::TimeUs now_unix_us) {
  CommandDecision d;
  auto reject = [&d](Rejection r, std::int64_t* counter, std::string reason) {
    d.rejection = r;
    d.reason = std::string(RejectionName(r)) + ": " + std::move(reason);
    ++*counter;
    return d;
  };

  bool printable = true;
  for (char ch : c.argument) {
    if (static_cast<unsigned char>(ch) < 0x20 || ch == 0x7f) printable = false;
  }
  if (c.command.empty() || c.command.size() > kMaxCommandBytes)
    return reject(Rejection::kMalformed, &counters_.malformed, "command empty or too long");
  if (c.argument.size() > options_.max_argument_bytes) {
    return reject(Rejection::kMalformed, &counters_.malformed,
                  "argument longer than " + std::to_string(options_.max_argument_bytes) + " bytes");
  }
  if (!printable) {
    return reject(Rejection::kMalformed, &counters_.malformed, "argument holds control characters");
  }
  if (c.counter < 0) return reject(Rejection::kMalformed, &counters_.malformed, "negative counter");

  static constexpr CommandKind kKinds[] = {CommandKind::kArm,       CommandKind::kDisarm,
                                           CommandKind::kGoal,      CommandKind::kResume,
                                           CommandKind::kCalibrate, CommandKind::kPose,
                                           CommandKind::kPause,     CommandKind::kUnpause,
                                           CommandKind::kCancel};
  bool known = false;
  for (CommandKind k : kKinds) {
    if (c.command == CommandKindName(k)) {
      d.kind = k;
      known = true;
    }
  }
  if (!known) {
    std::string shown;
    for (char ch : c.command) shown.push_back(ch >= 0x20 && ch < 0x7f ? ch : '?');
    return reject(Rejection::kUnknownCommand, &counters_.unknown_command, "'" + shown + "'");
  }

  std::vector<std::uint8_t> given;
  if (c.hmac.empty())
    return reject(Rejection::kUnauthenticated, &counters_.unauthenticated, "no HMAC");
  if (c.hmac.size() != 2 * kMacBytes || !DecodeHex(c.hmac, &given)) {
    return reject(Rejection::kUnauthenticated, &counters_.unauthenticated,
                  "HMAC is not 64 hex digits");
  }
  std::array<std::uint8_t, kMacBytes> want{};
  // Constant-time comparison: the time taken says nothing about how many bytes matched.
  if (!ComputeMac(key_, CommandSigningString(c), &want) ||
      CRYPTO_memcmp(want.data(), given.data(), kMacBytes) != 0) {
    return reject(Rejection::kForged, &counters_.forged,
                  "HMAC does not match the '" + c.command + "' command");
  }

  // In double: extreme times in a bad message must not overflow.
  const double skew_s = (static_cast<double>(c.time_us) - static_cast<double>(now_unix_us)) * 1e-6;
  if (!(skew_s >= -options_.time_window_s && skew_s <= options_.time_window_s)) {
    char line[120];
    std::snprintf(line, sizeof(line), "command time %+.1f s from the robot's clock (window %.0f s)",
                  skew_s, options_.time_window_s);
    return reject(Rejection::kStale, &counters_.stale, line);
  }
  if (c.counter <= last_counter_) {
    return reject(Rejection::kReplayed, &counters_.replayed,
                  "counter " + std::to_string(c.counter) + " <= last accepted " +
                      std::to_string(last_counter_));
  }
  last_counter_ = c.counter;
  ++counters_.accepted;
  d.accepted = true;
  return d;
}

void EstopLatch::Apply(bool engage, std::string_view source) {
  if (engage) {
    if (!engaged_) ++engage_count_;
    engaged_ = true;
    source_.clear();
    for (char ch : source.substr(0, kMaxSourceBytes))
      source_.push_back(ch >= 0x20 && ch < 0x7f ? ch : '?');
  } else {
    engaged_ = false;
  }
}

}  // namespace autopilot::safety
