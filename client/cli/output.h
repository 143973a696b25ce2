// How the CLI speaks: one JSON object on stdout under --json, text
// otherwise; a failure is one line on stderr ("vopt: MESSAGE") and, under
// --json, also {"error": {"code": "INVALID_ARGUMENT", "message": ...}} on
// stdout. Warnings go to stderr unless --quiet.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "vopt/core/steering.h"
#include "vopt/engine/status.h"
#include "vopt/engine/types.h"

namespace vopt::cli {

class Output {
 public:
  Output(bool json, bool quiet) : json_(json), quiet_(quiet) {}
  bool json() const { return json_; }
  bool quiet() const { return quiet_; }
  // --deg: the text output gives each pose in degrees too, the JSON adds
  // theta_deg and phi_deg.
  void set_degrees(bool on) { degrees_ = on; }
  bool degrees() const { return degrees_; }
  // "theta 0.523599 phi 0.349066", with --deg " (30.0000 deg, 20.0000 deg)" after it.
  std::string PoseText(const engine::Pose& p) const;
  // theta_deg and phi_deg into *j under --deg.
  void AddDegreesJson(const engine::Pose& p, nlohmann::json* j) const;

  // Prints the failure and returns the exit code (1).
  int Fail(const engine::Status& status) const;
  void Print(const nlohmann::json& j) const;
  void Warn(const std::string& line) const;

 private:
  bool json_, quiet_;
  bool degrees_ = false;
};

// What an MI was measured at, printed beside it in the text output (the
// same view scores differently at another image size or estimator):
// "[256x256 miller-madow]".
std::string MiTag(int width, int height, engine::Estimator estimator);

// The metric fields of docs/interface.md "eval".
// docs/spec.md §2's camera terms as "eye", "focal_point", "view_up" (arrays
// of 3) and "view_angle_deg", added to *j when camera is set.
void AddCameraJson(const std::optional<engine::CameraTerms>& camera, nlohmann::json* j);
// "move": how a steering pose moved (docs/interface.md "JSON fields"), when set.
void AddMoveJson(const std::optional<core::SteeringMove>& move, nlohmann::json* j);
// "noise_bits" and "margin_bits" (null when unset): how sure a best-view
// answer is (docs/spec.md §6 "How sure an answer is").
void AddConfidenceJson(double noise_bits, const std::optional<double>& margin_bits, nlohmann::json* j);
nlohmann::json ViewJson(const engine::ViewResult& v);    // every metric field and the camera terms
nlohmann::json PoseMiJson(const engine::ViewResult& v);  // theta, phi, mi_bits
nlohmann::json PoseMiCameraJson(const engine::ViewResult& v);  // the same and the camera terms

// A progress bar on stderr for work that takes more than a second; silent
// when stderr is not a terminal, or under --quiet or --json.
class ProgressBar {
 public:
  ProgressBar(std::string label, const Output& out);
  ~ProgressBar();
  void Update(size_t done, size_t total);

 private:
  std::string label_;
  bool enabled_;
  bool drawn_ = false;
  double start_;
};

}  // namespace vopt::cli
