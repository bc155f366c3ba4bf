#include "autopilot/safety/operator_commands.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <limits>

#include "autopilot/safety/supervisor.hpp"

namespace autopilot::safety {
namespace {

using ::testing::HasSubstr;

constexpr const char* kKeyHex = "000102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f";
constexpr core::TimeUs kNowUnixUs = 1'700'000'000'000'000;

HmacKey Key(const char* hex = kKeyHex) { return HmacKey::FromHex(hex).value(); }

OperatorCommand Signed(const std::string& command, const std::string& argument,
                       std::int64_t counter, core::TimeUs time_us = kNowUnixUs,
                       const HmacKey& key = Key()) {
  OperatorCommand c{command, argument, counter, time_us, ""};
  c.hmac = SignCommand(key, c);
  return c;
}

CommandAuthenticator Auth() {
  return CommandAuthenticator::Create(CommandAuthOptions{}, Key()).value();
}

TEST(OperatorCommandsTest, SignatureMatchesTheOpensslCommandLine) {
  // Ground truth from the openssl CLI: printf 'autopilot.operator_command.v1\n%s\n%s\n%d\n%d'
  // goal "52.5163,13.3777" 7 1700000000000000 | openssl dgst -sha256 -mac HMAC -macopt
  // hexkey:<kKeyHex>
  const OperatorCommand c{"goal", "52.5163,13.3777", 7, 1'700'000'000'000'000, ""};
  EXPECT_EQ(CommandSigningString(c),
            "autopilot.operator_command.v1\ngoal\n52.5163,13.3777\n7\n1700000000000000");
  EXPECT_EQ(SignCommand(Key(), c),
            "edce9fc31e9f0bd5f14fdb69c3741bffdd195f450be93e6a89b5ce5a3511bc5c");
}

TEST(OperatorCommandsTest, ValidCommandIsAcceptedOnce) {
  CommandAuthenticator auth = Auth();
  const OperatorCommand goal = Signed("goal", "library", 1);
  CommandDecision d = auth.Check(goal, kNowUnixUs + 2'000'000);
  EXPECT_TRUE(d.accepted);
  EXPECT_EQ(d.kind, CommandKind::kGoal);
  EXPECT_EQ(d.reason, "");
  EXPECT_EQ(auth.last_counter(), 1);
  // Upper-case hex is the same MAC.
  OperatorCommand arm = Signed("arm", "", 2);
  for (char& ch : arm.hmac) ch = static_cast<char>(std::toupper(ch));
  d = auth.Check(arm, kNowUnixUs);
  EXPECT_TRUE(d.accepted) << d.reason;
  EXPECT_EQ(d.kind, CommandKind::kArm);
  EXPECT_EQ(auth.counters().accepted, 2);
  EXPECT_EQ(auth.counters().rejected(), 0);
}

TEST(OperatorCommandsTest, EveryCommandKindIsKnownByItsName) {
  CommandAuthenticator auth = Auth();
  const std::pair<const char*, CommandKind> kinds[] = {
      {"arm", CommandKind::kArm},         {"disarm", CommandKind::kDisarm},
      {"goal", CommandKind::kGoal},       {"resume", CommandKind::kResume},
      {"calibrate", CommandKind::kCalibrate}, {"pose", CommandKind::kPose},
      {"pause", CommandKind::kPause},     {"unpause", CommandKind::kUnpause},
      {"cancel", CommandKind::kCancel}};
  std::int64_t counter = 0;
  for (const auto& [name, kind] : kinds) {
    const CommandDecision d = auth.Check(Signed(name, "", ++counter), kNowUnixUs);
    EXPECT_TRUE(d.accepted) << name << ": " << d.reason;
    EXPECT_EQ(d.kind, kind) << name;
    EXPECT_STREQ(CommandKindName(kind), name);
  }
}

TEST(OperatorCommandsTest, ForgedCommandsAreRejectedAndCounted) {
  CommandAuthenticator auth = Auth();
  OperatorCommand c = Signed("goal", "library", 1);
  OperatorCommand flipped = c;
  flipped.hmac[10] = flipped.hmac[10] == '0' ? '1' : '0';
  OperatorCommand retargeted = c;
  retargeted.argument = "cafeteria";  // the MAC of another goal
  OperatorCommand renumbered = c;
  renumbered.counter = 99;
  const OperatorCommand other_key =
      Signed("arm", "", 2, kNowUnixUs,
             Key("ff0102030405060708090a0b0c0d0e0f101112131415161718191a1b1c1d1e1f"));
  for (const OperatorCommand& f : {flipped, retargeted, renumbered, other_key}) {
    const CommandDecision d = auth.Check(f, kNowUnixUs);
    EXPECT_FALSE(d.accepted);
    EXPECT_EQ(d.rejection, Rejection::kForged);
    EXPECT_THAT(d.reason, HasSubstr("forged: HMAC does not match"));
  }
  EXPECT_EQ(auth.counters().forged, 4);
  EXPECT_EQ(auth.last_counter(), 0);  // a forged counter 99 did not move the counter
  EXPECT_TRUE(auth.Check(c, kNowUnixUs).accepted);
}

TEST(OperatorCommandsTest, ReplayedCommandsAreRejected) {
  CommandAuthenticator auth = Auth();
  const OperatorCommand resume = Signed("resume", "", 7);
  ASSERT_TRUE(auth.Check(resume, kNowUnixUs).accepted);
  CommandDecision d = auth.Check(resume, kNowUnixUs + 1'000'000);
  EXPECT_EQ(d.rejection, Rejection::kReplayed);
  EXPECT_EQ(d.reason, "replayed: counter 7 <= last accepted 7");
  d = auth.Check(Signed("arm", "", 5), kNowUnixUs);  // genuine but older
  EXPECT_EQ(d.rejection, Rejection::kReplayed);
  EXPECT_EQ(auth.counters().replayed, 2);
  EXPECT_TRUE(auth.Check(Signed("arm", "", 8), kNowUnixUs).accepted);
}

TEST(OperatorCommandsTest, CommandsOutsideTheTimeWindowAreRejected) {
  CommandAuthenticator auth = Auth();
  CommandDecision d = auth.Check(Signed("arm", "", 1, kNowUnixUs - 45'000'000), kNowUnixUs);
  EXPECT_EQ(d.rejection, Rejection::kStale);
  EXPECT_EQ(d.reason, "stale: command time -45.0 s from the robot's clock (window 30 s)");
  d = auth.Check(Signed("arm", "", 2, kNowUnixUs + 31'000'000), kNowUnixUs);
  EXPECT_EQ(d.rejection, Rejection::kStale);
  // Extreme times do not overflow into acceptance.
  d = auth.Check(Signed("arm", "", 3, std::numeric_limits<std::int64_t>::min()), kNowUnixUs);
  EXPECT_EQ(d.rejection, Rejection::kStale);
  EXPECT_EQ(auth.counters().stale, 3);
  EXPECT_TRUE(auth.Check(Signed("arm", "", 1, kNowUnixUs + 29'000'000), kNowUnixUs).accepted);
}

TEST(OperatorCommandsTest, UnauthenticatedUnknownAndMalformedAreRejected) {
  CommandAuthenticator auth = Auth();
  OperatorCommand c{"arm", "", 1, kNowUnixUs, ""};
  EXPECT_EQ(auth.Check(c, kNowUnixUs).reason, "unauthenticated: no HMAC");
  c.hmac = std::string(64, 'z');
  EXPECT_EQ(auth.Check(c, kNowUnixUs).reason, "unauthenticated: HMAC is not 64 hex digits");
  c.hmac = "abcd";
  EXPECT_EQ(auth.Check(c, kNowUnixUs).rejection, Rejection::kUnauthenticated);
  EXPECT_EQ(auth.Check(Signed("selfdestruct", "", 2), kNowUnixUs).reason,
            "unknown command: 'selfdestruct'");
  EXPECT_EQ(auth.Check(Signed("goal", std::string(300, 'x'), 3), kNowUnixUs).reason,
            "malformed: argument longer than 256 bytes");
  EXPECT_EQ(auth.Check(Signed("goal", "a\nb", 4), kNowUnixUs).reason,
            "malformed: argument holds control characters");
  EXPECT_EQ(auth.Check(Signed("", "", 5), kNowUnixUs).rejection, Rejection::kMalformed);
  EXPECT_EQ(auth.Check(Signed("arm", "", -1), kNowUnixUs).reason, "malformed: negative counter");
  const CommandCounters& k = auth.counters();
  EXPECT_EQ(k.unauthenticated, 3);
  EXPECT_EQ(k.unknown_command, 1);
  EXPECT_EQ(k.malformed, 4);
  EXPECT_EQ(k.accepted, 0);
  EXPECT_EQ(k.rejected(), 8);
}

TEST(OperatorCommandsTest, InitialCounterRejectsReplaysFromBeforeARestart) {
  CommandAuthOptions o;
  o.initial_counter = 40;
  CommandAuthenticator auth = CommandAuthenticator::Create(o, Key()).value();
  EXPECT_EQ(auth.Check(Signed("arm", "", 40), kNowUnixUs).rejection, Rejection::kReplayed);
  EXPECT_TRUE(auth.Check(Signed("arm", "", 41), kNowUnixUs).accepted);
  o.time_window_s = 0.5;
  EXPECT_FALSE(CommandAuthenticator::Create(o, Key()).ok());
}

TEST(OperatorCommandsTest, EstopIsHonouredWithoutAuthentication) {
  EstopLatch estop;
  estop.Apply(true, "pendant");
  EXPECT_TRUE(estop.engaged());
  EXPECT_EQ(estop.source(), "pendant");
  estop.Apply(true, "laptop");  // still one engagement
  EXPECT_EQ(estop.engage_count(), 1);
  estop.Apply(false, "pendant");
  EXPECT_FALSE(estop.engaged());
  estop.Apply(true, std::string(100, 'a') + "\x01");
  EXPECT_EQ(estop.source().size(), 64u);
  EXPECT_EQ(estop.engage_count(), 2);
}

// The wiring the supervisor task does: an unauthenticated e-stop stops the robot; a forged
// resume does not release it; a genuine one does.
TEST(OperatorCommandsTest, EstopStopsAndOnlyAnAuthenticResumeReleases) {
  CommandAuthenticator auth = Auth();
  EstopLatch estop;
  Supervisor sup = Supervisor::Create(SupervisorOptions{}).value();
  SupervisorInputs in;
  in.firmware = {true, 1, 0, 1, 0, 1, 0};
  in.gnss = {1, 9, 0.9};
  in.ekf = {true, 0.3, "", false};
  core::TimeUs t = 0;
  auto step = [&](const OperatorCommand* c) {
    t += 10'000;
    in.now_us = t;
    in.requests = {};
    if (c != nullptr) {
      const CommandDecision d = auth.Check(*c, kNowUnixUs + t);
      in.requests.arm = d.accepted && d.kind == CommandKind::kArm;
      in.requests.resume = d.accepted && d.kind == CommandKind::kResume;
    }
    in.estop_engaged = estop.engaged();
    in.estop_source = estop.source();
    return sup.Step(in);
  };
  const OperatorCommand arm = Signed("arm", "", 1, kNowUnixUs);
  ASSERT_TRUE(step(&arm).drive_allowed);
  estop.Apply(true, "pendant");
  EXPECT_EQ(step(nullptr).reason, "e-stop engaged by pendant");
  estop.Apply(false, "pendant");
  OperatorCommand forged = Signed("resume", "", 2, kNowUnixUs);
  forged.hmac[0] = forged.hmac[0] == 'a' ? 'b' : 'a';
  SupervisorVerdict v = step(&forged);
  EXPECT_FALSE(v.drive_allowed);
  EXPECT_EQ(auth.counters().forged, 1);
  v = step(&arm);  // replayed arm: no effect either
  EXPECT_FALSE(v.drive_allowed);
  EXPECT_EQ(auth.counters().replayed, 1);
  const OperatorCommand resume = Signed("resume", "", 3, kNowUnixUs);
  EXPECT_TRUE(step(&resume).drive_allowed);
}

class KeyFileTest : public ::testing::Test {
 protected:
  std::string Write(const std::string& text, mode_t mode) {
    const std::string path = ::testing::TempDir() + "autopilot_key_" + std::to_string(::getpid()) +
                             "_" + std::to_string(n_++);
    std::ofstream(path) << text;
    ::chmod(path.c_str(), mode);
    paths_.push_back(path);
    return path;
  }
  void TearDown() override {
    for (const std::string& p : paths_) std::remove(p.c_str());
  }

 private:
  int n_ = 0;
  std::vector<std::string> paths_;
};

TEST_F(KeyFileTest, PrivateKeyFileLoads) {
  const auto key = HmacKey::LoadFile(Write(std::string(kKeyHex) + "\n", 0600));
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  EXPECT_EQ(key->bytes().size(), 32u);
  EXPECT_EQ(key->bytes()[31], 0x1f);
  EXPECT_TRUE(HmacKey::LoadFile(Write(kKeyHex, 0400)).ok());
}

TEST_F(KeyFileTest, GroupOrWorldAccessibleKeyFileIsRefusedWithTheReason) {
  const std::string world = Write(kKeyHex, 0644);
  const auto k = HmacKey::LoadFile(world);
  ASSERT_FALSE(k.ok());
  EXPECT_EQ(k.status().code(), core::StatusCode::kFailedPrecondition);
  EXPECT_EQ(k.status().message(), "HMAC key file " + world +
                                      " has mode 0644: group or others may access it; chmod 600 " +
                                      world);
  EXPECT_FALSE(HmacKey::LoadFile(Write(kKeyHex, 0640)).ok());
  EXPECT_FALSE(HmacKey::LoadFile(Write(kKeyHex, 0604)).ok());
  EXPECT_FALSE(HmacKey::LoadFile(Write(kKeyHex, 0620)).ok());
}

TEST_F(KeyFileTest, MissingShortOrNonHexKeysAreRefused) {
  const auto missing = HmacKey::LoadFile(::testing::TempDir() + "no_such_autopilot_key");
  EXPECT_EQ(missing.status().code(), core::StatusCode::kNotFound);
  EXPECT_THAT(HmacKey::LoadFile(Write("00112233", 0600)).status().message(),
              HasSubstr("HMAC key has 4 bytes; need 32..128"));
  EXPECT_THAT(HmacKey::LoadFile(Write(std::string(64, 'g'), 0600)).status().message(),
              HasSubstr("not an even number of hex digits"));
  EXPECT_THAT(HmacKey::LoadFile(Write(std::string(5000, 'a'), 0600)).status().message(),
              HasSubstr("larger than 1024 bytes"));
  EXPECT_THAT(HmacKey::LoadFile(::testing::TempDir()).status().message(),
              HasSubstr("not a regular file"));
}

}  // namespace
}  // namespace autopilot::safety
