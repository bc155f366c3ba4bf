#include "autopilot/sim/gnss_receiver_model.hpp"

#include <gtest/gtest.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "autopilot/drivers/nmea.hpp"
#include "autopilot/drivers/nmea_encoder.hpp"

namespace autopilot::sim {
namespace {

constexpr core::DurationUs kEpochUs = core::kUsPerSecond;  // 1 Hz, the receiver's default

GnssReceiverOptions HotOpenSky(std::uint64_t seed) {
  GnssReceiverOptions o;
  o.seed = seed;
  o.origin_lat_deg = 44.0690105;  // the capture's site
  o.origin_lon_deg = -121.3142463;
  o.origin_alt_m = 1125.9;
  o.geoid_separation_m = -21.3;
  o.time_known_s = 0.0;
  o.time_to_first_fix_s = 0.0;
  return o;
}

GnssTruth At(core::TimeUs t_us, double visibility = 1.0) {
  GnssTruth truth;
  truth.time_us = t_us;
  truth.sky_visibility = visibility;
  return truth;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// The reported position, through the real wire format and the real parser, back in ENU.
struct WireResult {
  bool has_fix = false;
  Eigen::Vector3d enu_m = Eigen::Vector3d::Zero();
  drivers::GnssFix fix;
};

class Wire {
 public:
  explicit Wire(const GnssReceiverOptions& o)
      : enu_(o.origin_lat_deg, o.origin_lon_deg, o.origin_alt_m), sep_m_(o.geoid_separation_m) {}
  WireResult Send(const GnssReceiverSample& sample) {
    std::string bytes;
    drivers::EncodeNmeaEpoch(sample.fix, {}, &bytes);
    std::vector<drivers::GnssFix> fixes;
    parser_.Feed(bytes, sample.fix.receive_time_us, &fixes);
    WireResult r;
    if (fixes.size() != 1) return r;
    r.fix = fixes[0];
    if (r.fix.quality.value_or(0) < 1 || !r.fix.lat_deg || !r.fix.lon_deg) return r;
    r.has_fix = true;
    enu_.Forward(*r.fix.lat_deg, *r.fix.lon_deg, *r.fix.alt_msl_m + sep_m_, r.enu_m.x(),
                 r.enu_m.y(), r.enu_m.z());
    return r;
  }
  const drivers::NmeaCounters& counters() const { return parser_.counters(); }

 private:
  GeographicLib::LocalCartesian enu_;
  double sep_m_;
  drivers::NmeaParser parser_;
};

TEST(GnssReceiverModelTest, OpenSkyHorizontalCepIs2p5m) {
  // 3 seeds x 4 h at 1 Hz; with a 120 s correlation time that is ~360 independent samples of
  // the bias per seed, so the median is known to a few percent: tolerance +-0.3 m.
  std::vector<double> radial_m;
  std::vector<double> east_m;
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const GnssReceiverOptions o = HotOpenSky(seed);
    ASSERT_TRUE(o.Validate().ok());
    GnssReceiverModel model(o);
    Wire wire(o);
    const Eigen::Vector3d truth(12.0, -30.0, 1.5);
    for (int k = 0; k < 4 * 3600; ++k) {
      GnssTruth in = At(k * kEpochUs);
      in.position_enu_m = truth;
      const WireResult r = wire.Send(model.Step(in));
      ASSERT_TRUE(r.has_fix) << k;
      radial_m.push_back((r.enu_m - truth).head<2>().norm());
      if (seed == 1) east_m.push_back(r.enu_m.x() - truth.x());
    }
    EXPECT_EQ(wire.counters().bad_checksum + wire.counters().malformed, 0u);
  }
  const double cep_m = Median(radial_m);
  std::printf("open-sky CEP %.3f m over %zu fixes\n", cep_m, radial_m.size());
  EXPECT_NEAR(cep_m, 2.5, 0.3);
  // Slowly wandering: strongly correlated over 10 s, nearly independent over 30 min.
  auto autocorrelation = [&](std::size_t lag) {
    double mean = 0.0;
    for (double e : east_m) mean += e;
    mean /= static_cast<double>(east_m.size());
    double num = 0.0, den = 0.0;
    for (std::size_t i = 0; i < east_m.size(); ++i) {
      den += (east_m[i] - mean) * (east_m[i] - mean);
      if (i + lag < east_m.size()) num += (east_m[i] - mean) * (east_m[i + lag] - mean);
    }
    return num / den;
  };
  EXPECT_GT(autocorrelation(10), 0.8);
  EXPECT_LT(std::fabs(autocorrelation(1800)), 0.3);
}

TEST(GnssReceiverModelTest, ColdStartHasNoFixThenAFix) {
  GnssReceiverOptions o = HotOpenSky(5);
  o.time_known_s = 5.0;
  o.time_to_first_fix_s = 26.0;
  GnssReceiverModel model(o);
  Wire wire(o);
  for (int k = 0; k < 40; ++k) {
    const WireResult r = wire.Send(model.Step(At(k * kEpochUs)));
    if (k < 5) {
      EXPECT_FALSE(r.fix.time_of_day_us) << k;  // not even the time yet
      EXPECT_EQ(r.fix.sats_in_view.value_or(0), 0) << k;
    } else {
      EXPECT_TRUE(r.fix.unix_time_us) << k;
    }
    if (k < 26) {
      EXPECT_FALSE(r.has_fix) << k;
      EXPECT_FALSE(r.fix.lat_deg) << k;
      EXPECT_EQ(*r.fix.quality, 0);
      EXPECT_EQ(*r.fix.rmc_status, 'V');
    } else {
      EXPECT_TRUE(r.has_fix) << k;
      EXPECT_EQ(*r.fix.rmc_status, 'A');
    }
  }
}

TEST(GnssReceiverModelTest, LowVisibilityMeansOutageOrWorseGeometry) {
  auto run = [](double visibility, std::vector<double>* hdop, std::vector<double>* sats) {
    const GnssReceiverOptions o = HotOpenSky(9);
    GnssReceiverModel model(o);
    int fixes = 0;
    for (int k = 0; k < 600; ++k) {
      const GnssReceiverSample s = model.Step(At(k * kEpochUs, visibility));
      EXPECT_FALSE(s.silent);
      if (!s.has_fix) continue;
      ++fixes;
      hdop->push_back(*s.fix.hdop);
      // GGA prints at most 12: count the used satellites of the GSA lists instead.
      sats->push_back(static_cast<double>(
          std::count_if(s.fix.satellites.begin(), s.fix.satellites.end(),
                        [](const drivers::GnssSatellite& sat) { return sat.used; })));
    }
    return fixes;
  };
  std::vector<double> hdop_open, sats_open, hdop_street, sats_street, hdop_blocked, sats_blocked;
  EXPECT_EQ(run(1.0, &hdop_open, &sats_open), 600);
  EXPECT_EQ(run(0.1, &hdop_blocked, &sats_blocked), 0);  // below outage_visibility
  const int street_fixes = run(0.4, &hdop_street, &sats_street);
  ASSERT_GT(street_fixes, 0);
  std::printf("HDOP open %.2f (%g sats), vis 0.4 %.2f (%g sats, %d/600 fixes)\n", Median(hdop_open),
              Median(sats_open), Median(hdop_street), Median(sats_street), street_fixes);
  EXPECT_LT(Median(hdop_open), 1.2);
  EXPECT_GT(Median(hdop_street), 1.3 * Median(hdop_open));
  EXPECT_LT(Median(sats_street), Median(sats_open));
}

TEST(GnssReceiverModelTest, OutageEndsAfterReacquisition) {
  GnssReceiverOptions o = HotOpenSky(4);
  o.reacquire_s = 3.0;
  GnssReceiverModel model(o);
  std::vector<bool> fix;
  for (int k = 0; k < 30; ++k) {
    const double visibility = (k >= 10 && k < 15) ? 0.05 : 1.0;
    fix.push_back(model.Step(At(k * kEpochUs, visibility)).has_fix);
  }
  for (int k = 0; k < 30; ++k) {
    // Blocked 10..14; good again from 15, fix back once good for 3 s: from 18.
    EXPECT_EQ(fix[static_cast<std::size_t>(k)], k < 10 || k >= 18) << k;
  }
}

TEST(GnssReceiverModelTest, MultipathStepsAreMoreLikelyWhenBlocked) {
  auto events = [](double visibility) {
    GnssReceiverOptions o = HotOpenSky(11);
    o.outage_visibility = 0.0;
    GnssReceiverModel model(o);
    for (int k = 0; k < 3600; ++k) (void)model.Step(At(k * kEpochUs, visibility));
    return model.multipath_events();
  };
  const int open = events(1.0), street = events(0.3);
  std::printf("multipath steps per hour: open sky %d, visibility 0.3 %d\n", open, street);
  EXPECT_LE(open, 8);     // 2 expected
  EXPECT_GE(street, 60);  // 3600 s / (5 s + 1/0.0355 s) ~ 108 expected
  // A step is several metres, held for seconds: visible as a jump in the reported error.
  GnssReceiverOptions o = HotOpenSky(11);
  o.multipath_rate_open_hz = 0.05;
  GnssReceiverModel model(o);
  int jumps = 0;
  Eigen::Vector3d last = Eigen::Vector3d::Zero();
  for (int k = 0; k < 600; ++k) {
    const GnssReceiverSample s = model.Step(At(k * kEpochUs));
    if (k > 0 && (s.error_enu_m - last).head<2>().norm() > 2.5) ++jumps;
    last = s.error_enu_m;
  }
  EXPECT_GE(jumps, 10);
}

TEST(GnssReceiverModelTest, SameSeedSameBytes) {
  auto bytes = [](std::uint64_t seed) {
    GnssReceiverOptions o = HotOpenSky(seed);
    o.time_to_first_fix_s = 3.0;
    GnssReceiverModel model(o);
    std::string out;
    for (int k = 0; k < 120; ++k) {
      GnssTruth in = At(k * 200'000, k % 40 < 20 ? 1.0 : 0.3);  // 5 Hz
      in.position_enu_m = Eigen::Vector3d(0.3 * k, 0.1 * k, 0.0);
      in.velocity_enu_mps = Eigen::Vector3d(1.5, 0.5, 0.0);
      drivers::EncodeNmeaEpoch(model.Step(in).fix, {}, &out);
    }
    return out;
  };
  EXPECT_EQ(bytes(7), bytes(7));
  EXPECT_NE(bytes(7), bytes(8));
}

TEST(GnssReceiverModelTest, ReportsSpeedAndCourse) {
  const GnssReceiverOptions o = HotOpenSky(3);
  GnssReceiverModel model(o);
  Wire wire(o);
  for (int k = 0; k < 20; ++k) {
    GnssTruth in = At(k * kEpochUs);
    in.velocity_enu_mps = Eigen::Vector3d(1.0, -1.0, 0.0);  // south-east, 1.414 m/s
    const WireResult r = wire.Send(model.Step(in));
    ASSERT_TRUE(r.has_fix);
    EXPECT_NEAR(*r.fix.speed_mps, std::sqrt(2.0), 0.15);
    EXPECT_NEAR(*r.fix.course_deg, 135.0, 6.0);
  }
  GnssReceiverModel still(o);
  EXPECT_FALSE(still.Step(At(0)).fix.course_deg);  // static hold: course empty
}

// Faults: each run is compared with the same seed without the fault.
std::vector<GnssReceiverSample> RunEpochs(const GnssReceiverOptions& o, int epochs) {
  GnssReceiverModel model(o);
  std::vector<GnssReceiverSample> out;
  for (int k = 0; k < epochs; ++k) out.push_back(model.Step(At(k * kEpochUs)));
  return out;
}

TEST(GnssReceiverModelTest, SilentFault) {
  GnssReceiverOptions o = HotOpenSky(21);
  o.faults.silent_from_s = 10.0;
  o.faults.silent_for_s = 5.0;
  const auto samples = RunEpochs(o, 30);
  for (int k = 0; k < 30; ++k) {
    EXPECT_EQ(samples[static_cast<std::size_t>(k)].silent, k >= 10 && k < 15) << k;
  }
}

TEST(GnssReceiverModelTest, FrozenFault) {
  GnssReceiverOptions o = HotOpenSky(22);
  o.faults.freeze_from_s = 10.0;
  o.faults.freeze_for_s = 5.0;
  const auto samples = RunEpochs(o, 30);
  std::string before;
  drivers::EncodeNmeaEpoch(samples[9].fix, {}, &before);
  for (int k = 10; k < 15; ++k) {
    std::string frozen;
    drivers::EncodeNmeaEpoch(samples[static_cast<std::size_t>(k)].fix, {}, &frozen);
    EXPECT_EQ(frozen, before) << k;  // time included: a stuck receiver
  }
  EXPECT_NE(*samples[15].fix.unix_time_us, *samples[9].fix.unix_time_us);
  EXPECT_NE(*samples[15].fix.lat_deg, *samples[9].fix.lat_deg);
}

TEST(GnssReceiverModelTest, JumpFault) {
  const GnssReceiverOptions clean = HotOpenSky(23);
  GnssReceiverOptions o = clean;
  o.faults.jump_at_s = 10.0;
  o.faults.jump_east_m = 30.0;
  o.faults.jump_north_m = -40.0;
  o.faults.jump_for_s = 5.0;
  const auto a = RunEpochs(clean, 30), b = RunEpochs(o, 30);
  GeographicLib::LocalCartesian enu(o.origin_lat_deg, o.origin_lon_deg, o.origin_alt_m);
  for (std::size_t k = 0; k < 30; ++k) {
    double ea = 0, na = 0, ua = 0, eb = 0, nb = 0, ub = 0;
    enu.Forward(*a[k].fix.lat_deg, *a[k].fix.lon_deg, *a[k].fix.alt_msl_m + o.geoid_separation_m,
                ea, na, ua);
    enu.Forward(*b[k].fix.lat_deg, *b[k].fix.lon_deg, *b[k].fix.alt_msl_m + o.geoid_separation_m,
                eb, nb, ub);
    const bool jumped = k >= 10 && k < 15;
    EXPECT_NEAR(eb - ea, jumped ? 30.0 : 0.0, 1e-6) << k;
    EXPECT_NEAR(nb - na, jumped ? -40.0 : 0.0, 1e-6) << k;
  }
}

TEST(GnssReceiverModelTest, DelayFault) {
  const GnssReceiverOptions clean = HotOpenSky(24);
  GnssReceiverOptions o = clean;
  o.faults.delay_s = 10.0;
  const auto a = RunEpochs(clean, 40), b = RunEpochs(o, 40);
  for (std::size_t k = 0; k < 40; ++k) {
    if (k < 10) {
      EXPECT_TRUE(b[k].silent) << k;
      continue;
    }
    // What comes out at k is what the clean receiver said at k - 10, stamped k - 10.
    EXPECT_FALSE(b[k].silent);
    EXPECT_EQ(*b[k].fix.unix_time_us, *a[k - 10].fix.unix_time_us);
    EXPECT_EQ(*b[k].fix.lat_deg, *a[k - 10].fix.lat_deg);
    EXPECT_EQ(b[k].measured_time_us, a[k - 10].measured_time_us);
    EXPECT_EQ(b[k].fix.receive_time_us, static_cast<core::TimeUs>(k) * kEpochUs);
  }
}

TEST(GnssReceiverModelTest, OptionsValidate) {
  EXPECT_TRUE(GnssReceiverOptions{}.Validate().ok());
  GnssReceiverOptions o;
  o.horizontal_cep_m = -1.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.time_known_s = 30.0;  // after the first fix
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.faults.delay_s = 120.0;
  EXPECT_FALSE(o.Validate().ok());
  o = {};
  o.gps_satellites = 1;
  o.glonass_satellites = 2;
  EXPECT_FALSE(o.Validate().ok());
}

}  // namespace
}  // namespace autopilot::sim
