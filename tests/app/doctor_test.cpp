// `autopilot doctor` against the robot's three serial devices on pseudo-terminals: the
// simulator's X4 emitter, a Mega that says Hello, and a NEO-M8N's NMEA epochs, each at its baud
// (a device model reads the rate the host set on its pty: opened at another rate, its bytes are
// noise and it hears nothing, as on a real UART). Ok for each; then each fault named.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "autopilot/drivers/link.hpp"
#include "autopilot/drivers/nmea_encoder.hpp"
#include "autopilot/drivers/pty.hpp"
#include "autopilot/drivers/ydlidar_x4_emitter.hpp"
#include "doctor.hpp"

namespace autopilot::app {
namespace {

namespace fs = std::filesystem;

// The robot's serial devices, in real time on one thread.
class PtyRobot {
 public:
  struct Options {
    int lidar_baud = 128000;
    int mega_baud = 500000;
    int gnss_baud = 38400;
    std::array<std::uint8_t, 3> firmware = {0, 1, 0};
  };
  explicit PtyRobot(const Options& options) : options_(options) {
    for (drivers::PtyPair* p : {&lidar_, &mega_, &gnss_}) {
      auto pair = drivers::PtyPair::Create();
      EXPECT_TRUE(pair.ok()) << pair.status().message();
      if (pair.ok()) *p = std::move(pair).value();
    }
    thread_ = std::thread([this] { Loop(); });
  }
  ~PtyRobot() {
    stop_ = true;
    thread_.join();
  }
  std::string lidar() const { return lidar_.slave_path(); }
  std::string mega() const { return mega_.slave_path(); }
  std::string gnss() const { return gnss_.slave_path(); }

