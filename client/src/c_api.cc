#include "vopt/client/c_api.h"

#include <fstream>
#include <memory>
#include <optional>
#include <string>

#include "vopt/client/client.h"
#include "vopt/engine/optimiser_table.h"

using vopt::client::AsyncPusher;
using vopt::client::Client;
using vopt::engine::DataType;
using vopt::engine::Status;

struct vopt_client {
  std::unique_ptr<Client> client;
  std::string error;
};

struct vopt_async {
  vopt_client* owner;
  std::unique_ptr<AsyncPusher> pusher;
};

namespace {

thread_local std::string g_connect_error;

int Code(vopt_client* c, const Status& s) {
  if (s.ok()) return 0;
  if (c) c->error = s.message();
  return static_cast<int>(s.code());
}

bool ToDataType(int t, DataType* out) {
  switch (t) {
    case VOPT_U8: *out = DataType::kU8; return true;
    case VOPT_U16: *out = DataType::kU16; return true;
    case VOPT_I16: *out = DataType::kI16; return true;
    case VOPT_I32: *out = DataType::kI32; return true;
    case VOPT_F32: *out = DataType::kF32; return true;
    case VOPT_F64: *out = DataType::kF64; return true;
    default: return false;
  }
}

// o's binning and sample offset into m; INVALID_ARGUMENT naming the field and its values.
Status ToBinning(const vopt_scene_options& o, vopt::engine::MetricOptions* m) {
  if (o.binning != VOPT_BINNING_NEAREST && o.binning != VOPT_BINNING_LINEAR) {
    return vopt::engine::InvalidArgument("binning " + std::to_string(o.binning) +
                                         " unknown: expected VOPT_BINNING_NEAREST (0) or VOPT_BINNING_LINEAR (1)");
  }
  if (o.sample_offset != VOPT_SAMPLE_OFFSET_CENTRE && o.sample_offset != VOPT_SAMPLE_OFFSET_R2) {
    return vopt::engine::InvalidArgument("sample_offset " + std::to_string(o.sample_offset) +
                                         " unknown: expected VOPT_SAMPLE_OFFSET_CENTRE (0) or VOPT_SAMPLE_OFFSET_R2 (1)");
  }
  m->binning = o.binning == VOPT_BINNING_LINEAR ? vopt::engine::Binning::kLinear : vopt::engine::Binning::kNearest;
  m->sample_offset =
      o.sample_offset == VOPT_SAMPLE_OFFSET_R2 ? vopt::engine::SampleOffset::kR2 : vopt::engine::SampleOffset::kCentre;
  return Status::Ok();
}

void ToC(const std::optional<vopt::engine::CameraTerms>& t, vopt_camera* out) {
  if (!out) return;
  *out = vopt_camera{};
  if (!t) return;  // a server that sends no camera terms: zeros
  for (int k = 0; k < 3; ++k) {
    out->eye[k] = t->eye[k];
    out->focal_point[k] = t->focal_point[k];
    out->view_up[k] = t->view_up[k];
  }
  out->view_angle_deg = t->view_angle_deg;
}

void ToC(double noise_bits, const std::optional<double>& margin_bits, vopt_confidence* out) {
  if (!out) return;
  *out = vopt_confidence{};
  out->noise_bits = noise_bits;
  if (margin_bits) {
    out->margin_bits = *margin_bits;
    out->has_margin = 1;
  }
}

}  // namespace

