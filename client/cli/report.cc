#include "report.h"

#include <cstdio>
#include <filesystem>
#include <fstream>

#include "commands.h"
#include "vopt/plot/plot.h"
#include "vopt/engine/io.h"
#include "vopt/engine/metric.h"

namespace vopt::cli {
namespace {

using engine::Pose;

struct Step {
  std::string file;
  engine::BestViewResult best;
};

struct Shot {
  const char* name;
  Pose pose;
  double mi;
};

}  // namespace

int RunReport(LocalBackend& backend, const Output& out, const VolumeFlags& volumes, const SceneArgs& scene,
              const ViewSetSpec& set, const BestQuery& search, const std::string& out_dir) {
  if (volumes.files.empty()) return out.Fail(engine::InvalidArgument("report needs at least one volume FILE"));
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return out.Fail(engine::InvalidArgument("creating report folder " + out_dir + ": " + ec.message()));
  const std::filesystem::path dir(out_dir);
  auto write = [&](const std::string& name, const engine::Image& img) { return engine::WritePng((dir / name).string(), img); };
  const auto t = std::chrono::steady_clock::now();
  std::vector<Step> steps;
  std::optional<MapReply> map;
  std::vector<Shot> shots;
  std::string engine_name;
  for (size_t f = 0; f < volumes.files.size(); ++f) {
    const std::string& file = volumes.files[f];
    auto volume = volumes.Read(f);
    if (!volume.ok()) return out.Fail(volume.status());
    if (auto st = backend.Load(*volume, file); !st.ok()) return out.Fail(st);
    auto b = backend.BestView(search);
    if (!b.ok()) return out.Fail(b.status().WithContext(file));
    engine_name = b->meta.engine;
    steps.push_back({file, b->search});
    if (f > 0) continue;
    // The first timestep: its map and its four views.
    ProgressBar bar("map " + set.name, out);
    auto m = backend.Map(set, [&](size_t d, size_t n) { bar.Update(d, n); });
    if (!m.ok()) return out.Fail(m.status().WithContext(file));
    map = std::move(m).value();
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    WarnAboutMap(*map, *facts, /*remote=*/false, out);
    if (auto st = write("map.png", MapPicture(*map, &steps[0].best, *facts)); !st.ok()) return out.Fail(st);
    const auto& views = map->map.views;
    const auto& r = map->map.ranking;
    shots = {{"optimiser", steps[0].best.pose, steps[0].best.best.mi.mi_bits},
             {"best", views[r.best].pose, views[r.best].mi.mi_bits},
             {"median", views[r.median].pose, views[r.median].mi.mi_bits},
             {"worst", views[r.worst].pose, views[r.worst].mi.mi_bits}};
    for (Shot& sh : shots) {
      CallMeta meta;
      auto png = backend.RenderPng(&sh.pose, 0, 0, false, false, &meta);
      if (!png.ok()) return out.Fail(png.status());
      std::ofstream img(dir / (std::string("view_") + sh.name + ".png"), std::ios::binary);
      img.write(reinterpret_cast<const char*>(png->data()), static_cast<std::streamsize>(png->size()));
      if (!img) return out.Fail(engine::InvalidArgument("cannot write " + (dir / sh.name).string()));
    }
  }
  const bool series = steps.size() > 1;
  if (series) {
    plot::PlotSeries ps;
    ps.label = "best-view MI";
    for (size_t i = 0; i < steps.size(); ++i) {
      ps.x.push_back(static_cast<double>(i));
      ps.y.push_back(steps[i].best.best.mi.mi_bits);
    }
    plot::PlotStyle style;
    auto facts = backend.Facts();
    if (!facts.ok()) return out.Fail(facts.status());
    facts->name = volumes.files[0] + " … " + volumes.files.back();
    style.title = "best-view MI over " + std::to_string(steps.size()) + " timesteps · " + FactsTitle(*facts);
    style.x_label = "timestep";
    style.y_label = "MI (bits)";
    if (auto st = write("mi_over_time.png", plot::DrawLinePlot({ps}, style)); !st.ok()) return out.Fail(st);
  }
  const engine::ViewConfig& config = scene.config;
  std::ofstream md(dir / "index.md");
  char line[512];
  md << "# View report: " << volumes.files[0]
     << (series ? " (+" + std::to_string(steps.size() - 1) + " timesteps)" : "") << "\n\nEngine " << engine_name
     << "; image " << config.camera.width << "x" << config.camera.height << ", " << config.metric.value_bins
     << " value bins, " << config.metric.colour_levels << " colour levels, step " << config.metric.step_factor
     << ", estimator " << engine::ToString(engine::EffectiveEstimator(config.metric)) << ", binning "
     << engine::ToString(config.metric.binning) << ", sample offset " << engine::ToString(config.metric.sample_offset)
     << ", TF " << scene.tf_source << ".\n\n";
  md << "## Sphere map (" << map->set_name << " " << map->label << ")\n\n![sphere map](map.png)\n\n";
  md << "## Views\n\n| view | theta | phi | MI (bits) | image |\n|---|---|---|---|---|\n";
  for (const Shot& sh : shots) {
    std::snprintf(line, sizeof line, "| %s | %.4f | %.4f | %.5f | ![%s](view_%s.png) |\n", sh.name, sh.pose.theta,
                  sh.pose.phi, sh.mi, sh.name, sh.name);
    md << line;
  }
  if (series) {
    md << "\n## MI over time\n\n![MI over time](mi_over_time.png)\n\n"
          "| step | file | theta | phi | best MI (bits) |\n|---|---|---|---|---|\n";
    for (size_t i = 0; i < steps.size(); ++i) {
      std::snprintf(line, sizeof line, "| %zu | %s | %.4f | %.4f | %.5f |\n", i, steps[i].file.c_str(),
                    steps[i].best.pose.theta, steps[i].best.pose.phi, steps[i].best.best.mi.mi_bits);
      md << line;
    }
  }
  md.close();
  if (!md) return out.Fail(engine::InvalidArgument("writing " + (dir / "index.md").string() + " failed"));
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  const auto& views = map->map.views;
  const auto& r = map->map.ranking;
  if (out.json()) {
    nlohmann::json ts = nlohmann::json::array();
    for (const auto& st : steps) {
      ts.push_back({{"file", st.file}, {"theta", st.best.pose.theta}, {"phi", st.best.pose.phi},
                    {"mi_bits", st.best.best.mi.mi_bits}});
    }
    out.Print({{"page", (dir / "index.md").string()},
               {"best", PoseMiJson(views[r.best])},
               {"worst", PoseMiJson(views[r.worst])},
               {"median", PoseMiJson(views[r.median])},
               {"timesteps", ts},
               {"engine", engine_name},
               {"elapsed_ms", ms}});
  } else {
    std::printf("report %s: %zu timestep(s), map %s %s, %.0f ms\n", (dir / "index.md").string().c_str(), steps.size(),
                map->set_name.c_str(), map->label.c_str(), ms);
  }
  return 0;
}

}  // namespace vopt::cli
