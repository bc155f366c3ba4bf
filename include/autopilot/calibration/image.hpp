#pragma once
// An 8-bit greyscale image as the calibration cores take it: row-major, no padding. The tools
// load files and convert; the cores never touch the file system.
// Thread-safety: a value type.

#include <cstdint>
#include <vector>

namespace autopilot::calibration {

struct GrayImage {
  int width_px = 0;
  int height_px = 0;
  std::vector<std::uint8_t> pixels;  // width_px * height_px bytes, row 0 first
  bool Valid() const {
    return width_px > 0 && height_px > 0 &&
           pixels.size() ==
               static_cast<std::size_t>(width_px) * static_cast<std::size_t>(height_px);
  }
};

}  // namespace autopilot::calibration