extern "C" {

void vopt_scene_options_init(vopt_scene_options* o) {
  if (!o) return;
  vopt::client::SceneSettings d;
  o->width = d.camera.width;
  o->height = d.camera.height;
  o->distance = d.camera.distance;
  o->fov_y_deg = d.camera.fov_y_deg;
  o->value_bins = d.metric.value_bins;
  o->colour_levels = d.metric.colour_levels;
  o->step_factor = d.metric.step_factor;
  o->nan_empty = 0;
  o->fixed_range = 0;
  o->range_lo = 0;
  o->range_hi = 1;
  o->max_evals = -1;  // the server engine's default search
  o->coarse_views = -1;
  o->starts = -1;
  o->auto_best_view = 1;
  o->binning = d.metric.binning == vopt::engine::Binning::kLinear ? VOPT_BINNING_LINEAR : VOPT_BINNING_NEAREST;
  o->sample_offset =
      d.metric.sample_offset == vopt::engine::SampleOffset::kR2 ? VOPT_SAMPLE_OFFSET_R2 : VOPT_SAMPLE_OFFSET_CENTRE;
}

vopt_client* vopt_connect(const char* address, const char* token) {
  return vopt_connect_tls(address, token, nullptr, nullptr, nullptr);
}

vopt_client* vopt_connect_tls(const char* address, const char* token, const char* ca_file, const char* cert_file,
                              const char* key_file) {
  vopt::client::ClientOptions o;
  if (address) o.address = address;
  if (token) o.token = token;
  if (ca_file) o.tls_root_cert_file = ca_file;
  if (cert_file) o.tls_cert_file = cert_file;
  if (key_file) o.tls_key_file = key_file;
  // The C arguments named here; the library's own messages name the CLI's
  // flags.
  if (o.tls_cert_file.empty() != o.tls_key_file.empty()) {
    g_connect_error = std::string("vopt_connect_tls: cert_file and key_file go together (") +
                      (o.tls_cert_file.empty() ? "key_file" : "cert_file") + " given alone)";
    return nullptr;
  }
  if (!o.tls_cert_file.empty() && o.tls_root_cert_file.empty()) {
    g_connect_error = "vopt_connect_tls: cert_file and key_file need ca_file (a client certificate is sent over TLS)";
    return nullptr;
  }
  auto c = Client::Connect(o);
  if (!c.ok()) {
    g_connect_error = c.status().message();
    return nullptr;
  }
  auto* out = new vopt_client();
  out->client = std::move(c).value();
  return out;
}

void vopt_close(vopt_client* c) { delete c; }

const char* vopt_last_error(const vopt_client* c) {
  return c ? c->error.c_str() : g_connect_error.c_str();
}

int vopt_create_scene(vopt_client* c, const char* scene, const vopt_scene_options* o, int exist_ok) {
  return vopt_create_scene_with(c, scene, o, nullptr, exist_ok);
}

int vopt_create_scene_with(vopt_client* c, const char* scene, const vopt_scene_options* o, const char* search,
                           int exist_ok) {
  if (!c || !scene) return 3;
  vopt::client::SceneSettings s;
  if (o) {
    s.camera.width = o->width;
    s.camera.height = o->height;
    s.camera.distance = o->distance;
    s.camera.fov_y_deg = o->fov_y_deg;
    s.metric.value_bins = o->value_bins;
    s.metric.colour_levels = o->colour_levels;
    s.metric.step_factor = o->step_factor;
    s.metric.nan_policy = o->nan_empty ? vopt::engine::NanPolicy::kEmpty : vopt::engine::NanPolicy::kReject;
    s.metric.fixed_range = o->fixed_range != 0;
    s.metric.range_lo = o->range_lo;
    s.metric.range_hi = o->range_hi;
    if (o->max_evals != -1) s.optimiser.max_evals = o->max_evals;
    if (o->coarse_views != -1) s.optimiser.coarse_views = o->coarse_views;
    if (o->starts != -1) s.optimiser.starts = o->starts;
    s.auto_search = o->auto_best_view == 0   ? vopt::model::AutoSearch::kNever
                    : o->auto_best_view == 2 ? vopt::model::AutoSearch::kAlways
                                             : vopt::model::AutoSearch::kWhenWatched;
    if (Status st = ToBinning(*o, &s.metric); !st.ok()) return Code(c, st);
  }
  if (search != nullptr) {
    if (Status st = vopt::engine::ParseOptimiserText(search, &s.optimiser, "search"); !st.ok()) return Code(c, st);
  }
  auto r = c->client->CreateScene(scene, s);
  if (!r.ok() && exist_ok && r.status().code() == vopt::engine::StatusCode::kAlreadyExists) return 0;
  return Code(c, r.status());
}

int vopt_delete_scene(vopt_client* c, const char* scene) {
  if (!c || !scene) return 3;
  return Code(c, c->client->DeleteScene(scene));
}

int vopt_push(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx, int ny,
              int nz, double sx, double sy, double sz) {
  return vopt_push_origin(c, scene, step, data, dtype, nx, ny, nz, sx, sy, sz, 0.0, 0.0, 0.0);
}

namespace {
int Push(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx, int ny, int nz,
         double sx, double sy, double sz, double ox, double oy, double oz, bool replace) {
  if (!c || !scene) return 3;
  DataType t;
  if (!ToDataType(dtype, &t)) return Code(c, vopt::engine::InvalidArgument("dtype " + std::to_string(dtype) + " unknown"));
  vopt::client::PushOptions options;
  options.replace = replace;
  auto r = c->client->PushTimestep(scene, step, data, t, {nx, ny, nz}, {sx, sy, sz}, {ox, oy, oz}, options);
  return Code(c, r.status());
}
}  // namespace

int vopt_push_origin(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx,
                     int ny, int nz, double sx, double sy, double sz, double ox, double oy, double oz) {
  return Push(c, scene, step, data, dtype, nx, ny, nz, sx, sy, sz, ox, oy, oz, /*replace=*/false);
}

int vopt_push_replace(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx,
                      int ny, int nz, double sx, double sy, double sz, double ox, double oy, double oz) {
  return Push(c, scene, step, data, dtype, nx, ny, nz, sx, sy, sz, ox, oy, oz, /*replace=*/true);
}

int vopt_push_brick(vopt_client* c, const char* scene, int64_t step, const void* data, int dtype, int nx, int ny,
                    int nz, int x0, int y0, int z0, int gnx, int gny, int gnz, double sx, double sy, double sz,
                    double ox, double oy, double oz) {
  if (!c || !scene) return 3;
  DataType t;
  if (!ToDataType(dtype, &t)) return Code(c, vopt::engine::InvalidArgument("dtype " + std::to_string(dtype) + " unknown"));
  auto r = c->client->PushBrick(scene, step, data, t, {nx, ny, nz}, {x0, y0, z0, {gnx, gny, gnz}}, {sx, sy, sz},
                                {ox, oy, oz});
  return Code(c, r.status());
}

int vopt_best_view(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits) {
  return vopt_best_view_camera(c, scene, theta, phi, mi_bits, nullptr);
}

int vopt_best_view_camera(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits,
                          vopt_camera* camera) {
  return vopt_best_view_confidence(c, scene, theta, phi, mi_bits, camera, nullptr);
}

int vopt_best_view_confidence(vopt_client* c, const char* scene, double* theta, double* phi, double* mi_bits,
                              vopt_camera* camera, vopt_confidence* confidence) {
  if (!c || !scene) return 3;
  vopt::client::BestViewRequest req;
  req.include_views = false;
  auto r = c->client->BestView(scene, req);
  if (!r.ok()) return Code(c, r.status());
  if (theta) *theta = r->pose.theta;
  if (phi) *phi = r->pose.phi;
  if (mi_bits) *mi_bits = r->best.mi.mi_bits;
  ToC(r->best.camera, camera);
  ToC(r->noise_bits, r->margin_bits, confidence);
  return 0;
}

int vopt_best_view_top(vopt_client* c, const char* scene, const char* search, vopt_view* views, int capacity,
                       int* count) {
  if (!c || !scene) return 3;
  if (capacity < 0 || (capacity > 0 && !views)) {
    return Code(c, vopt::engine::InvalidArgument("vopt_best_view_top: capacity " + std::to_string(capacity) +
                                                 (capacity < 0 ? " invalid: must be at least 0"
                                                               : " needs views: it is NULL")));
  }
  vopt::client::BestViewRequest req;
  req.include_views = false;
  if (search != nullptr) {
    if (Status st = vopt::engine::ParseOptimiserText(search, &req.options, "search"); !st.ok()) return Code(c, st);
  }
  auto r = c->client->BestView(scene, req);
  if (!r.ok()) return Code(c, r.status());
  const int n = static_cast<int>(r->top_views.size());
  for (int i = 0; i < n && i < capacity; ++i) {
    const vopt::engine::ViewResult& v = r->top_views[i];
    views[i].theta = v.pose.theta;
    views[i].phi = v.pose.phi;
    views[i].mi_bits = v.mi.mi_bits;
    ToC(v.camera, &views[i].camera);
  }
  if (count) *count = n;
  return 0;
}

int vopt_evaluate(vopt_client* c, const char* scene, double theta, double phi, double* mi_bits) {
  return vopt_evaluate_camera(c, scene, theta, phi, mi_bits, nullptr);
}

int vopt_evaluate_camera(vopt_client* c, const char* scene, double theta, double phi, double* mi_bits,
                         vopt_camera* camera) {
  if (!c || !scene) return 3;
  auto r = c->client->EvaluateView(scene, {theta, phi});
  if (!r.ok()) return Code(c, r.status());
  if (mi_bits) *mi_bits = r->mi.mi_bits;
  ToC(r->camera, camera);
  return 0;
}

int vopt_latest_pose(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                     double* mi_bits) {
  return vopt_latest_pose_camera(c, scene, step, theta, phi, mi_bits, nullptr);
}

int vopt_latest_pose_camera(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                            double* mi_bits, vopt_camera* camera) {
  return vopt_latest_pose_confidence(c, scene, step, theta, phi, mi_bits, camera, nullptr);
}

int vopt_latest_pose_confidence(vopt_client* c, const char* scene, int64_t* step, double* theta, double* phi,
                                double* mi_bits, vopt_camera* camera, vopt_confidence* confidence) {
  if (!c || !scene) return 3;
  auto r = c->client->GetScene(scene);
  if (!r.ok()) return Code(c, r.status());
  if (r->history.empty()) {
    return Code(c, vopt::engine::NotFound(std::string("scene '") + scene + "' has no steering pose yet"));
  }
  const auto& h = r->history.back();
  if (step) *step = h.step;
  if (theta) *theta = h.pose.theta;
  if (phi) *phi = h.pose.phi;
  if (mi_bits) *mi_bits = h.mi_bits;
  ToC(h.camera, camera);
  ToC(h.noise_bits, h.margin_bits, confidence);
  return 0;
}

int vopt_render_png(vopt_client* c, const char* scene, double theta, double phi, int width, int height,
                    const char* path) {
  if (!c || !scene || !path) return 3;
  auto r = c->client->RenderView(scene, {theta, phi}, width, height);
  if (!r.ok()) return Code(c, r.status());
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(r->png.data()), static_cast<std::streamsize>(r->png.size()));
  if (!out) return Code(c, vopt::engine::Status(vopt::engine::StatusCode::kUnknown, std::string("cannot write ") + path));
  return 0;
}

