// Pairs the colour and depth streams into one RGB-D frame at the pipeline's size, and keeps
// the sources open.
#include <opencv2/imgproc.hpp>

#include "autopilot/drivers/camera.hpp"

namespace autopilot::drivers {

namespace {
std::size_t Pixels(int width, int height) {
  return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
}
// Frames read from one source in one step at most (the newest is kept).
constexpr int kMaxDrain = 8;
}  // namespace

core::Status RgbdCameraOptions::Validate() const {
  if (width < 16 || width > 4096 || height < 12 || height > 4096)
    return core::InvalidArgumentError("camera: width x height must be in [16, 4096] x [12, 4096]");
  if (!(max_pair_gap_s > 0.0 && max_pair_gap_s <= 1.0))
    return core::InvalidArgumentError("camera: max_pair_gap_s must be in (0, 1]");
  if (!(retry_s > 0.0 && retry_s <= 60.0))
    return core::InvalidArgumentError("camera: retry_s must be in (0, 60]");
  return core::Status::Ok();
}

RgbdFrame ScaleFrame(RgbdFrame frame, int width, int height) {
  if (frame.width == width && frame.height == height) return frame;
  RgbdFrame out;
  out.time_us = frame.time_us;
  out.width = width;
  out.height = height;
  if (frame.width <= 0 || frame.height <= 0) return out;
  const cv::Size size(width, height);
  if (frame.depth_m.size() == Pixels(frame.width, frame.height)) {
    const cv::Mat in(frame.height, frame.width, CV_32FC1, const_cast<float*>(frame.depth_m.data()));
    out.depth_m.resize(Pixels(width, height));
    cv::Mat o(height, width, CV_32FC1, out.depth_m.data());
    cv::resize(in, o, size, 0, 0, cv::INTER_NEAREST);
  }
  if (frame.rgb.size() == Pixels(frame.width, frame.height) * 3) {
    const cv::Mat in(frame.height, frame.width, CV_8UC3,
                     const_cast<std::uint8_t*>(frame.rgb.data()));
    out.rgb.resize(Pixels(width, height) * 3);
    cv::Mat o(height, width, CV_8UC3, out.rgb.data());
    const bool shrink = width < frame.width && height < frame.height;
    cv::resize(in, o, size, 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
  return out;
}

RgbdCamera::RgbdCamera(std::unique_ptr<FrameSource> colour, std::unique_ptr<FrameSource> depth,
                       const RgbdCameraOptions& options)
    : options_(options) {
  colour_.source = std::move(colour);
  depth_.source = std::move(depth);
}

RgbdCamera::~RgbdCamera() {
  if (colour_.source) colour_.source->Close();
  if (depth_.source) depth_.source->Close();
}

core::Status RgbdCamera::Open(core::TimeUs now_us) {
  AUTOPILOT_RETURN_IF_ERROR(options_.Validate());
  if (!depth_.source) return core::InvalidArgumentError("camera: no depth source");
  Ensure(&depth_, now_us);
  const std::string depth_error = depth_.open ? "" : last_error_;
  if (colour_.source) Ensure(&colour_, now_us);
  if (!depth_error.empty()) return core::UnavailableError(depth_error);
  if (colour_.source && !colour_.open) return core::UnavailableError(last_error_);
  return core::Status::Ok();
}

bool RgbdCamera::Ensure(Stream* s, core::TimeUs now_us) {
  if (s->open) return true;
  if (now_us < s->next_attempt_us) return false;
  const core::Status st = s->source->Open();
  if (!st.ok()) {
    last_error_ = st.message();
    s->next_attempt_us = now_us + core::FromSeconds(options_.retry_s);
    return false;
  }
  if (s->ever_open) ++counters_.reopens;
  s->open = s->ever_open = true;
  return true;
}

void RgbdCamera::Lose(Stream* s, core::TimeUs now_us, const core::Status& why) {
  last_error_ = why.message();
  s->source->Close();
  s->open = false;
  s->next_attempt_us = now_us + core::FromSeconds(options_.retry_s);
}

std::uint64_t RgbdCamera::Drain(Stream* s, core::TimeUs now_us, RgbdFrame* newest) {
  std::uint64_t n = 0;
  for (int i = 0; i < kMaxDrain; ++i) {
    RgbdFrame f;
    const core::StatusOr<bool> got = s->source->Poll(now_us, &f);
    if (!got.ok()) {
      Lose(s, now_us, got.status());
      break;
    }
    if (!*got) break;
    *newest = std::move(f);
    ++n;
  }
  return n;
}

bool RgbdCamera::Step(core::TimeUs now_us, RgbdFrame* frame) {
  if (colour_.source && Ensure(&colour_, now_us)) {
    const std::uint64_t n = Drain(&colour_, now_us, &last_colour_);
    counters_.colour_frames += n;
    if (n > 0) have_colour_ = !last_colour_.rgb.empty();
  }
  if (!Ensure(&depth_, now_us)) return false;
  RgbdFrame newest;
  const std::uint64_t n = Drain(&depth_, now_us, &newest);
  if (n == 0) return false;
  counters_.depth_frames += n;
  if (newest.rgb.empty() && have_colour_ &&
      std::abs(core::ToSeconds(last_colour_.time_us - newest.time_us)) <= options_.max_pair_gap_s) {
    newest.rgb = ScaleFrame(last_colour_, newest.width, newest.height).rgb;
  }
  if (newest.rgb.empty()) ++counters_.unpaired;
  *frame = ScaleFrame(std::move(newest), options_.width, options_.height);
  ++counters_.frames;
  return true;
}

std::string RgbdCamera::State() const {
  if (depth_.source && depth_.open && depth_.source->finished()) return "finished";
  const bool colour_ok = !colour_.source || colour_.open;
  return depth_.open && colour_ok ? "open" : "reopening";
}

std::string RgbdCamera::Describe() const {
  std::string s = depth_.source ? depth_.source->Describe() : "no depth";
  if (colour_.source) s += " + " + colour_.source->Describe();
  return s;
}

RgbdCameraCounters RgbdCamera::counters() const {
  RgbdCameraCounters c = counters_;
  c.bad_frames = (depth_.source ? depth_.source->bad_frames() : 0) +
                 (colour_.source ? colour_.source->bad_frames() : 0);
  return c;
}

}  // namespace autopilot::drivers
