// `autopilot omni`: unwarp a 360-degree catadioptric image into a cylindrical panorama (or render
// one from a panorama texture with --render), printing the field of view and resolution.

#include <iostream>
#include <memory>
#include <string>

#include "autopilot/omni/omni_tool.hpp"
#include "commands.hpp"

namespace autopilot::app {

void AddOmniCommand(const CommandContext& ctx) {
  struct Args {
    omni::OmniToolArgs tool;
    std::string mirror = "sphere";
    double centre_x_px = -1.0;
    double centre_y_px = -1.0;
  };
  auto a = std::make_shared<Args>();
  omni::CatadioptricOptions& m = a->tool.model;
  CLI::App* cmd = ctx.app->add_subcommand(
      "omni", "Unwarp a 360-degree catadioptric (curved-mirror) image into a panorama");
  cmd->add_option("--mirror", a->mirror, "cone, sphere, paraboloid or sampled")
      ->check(CLI::IsMember({"cone", "sphere", "paraboloid", "sampled"}));
  cmd->add_option("--rim-radius-m", m.mirror.rim_radius_m, "Mirror base radius, m");
  cmd->add_option("--cone-height-m", m.mirror.cone_height_m, "Cone apex height, m");
  cmd->add_option("--sphere-radius-m", m.mirror.sphere_radius_m, "Sphere radius, m");
  cmd->add_option("--paraboloid-height-m", m.mirror.paraboloid_height_m, "Paraboloid height, m");
  cmd->add_option("--profile", a->tool.profile_csv, "Sampled mirror: CSV of x_m, z_m")
      ->check(CLI::ExistingFile);
  cmd->add_option("--focus-height-m", m.focus_height_m, "Pinhole above the mirror base, m");
  cmd->add_option("--focal-px", m.focal_length_px, "Camera focal length, px");
  cmd->add_option("--centre-x-px", a->centre_x_px, "Image of the mirror axis (default: centre)");
  cmd->add_option("--centre-y-px", a->centre_y_px, "Image of the mirror axis (default: centre)");
  cmd->add_option("--inner-radius-px", m.inner_radius_px, "Innermost radius used (0 = 10 %)");
  cmd->add_option("--cylinder-radius-m", m.cylinder_radius_m, "Scene cylinder radius, m");
  cmd->add_option("--width-px", m.panorama_width_px, "Panorama width");
  cmd->add_option("--height-px", m.panorama_height_px, "Panorama height (0 = auto)");
  cmd->add_option("--image-width-px", m.image_width_px, "--render: omni image width");
  cmd->add_option("--image-height-px", m.image_height_px, "--render: omni image height");
  cmd->add_flag("--render", a->tool.render,
                "Input is a panorama texture: render the omnidirectional image instead");
  cmd->add_option("--in", a->tool.in_path, "Input image")->required()->check(CLI::ExistingFile);
  cmd->add_option("--out", a->tool.out_path, "Output PNG")->required();
  OnRun(cmd, ctx, [a] {
    auto type = omni::ParseMirrorType(a->mirror);
    if (!type.ok()) {
      std::cerr << "autopilot: " << type.status().message() << "\n";
      return 2;
    }
    omni::OmniToolArgs tool = a->tool;
    tool.model.mirror.type = *type;
    if (a->centre_x_px >= 0.0 && a->centre_y_px >= 0.0) {
      tool.centre_from_image = false;
      tool.model.centre_x_px = a->centre_x_px;
      tool.model.centre_y_px = a->centre_y_px;
    }
    return omni::RunOmni(tool, std::cout, std::cerr);
  });
}

}  // namespace autopilot::app