 private:
  // What the host reads from a device opened at another rate than the device's: noise.
  void Send(drivers::PtyPair& pty, int device_baud, std::vector<std::uint8_t> bytes) {
    if (pty.SlaveBaud() != device_baud) {
      for (auto& b : bytes) b = static_cast<std::uint8_t>(rng_());
    }
    pty.WriteMaster(bytes, 20'000);
  }

  void Loop() {
    drivers::X4Emitter x4;
    std::uint16_t seq = 0;
    auto next_hello = std::chrono::steady_clock::now();
    auto next_epoch = next_hello;
    int epoch = 0;
    std::array<std::uint8_t, 256> buf{};
    while (!stop_) {
      const auto now = std::chrono::steady_clock::now();
      const drivers::IoResult r = lidar_.ReadMaster(buf, 2'000);
      if (r.status == drivers::IoStatus::kData && lidar_.SlaveBaud() == options_.lidar_baud) {
        std::vector<drivers::X4Chunk> chunks;
        x4.OnHostBytes(std::span(buf.data(), r.bytes), 0, &chunks);
        for (const auto& c : chunks) Send(lidar_, options_.lidar_baud, c.bytes);
      }
      mega_.ReadMaster(buf, 0);  // the host's frames: not needed here
      if (now >= next_hello) {
        // The real board says Hello after the reset DTR gives it on open; a pty has no DTR
        // line, so this one says it twice a second.
        next_hello = now + std::chrono::milliseconds(500);
        const auto& v = options_.firmware;
        Send(mega_, options_.mega_baud,
             drivers::EncodeLinkFrame(link::Hello{link::kProtocolVersion, v[0], v[1], v[2], 1},
                                      seq++));
      }
      if (now >= next_epoch) {
        next_epoch = now + std::chrono::milliseconds(200);
        drivers::GnssFix fix;
        fix.time_of_day_us = 36'000'000'000LL + 200'000LL * epoch++;
        fix.date = drivers::UtcDate{2026, 12, 25};
        fix.lat_deg = 51.5;
        fix.lon_deg = -0.1;
        fix.alt_msl_m = 30.0;
        fix.quality = 1;
        fix.sats_used = 9;
        fix.hdop = 0.9;
        std::string text;
        drivers::EncodeNmeaEpoch(fix, {}, &text);
        Send(gnss_, options_.gnss_baud, std::vector<std::uint8_t>(text.begin(), text.end()));
      }
    }
  }

  Options options_;
  drivers::PtyPair lidar_, mega_, gnss_;
  std::mt19937 rng_{7};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

class DoctorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("doctor_test_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
    key_ = (dir_ / "operator.key").string();
    std::ofstream(key_) << std::string(64, 'a') << "\n";
    chmod(key_.c_str(), 0600);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // robot.toml with the devices on the rig's ptys.
  std::string Config(const PtyRobot& robot, const std::string& lidar_port, int lidar_baud) {
    const std::string path = (dir_ / "robot.toml").string();
    std::ofstream(path) << "overlay_of = \"" << AUTOPILOT_SOURCE_DIR << "/config/robot.toml\"\n"
                        << "[lidar]\nport = \"" << lidar_port << "\"\nbaud = " << lidar_baud
                        << "\n[link]\nport = \"" << robot.mega() << "\"\n"
                        << "[gnss]\nport = \"" << robot.gnss() << "\"\n"
                        << "[safety]\noperator_key_file = \"" << key_ << "\"\n";
    return path;
  }

  static std::map<std::string, DoctorLine> Run(const std::string& config,
                                               const std::string& at = "Hale Library") {
    DoctorOptions o;
    o.config_path = config;
    o.start = at;
    o.device_timeout_s = 1.5;
    std::map<std::string, DoctorLine> by_check;
    for (const DoctorLine& l : RunDoctor(o)) {
      std::printf("%s\n", FormatDoctorLine(l).c_str());
      by_check[l.check] = l;
    }
    return by_check;
  }

  fs::path dir_;
  std::string key_;
};

using Level = DoctorLine::Level;

TEST_F(DoctorTest, EachDeviceOnItsPtyIsOk) {
  PtyRobot robot({});
  auto lines = Run(Config(robot, robot.lidar(), 128000));
  EXPECT_EQ(lines["config"].level, Level::kOk);
  EXPECT_EQ(lines["lidar"].level, Level::kOk) << lines["lidar"].detail;
  EXPECT_NE(lines["lidar"].detail.find("health ok"), std::string::npos);
  EXPECT_EQ(lines["mega"].level, Level::kOk) << lines["mega"].detail;
  EXPECT_NE(lines["mega"].detail.find("firmware 0.1.0"), std::string::npos);
  EXPECT_EQ(lines["gnss"].level, Level::kOk) << lines["gnss"].detail;
  EXPECT_NE(lines["gnss"].detail.find("9 satellites"), std::string::npos);
  EXPECT_EQ(lines["map"].level, Level::kOk) << lines["map"].detail;
  EXPECT_EQ(lines["operator key"].level, Level::kOk);
}

TEST_F(DoctorTest, NamesEachFault) {
  PtyRobot robot({});
  // A device that is not there.
  auto missing = Run(Config(robot, (dir_ / "ttyUSB9").string(), 128000));
  EXPECT_EQ(missing["lidar"].level, Level::kFail);
  EXPECT_NE(missing["lidar"].detail.find("no such device"), std::string::npos);
  // The lidar opened at 115200 baud: it hears noise and says nothing.
  auto baud = Run(Config(robot, robot.lidar(), 115200));
  EXPECT_EQ(baud["lidar"].level, Level::kFail);
  EXPECT_NE(baud["lidar"].detail.find("at 115200 baud: no health reply"), std::string::npos);
  EXPECT_NE(baud["lidar"].fix.find("128000"), std::string::npos);
  // The key readable by others.
  chmod(key_.c_str(), 0644);
  auto key = Run(Config(robot, robot.lidar(), 128000));
  EXPECT_EQ(key["operator key"].level, Level::kFail);
  EXPECT_NE(key["operator key"].detail.find("mode 0644"), std::string::npos);
  EXPECT_NE(key["operator key"].fix.find("chmod 600"), std::string::npos);
  // A start the map does not hold.
  auto start = Run(Config(robot, robot.lidar(), 128000), "10.0,10.0");
  EXPECT_EQ(start["map"].level, Level::kFail);
  EXPECT_NE(start["map"].detail.find("outside the map"), std::string::npos);
  EXPECT_EQ(DoctorExitCode({start["map"]}), 2);
}

TEST_F(DoctorTest, NamesAFirmwareOlderThanTheHostAccepts) {
  PtyRobot::Options old;
  old.firmware = {0, 0, 9};
  PtyRobot robot(old);
  auto lines = Run(Config(robot, robot.lidar(), 128000));
  EXPECT_EQ(lines["mega"].level, Level::kFail);
  EXPECT_NE(lines["mega"].detail.find("firmware 0.0.9"), std::string::npos) << lines["mega"].detail;
  EXPECT_NE(lines["mega"].detail.find("older than 0.1.0"), std::string::npos);
}

TEST_F(DoctorTest, NamesTheMegaAtTheWrongBaud) {
  PtyRobot::Options o;
  o.mega_baud = 115200;  // the config says 500000: what the host reads is noise
  PtyRobot robot(o);
  auto lines = Run(Config(robot, robot.lidar(), 128000));
  EXPECT_EQ(lines["mega"].level, Level::kFail);
  EXPECT_NE(lines["mega"].detail.find("no Hello"), std::string::npos);
  EXPECT_NE(lines["mega"].fix.find("wrong baud"), std::string::npos) << lines["mega"].fix;
}

TEST(DoctorConfigTest, AConfigThatDoesNotParseIsTheOnlyLine) {
  const fs::path bad = fs::temp_directory_path() / ("doctor_bad_" + std::to_string(getpid()));
  std::ofstream(bad) << "[lidar]\nbuad = 128000\n";
  DoctorOptions o;
  o.config_path = bad.string();
  const auto lines = RunDoctor(o);
  ASSERT_EQ(lines.size(), 1U);
  EXPECT_EQ(lines[0].check, "config");
  EXPECT_EQ(lines[0].level, Level::kFail);
  EXPECT_NE(lines[0].detail.find("buad"), std::string::npos) << lines[0].detail;
  EXPECT_EQ(DoctorExitCode(lines), 2);
  fs::remove(bad);
}

}  // namespace
}  // namespace autopilot::app
