#pragma once
// A uniform draw in [a, b) from a 64-bit generator's raw output: the same on every standard
// library (std::uniform_real_distribution is not), for the campaign's and the faults' draws.

#include <random>

namespace autopilot::sim {

inline double UniformIn(std::mt19937_64* rng, double a, double b) {
  return a + (b - a) * static_cast<double>((*rng)() >> 11) * 0x1.0p-53;
}

}  // namespace autopilot::sim