vopt_async* vopt_async_open(vopt_client* c, const char* scene, int capacity, int policy) {
  if (!c || !scene) return nullptr;
  auto* a = new vopt_async();
  a->owner = c;
  a->pusher = std::make_unique<AsyncPusher>(c->client.get(), scene, capacity < 1 ? 1 : capacity,
                                            policy == VOPT_BLOCK ? AsyncPusher::Policy::kBlock
                                                                 : AsyncPusher::Policy::kDropOldest);
  return a;
}

int vopt_async_push(vopt_async* a, int64_t step, const void* data, int dtype, int nx, int ny, int nz, double sx,
                    double sy, double sz) {
  return vopt_async_push_origin(a, step, data, dtype, nx, ny, nz, sx, sy, sz, 0.0, 0.0, 0.0);
}

int vopt_async_push_origin(vopt_async* a, int64_t step, const void* data, int dtype, int nx, int ny, int nz,
                           double sx, double sy, double sz, double ox, double oy, double oz) {
  if (!a) return 3;
  DataType t;
  if (!ToDataType(dtype, &t)) return Code(a->owner, vopt::engine::InvalidArgument("dtype " + std::to_string(dtype) + " unknown"));
  return Code(a->owner, a->pusher->Push(step, data, t, {nx, ny, nz}, {sx, sy, sz}, {ox, oy, oz}));
}

int vopt_async_flush(vopt_async* a) {
  if (!a) return 3;
  a->pusher->Flush();
  return Code(a->owner, a->pusher->last_error());
}

void vopt_async_counts(const vopt_async* a, int64_t* pushed, int64_t* dropped, int64_t* failed) {
  if (!a) return;
  auto k = a->pusher->counters();
  if (pushed) *pushed = static_cast<int64_t>(k.pushed);
  if (dropped) *dropped = static_cast<int64_t>(k.dropped);
  if (failed) *failed = static_cast<int64_t>(k.failed);
}

void vopt_async_close(vopt_async* a) { delete a; }

}  // extern "C"
