#include "output.h"
#include "vopt/engine/number_text.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>

namespace vopt::cli {
namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// One line: newlines as "; ", other control characters escaped.
std::string OneLine(const std::string& s) {
  std::string lines;
  for (char c : s) {
    if (c == '\n') {
      lines += "; ";
    } else {
      lines += c;
    }
  }
  return engine::WithoutControlBytes(lines);
}

}  // namespace

int Output::Fail(const engine::Status& status) const {
  const std::string message = OneLine(status.message());
  if (json_) {
    std::cout << nlohmann::json{{"error", {{"code", engine::StatusCodeName(status.code())}, {"message", message}}}}
                     .dump(-1, ' ', false, nlohmann::json::error_handler_t::replace)
              << std::endl;
  }
  std::cerr << "vopt: " << message << std::endl;
  return 1;
}

void Output::Print(const nlohmann::json& j) const {
  std::cout << j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) << std::endl;
}

void Output::Warn(const std::string& line) const {
  if (!quiet_) std::cerr << "vopt: warning: " << OneLine(line) << std::endl;
}

std::string Output::PoseText(const engine::Pose& p) const {
  char b[128];
  if (degrees_) {
    std::snprintf(b, sizeof b, "theta %.6f phi %.6f (%.4f deg, %.4f deg)", p.theta, p.phi, p.theta * 180.0 / M_PI,
                  p.phi * 180.0 / M_PI);
  } else {
    std::snprintf(b, sizeof b, "theta %.6f phi %.6f", p.theta, p.phi);
  }
  return b;
}

void Output::AddDegreesJson(const engine::Pose& p, nlohmann::json* j) const {
  if (!degrees_) return;
  (*j)["theta_deg"] = p.theta * 180.0 / M_PI;
  (*j)["phi_deg"] = p.phi * 180.0 / M_PI;
}

std::string MiTag(int width, int height, engine::Estimator estimator) {
  char b[96];
  std::snprintf(b, sizeof b, "[%dx%d %s]", width, height, engine::ToString(estimator));
  return b;
}

void AddMoveJson(const std::optional<core::SteeringMove>& move, nlohmann::json* j) {
  if (!move) return;
  nlohmann::json path = nlohmann::json::array();
  for (const auto& p : move->path) path.push_back({{"theta", p.theta}, {"phi", p.phi}});
  (*j)["move"] = {{"warm", move->warm},
                  {"moved_deg", move->moved_deg},
                  {"switched_basin", move->switched_basin},
                  {"turn_limited", move->turn_limited},
                  {"searched", move->searched},
                  {"reason", move->reason},
                  {"path", path}};
}

void AddConfidenceJson(double noise_bits, const std::optional<double>& margin_bits, nlohmann::json* j) {
  (*j)["noise_bits"] = noise_bits;
  (*j)["margin_bits"] = margin_bits ? nlohmann::json(*margin_bits) : nlohmann::json();
}

void AddCameraJson(const std::optional<engine::CameraTerms>& camera, nlohmann::json* j) {
  if (!camera) return;
  (*j)["eye"] = camera->eye;
  (*j)["focal_point"] = camera->focal_point;
  (*j)["view_up"] = camera->view_up;
  (*j)["view_angle_deg"] = camera->view_angle_deg;
}

nlohmann::json ViewJson(const engine::ViewResult& v) {
  nlohmann::json j = {{"theta", v.pose.theta},
          {"phi", v.pose.phi},
          {"mi_bits", v.mi.mi_bits},
          {"mi_plugin_bits", v.mi.mi_plugin_bits},
          {"h_x_bits", v.mi.h_x_bits},
          {"h_y_bits", v.mi.h_y_bits},
          {"h_xy_bits", v.mi.h_xy_bits},
          {"samples", v.mi.samples},
          {"occupied_cells", v.mi.occupied_cells},
          {"samples_marched", v.samples_marched},
          {"samples_skipped", v.samples_skipped},
          {"empty", v.mi.empty},
          {"viewpoint_entropy_bits", v.mi.viewpoint_entropy_bits},
          {"lightness_entropy_bits", v.mi.lightness_entropy_bits},
          {"depth_entropy_bits", v.mi.depth_entropy_bits},
          {"vmi_bits", v.mi.vmi_bits},
          {"dds", v.mi.dds}};
  AddCameraJson(v.camera, &j);
  return j;
}

nlohmann::json PoseMiJson(const engine::ViewResult& v) {
  return {{"theta", v.pose.theta}, {"phi", v.pose.phi}, {"mi_bits", v.mi.mi_bits}};
}

nlohmann::json PoseMiCameraJson(const engine::ViewResult& v) {
  nlohmann::json j = PoseMiJson(v);
  AddCameraJson(v.camera, &j);
  return j;
}

ProgressBar::ProgressBar(std::string label, const Output& out)
    : label_(std::move(label)), enabled_(!out.quiet() && !out.json() && isatty(STDERR_FILENO)), start_(NowSeconds()) {}

ProgressBar::~ProgressBar() {
  if (drawn_) std::fprintf(stderr, "\n");
}

void ProgressBar::Update(size_t done, size_t total) {
  if (!enabled_ || total == 0) return;
  const double elapsed = NowSeconds() - start_;
  if (elapsed < 1.0) return;  // only work that takes more than a second
  const double f = std::min(1.0, static_cast<double>(done) / total);
  const int width = 30, filled = static_cast<int>(f * width);
  const double eta = f > 0 ? elapsed * (1 - f) / f : 0;
  std::fprintf(stderr, "\r%s [%s%s] %zu/%zu %.0fs left ", label_.c_str(), std::string(filled, '#').c_str(),
               std::string(width - filled, '.').c_str(), done, total, eta);
  std::fflush(stderr);
  drawn_ = true;
}

}  // namespace vopt::cli
