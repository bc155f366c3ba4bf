#include "autopilot/omni/omni_tool.hpp"

#include <cstdio>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <sstream>
#include <string>

namespace autopilot::omni {
namespace {

std::string Fmt(double v, int decimals) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, v);
  return buf;
}

core::Status LoadProfile(const std::string& path, MirrorProfile* mirror) {
  std::ifstream in(path);
  if (!in) return core::NotFoundError("cannot open mirror profile " + path);
  std::string line;
  int n = 0;
  mirror->sample_x_m.clear();
  mirror->sample_z_m.clear();
  while (std::getline(in, line)) {
    ++n;
    double x = 0.0;
    double z = 0.0;
    if (std::sscanf(line.c_str(), "%lf , %lf", &x, &z) == 2) {
      mirror->sample_x_m.push_back(x);
      mirror->sample_z_m.push_back(z);
    } else if (n > 1 && !line.empty()) {
      return core::InvalidArgumentError(path + ":" + std::to_string(n) +
                                        ": expected 'x_m, z_m', got '" + line + "'");
    }
  }
  return core::Status::Ok();
}

Image FromMat(const cv::Mat& m) {
  Image im;
  im.width_px = m.cols;
  im.height_px = m.rows;
  im.channels = m.channels();
  const size_t row = static_cast<size_t>(m.cols) * static_cast<size_t>(m.channels());
  im.pixels.resize(row * static_cast<size_t>(m.rows));
  for (int r = 0; r < m.rows; ++r) {
    std::copy(m.ptr<std::uint8_t>(r), m.ptr<std::uint8_t>(r) + row,
              im.pixels.begin() + static_cast<std::ptrdiff_t>(row) * r);
  }
  return im;
}

}  // namespace

int RunOmni(OmniToolArgs args, std::ostream& out, std::ostream& err) {
  if (!args.profile_csv.empty()) {
    const core::Status s = LoadProfile(args.profile_csv, &args.model.mirror);
    if (!s.ok()) {
      err << "autopilot: " << s.ToString() << "\n";
      return 2;
    }
  }
  cv::Mat input = cv::imread(args.in_path, cv::IMREAD_UNCHANGED);
  if (input.empty() || input.depth() != CV_8U || (input.channels() != 1 && input.channels() != 3)) {
    err << "autopilot: cannot read " << args.in_path << " as an 8-bit grey or colour image\n";
    return 2;
  }
  if (!args.render) {
    if (args.size_from_image) {
      args.model.image_width_px = input.cols;
      args.model.image_height_px = input.rows;
    }
    if (args.centre_from_image) {
      args.model.centre_x_px = 0.5 * (args.model.image_width_px - 1);
      args.model.centre_y_px = 0.5 * (args.model.image_height_px - 1);
    }
  } else if (args.centre_from_image) {
    args.model.centre_x_px = 0.5 * (args.model.image_width_px - 1);
    args.model.centre_y_px = 0.5 * (args.model.image_height_px - 1);
  }
  auto model = CatadioptricModel::Create(args.model);
  if (!model.ok()) {
    err << "autopilot: invalid catadioptric model: " << model.status().message() << "\n";
    return 1;
  }
  const PanoramaReport r = model->Report();
  out << "mirror " << MirrorTypeName(args.model.mirror.type) << ": image radii "
      << Fmt(r.inner_radius_px, 1) << "-" << Fmt(r.rim_radius_px, 1) << " px; elevation "
      << Fmt(r.min_elevation_deg, 2) << " to " << Fmt(r.max_elevation_deg, 2)
      << " deg (vertical field of view " << Fmt(r.vertical_fov_deg, 2) << " deg); cylinder "
      << Fmt(args.model.cylinder_radius_m, 2) << " m: heights " << Fmt(r.bottom_height_m, 3)
      << " to " << Fmt(r.top_height_m, 3) << " m\n"
      << "resolution: vertical " << Fmt(r.min_vertical_px_per_deg, 2) << "-"
      << Fmt(r.max_vertical_px_per_deg, 2) << " (mean " << Fmt(r.mean_vertical_px_per_deg, 2)
      << ") image px/deg, horizontal " << Fmt(r.inner_horizontal_px_per_deg, 2) << "-"
      << Fmt(r.rim_horizontal_px_per_deg, 2) << " image px/deg; panorama " << r.width_px << " x "
      << r.height_px << " px (" << Fmt(r.panorama_px_per_deg_horizontal, 2) << " px/deg)\n";
  const Image in_image = FromMat(input);
  auto result =
      args.render ? model->Render(in_image) : model->Unwarp(in_image, model->BuildRemap());
  if (!result.ok()) {
    err << "autopilot: " << result.status().ToString() << "\n";
    return 2;
  }
  const cv::Mat m(result->height_px, result->width_px, CV_8UC(result->channels),
                  result->pixels.data());
  if (!cv::imwrite(args.out_path, m)) {
    err << "autopilot: cannot write " << args.out_path << "\n";
    return 2;
  }
  out << "wrote " << args.out_path << " (" << result->width_px << " x " << result->height_px
      << ")\n";
  return 0;
}

}  // namespace autopilot::omni
