#include "autopilot/perception/camera_jpeg.hpp"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cstddef>
#include <exception>

namespace autopilot::perception {

std::vector<std::uint8_t> EncodeJpeg(int width, int height, std::span<const std::uint8_t> rgb,
                                     int quality) {
  if (width <= 0 || height <= 0 ||
      rgb.size() != static_cast<std::size_t>(width) * static_cast<std::size_t>(height) * 3U) {
    return {};
  }
  // OpenCV does not write through the view: the const_cast only fits cv::Mat's constructor.
  const cv::Mat view(height, width, CV_8UC3, const_cast<std::uint8_t*>(rgb.data()));
  cv::Mat bgr;
  cv::cvtColor(view, bgr, cv::COLOR_RGB2BGR);
  std::vector<std::uint8_t> out;
  try {
    if (!cv::imencode(".jpg", bgr, out, {cv::IMWRITE_JPEG_QUALITY, std::clamp(quality, 1, 100)}))
      out.clear();
  } catch (const std::exception&) {
    out.clear();
  }
  return out;
}

std::vector<std::uint8_t> TintRoad(int width, int height, std::span<const std::uint8_t> rgb,
                                   std::span<const std::uint8_t> mask) {
  std::vector<std::uint8_t> out(rgb.begin(), rgb.end());
  const std::size_t pixels =
      static_cast<std::size_t>(std::max(0, width)) * static_cast<std::size_t>(std::max(0, height));
  if (mask.size() != pixels || rgb.size() != pixels * 3U) return out;
  for (std::size_t i = 0; i < pixels; ++i) {
    if (mask[i] == 0) continue;
    std::uint8_t* p = &out[3U * i];
    p[0] = static_cast<std::uint8_t>(p[0] / 2);
    p[1] = static_cast<std::uint8_t>((p[1] + 255) / 2);
    p[2] = static_cast<std::uint8_t>(p[2] / 2);
  }
  return out;
}

}  // namespace autopilot::perception
