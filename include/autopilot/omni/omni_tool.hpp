#pragma once
// The tool behind `autopilot omni`: reads an image, unwarps it into a cylindrical panorama (or,
// with `render`, renders the omnidirectional image of a panorama texture through the forward
// model), writes the result, and prints the panorama's field of view and resolution.
// Thread-safety: a plain function. Returns the exit code (0 ok, 1 invalid model, 2 bad input).

#include <ostream>
#include <string>

#include "autopilot/omni/catadioptric.hpp"

namespace autopilot::omni {

struct OmniToolArgs {
  CatadioptricOptions model;
  // For a sampled mirror: a CSV with columns x_m, z_m (loaded into model.mirror).
  std::string profile_csv;
  bool centre_from_image = true;  // centre_x/y_px at the input image's centre
  bool size_from_image = true;    // image_width/height_px from the input image
  bool render = false;            // input is a panorama texture; output the omni image
  std::string in_path;
  std::string out_path;
};

int RunOmni(OmniToolArgs args, std::ostream& out, std::ostream& err);

}  // namespace autopilot::omni
