#pragma once
// Camera frames as pictures for people: JPEG for the viewers (the Foxglove server's
// foxglove.CompressedImage topics) and the road mask drawn over the frame. OpenCV stays in the
// .cpp.

#include <cstdint>
#include <span>
#include <vector>

namespace autopilot::perception {

// The JPEG of an RGB frame (3 bytes a pixel, row-major), quality 1..100; empty when the sizes
// do not match or it cannot be encoded.
std::vector<std::uint8_t> EncodeJpeg(int width, int height, std::span<const std::uint8_t> rgb,
                                     int quality = 80);

// The frame with its road pixels (mask != 0, one byte a pixel) tinted green, half and half,
// RGB; the frame unchanged where the mask's size does not match.
std::vector<std::uint8_t> TintRoad(int width, int height, std::span<const std::uint8_t> rgb,
                                   std::span<const std::uint8_t> mask);

}  // namespace autopilot::perception
