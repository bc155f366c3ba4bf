#pragma once
// Operator commands over LCM: the e-stop (estop_t), always honoured without authentication, and
// the commands that make the robot move or change its goal (operator_command_t), accepted only
// when authenticated with HMAC-SHA256 under a shared key, fresh (time window) and not replayed
// (strictly increasing counter). Every rejection is counted with a reason.
// Signing string (what the operator's HMAC covers), fields joined by '\n', no trailing newline:
//   "autopilot.operator_command.v1" command argument counter time_us   (integers in decimal)
// e.g. printf 'autopilot.operator_command.v1\n%s\n%s\n%d\n%d' arm "" 7 1700000000000000 |
//        openssl dgst -sha256 -mac HMAC -macopt hexkey:$(cat operator.key)
// Units: time_us and now_unix_us are wall-clock (unix) microseconds: the operator's clock and
// the robot's must agree within time_window_s.
// Thread-safety: HmacKey is immutable; a CommandAuthenticator and an EstopLatch have one owner.
// Edges: an over-long or control-character argument, an unknown command, a missing or non-hex
// HMAC, a wrong HMAC, a time outside the window and a counter not above the last accepted one are
// each rejected (in that order of checks) without touching the state. The key file is the only
// I/O (HmacKey::LoadFile, at start-up).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "autopilot/core/status.hpp"
#include "autopilot/core/time.hpp"

namespace autopilot::safety {

// A shared secret of 32..128 bytes.
class HmacKey {
 public:
  // Hex text (whitespace around it ignored), 64..256 hex digits.
  static core::StatusOr<HmacKey> FromHex(std::string_view hex);
  // A file holding the key as hex. Refused (with the reason) unless it is a regular file owned by
  // this user (or root) with no group or other permission bits (chmod 600).
  static core::StatusOr<HmacKey> LoadFile(const std::string& path);

  const std::vector<std::uint8_t>& bytes() const { return bytes_; }

 private:
  explicit HmacKey(std::vector<std::uint8_t> bytes) : bytes_(std::move(bytes)) {}
  std::vector<std::uint8_t> bytes_;
};

// operator_command_t without its header.
struct OperatorCommand {
  std::string command;   // "arm", "disarm", "goal", "resume", "calibrate", "pose", "pause",
                         // "unpause", "cancel"
  std::string argument;  // goal: "lat,lon" or a named place; "" when unused
  std::int64_t counter = 0;
  std::int64_t time_us = 0;  // when signed, unix us
  std::string hmac;          // 64 hex digits (either case)
};

enum class CommandKind : std::uint8_t {
  kArm,
  kDisarm,
  kGoal,
  kResume,
  kCalibrate,
  kPose,
  kPause,    // hold the robot where it is, keeping its goal (VDA 5050 startPause)
  kUnpause,  // go on (stopPause)
  kCancel,   // drop the goal and stop (cancelOrder)
};
const char* CommandKindName(CommandKind kind);  // "arm", ...

enum class Rejection : std::uint8_t {
  kNone = 0,
  kMalformed,  // empty or over-long fields, control characters, negative counter
  kUnknownCommand,
  kUnauthenticated,  // no HMAC, or not 64 hex digits
  kForged,           // HMAC does not match
  kStale,            // time_us outside the window
  kReplayed,         // counter not above the last accepted one
};
const char* RejectionName(Rejection rejection);  // "forged", ...

struct CommandDecision {
  bool accepted = false;
  CommandKind kind = CommandKind::kArm;  // meaningful when accepted
  Rejection rejection = Rejection::kNone;
  std::string reason;  // "replayed: counter 5 <= last accepted 7"; "" when accepted
};

struct CommandCounters {
  std::int64_t accepted = 0;
  std::int64_t malformed = 0;
  std::int64_t unknown_command = 0;
  std::int64_t unauthenticated = 0;
  std::int64_t forged = 0;
  std::int64_t stale = 0;
  std::int64_t replayed = 0;
  std::int64_t rejected() const {
    return malformed + unknown_command + unauthenticated + forged + stale + replayed;
  }
};

struct CommandAuthOptions {
  double time_window_s = 30.0;           // |now - time_us| allowed, [1, 3600]
  std::size_t max_argument_bytes = 256;  // [1, 4096]
  // Counters at or below this are replays from the start (persist the last accepted counter
  // across restarts here; the time window covers the rest). >= 0.
  std::int64_t initial_counter = 0;
  core::Status Validate() const;
};

// The exact bytes the HMAC covers.
std::string CommandSigningString(const OperatorCommand& command);
// Lowercase hex HMAC-SHA256 of `message` under `key`.
std::string HmacSha256Hex(const HmacKey& key, std::string_view message);
// What an operator's tool puts in `hmac`.
std::string SignCommand(const HmacKey& key, const OperatorCommand& command);

class CommandAuthenticator {
 public:
  static core::StatusOr<CommandAuthenticator> Create(const CommandAuthOptions& options,
                                                     HmacKey key);
  // Accepts a command once; a decision to reject leaves the state as it was.
  CommandDecision Check(const OperatorCommand& command, core::TimeUs now_unix_us);

  const CommandCounters& counters() const { return counters_; }
  std::int64_t last_counter() const { return last_counter_; }

 private:
  CommandAuthenticator(const CommandAuthOptions& options, HmacKey key)
      : options_(options), key_(std::move(key)), last_counter_(options.initial_counter) {}

  CommandAuthOptions options_;
  HmacKey key_;
  std::int64_t last_counter_;
  CommandCounters counters_;
};

// estop_t: engage always honoured; a release only lifts the e-stop (the supervisor's STOP stays
// latched until an authenticated resume).
class EstopLatch {
 public:
  void Apply(bool engage, std::string_view source);
  bool engaged() const { return engaged_; }
  const std::string& source() const { return source_; }  // who engaged it (64 bytes at most)
  std::int64_t engage_count() const { return engage_count_; }

 private:
  bool engaged_ = false;
  std::string source_;
  std::int64_t engage_count_ = 0;
};

}  // namespace autopilot::safety
