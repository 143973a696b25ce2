#include "issue12_study.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include "gpu_cases.h"
#include "strategy_study.h"
#include "study_util.h"

namespace vopt::study {
namespace {

using Clock = std::chrono::steady_clock;

double SecondsSince(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

bool Listed(const std::string& list, const std::string& name) {
  if (list.empty()) return true;
  std::stringstream names(list);
  for (std::string n; std::getline(names, n, ',');) {
    if (name.find(n) != std::string::npos) return true;
  }
  return false;
}

struct CaseInfo {
  std::string name;
  double dense_best = 0, dense_range = 0, setting_best = 0, setting_range = 0;
  double setting_ms = 0;  // the setting reference's engine time (the group's first case)
  double seconds = 0;     // the case's wall time, the setting reference included
};

// One CSV line's fields ("..." quoted, no embedded quotes: StrategyCsv's).
std::vector<std::string> CsvFields(const std::string& line) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (char c : line) {
    if (c == '"') {
      quoted = !quoted;
    } else if (c == ',' && !quoted) {
      f.emplace_back();
    } else {
      f.back() += c;
    }
  }
  return f;
}

}  // namespace

bool ParseIssue12Flag(int argc, char** argv, int* i, Issue12Options* o) {
  const std::string a = argv[*i];
  if (a == "--list") return o->list = true;
  if (*i + 1 >= argc) return false;
  const char* v = argv[*i + 1];
  if (a == "--shard") {
    if (!ParseShard(v, &o->shard, &o->shards)) return false;
  } else if (a == "--max-seconds") {
    o->max_seconds = std::atof(v);
  } else if (a == "--reps") {
    o->reps = std::max(1, std::atoi(v));
  } else if (a == "--setting-scan") {
    o->setting_scan_views = std::atoi(v);
  } else if (a == "--strategies") {
    o->strategies = v;
  } else if (a == "--merge") {
    o->merge = v;
  } else {
    return false;
  }
  ++*i;
  return true;
}

int RunIssue12(Engine* engine, const Issue12Options& o) {
  const auto t_start = Clock::now();
  CaseSet set = Issue12Cases(o.quick);
  const int total_cases = set.case_count();
  SelectCases(&set, o.volumes, o.sizes, o.shard, o.shards);
  const int selected = set.case_count();
  std::vector<Strategy> strategies = Strategies(o.quick, /*gpu_candidates=*/true, engine->kind());
  std::erase_if(strategies, [&](const Strategy& s) { return !Listed(o.strategies, s.name); });
  if (selected == 0 || strategies.empty()) {
    std::cerr << "accuracy_study: no case or no strategy selected\n";
    return 2;
  }
  ReferenceOptions dense;
  const SettingReference sr = o.quick ? kQuickSettingReference : kSettingReference;
  ReferenceOptions setting_options;
  setting_options.scan_views = o.setting_scan_views > 0 ? o.setting_scan_views : sr.scan_views;
  // The setting reference's own scan stays a cheap one (no plane views:
  // 1074 more views at 1024^2 would cost more than the rest of a case); its
  // best also takes every returned pose, the plane views the searches found.
  setting_options.plane_views = 0;
  if (o.quick) dense.scan_views = 200, dense.refine_max_evals = 15, setting_options.refine_max_evals = 15;
  if (o.list) {
    for (const CaseGroup& g : set.groups) {
      for (int size : g.sizes) {
        std::printf("%s · %s · %d^2\n", set.volumes[g.volume].name.c_str(), set.tfs[g.tf].name.c_str(), size);
      }
    }
    for (const Strategy& s : strategies) std::printf("strategy: %s\n", s.name.c_str());
    std::printf("%d of %d cases, %zu strategies\n", selected, total_cases, strategies.size());
    return 0;
  }
  std::fprintf(stderr, "issue12: %d of %d cases (shard %d/%d), %zu strategies, %d timed runs each, on %s\n", selected,
               total_cases, o.shard, o.shards, strategies.size(), o.reps, engine->description().c_str());

  std::vector<StrategyRow> rows;
  std::vector<DenseInfo> dense_infos;
  std::vector<CaseInfo> cases;
  bool stopped = false;
  int current = -1;
  std::shared_ptr<const ResidentVolume> resident;
  // --max-seconds stops before a case (or a group: its volume and setting
  // reference, then a case) that would end past it, judged by the longest
  // seen so far, so that a shard's output is written inside a call's limit.
  double longest_case = 0, longest_group = 0;
  auto out_of_time = [&](double next) { return o.max_seconds > 0 && SecondsSince(t_start) + next >= o.max_seconds; };
  for (const CaseGroup& g : set.groups) {
    if ((stopped = out_of_time(longest_group + longest_case))) break;
    const auto t_group = Clock::now();
    const CaseVolume& cv = set.volumes[g.volume];
    if (g.volume != current) {
      const auto tv = Clock::now();
      resident.reset();
      const Volume v = cv.make();
      resident = Take(engine->Upload(v, cv.nan_policy), cv.name);
      current = g.volume;
      std::fprintf(stderr, "issue12: volume %s (%dx%dx%d) made and uploaded in %.1f s\n", cv.name.c_str(), v.nx, v.ny,
                   v.nz, SecondsSince(tv));
    }
    ViewConfig base;
    base.tf = set.tfs[g.tf].tf;
    if (cv.adjust) cv.adjust(&base);
    base.metric.nan_policy = cv.nan_policy;
    Evaluator ev(engine, resident.get());
    // The setting reference: the image size is not part of it, so one per group.
    const auto tg = Clock::now();
    ViewConfig setting = base;
    setting.camera.width = setting.camera.height = sr.side;
    setting.metric.step_factor = sr.step_factor;
    double setting_ms = 0;
    const auto sref = Take(ReferenceScan(ev.Batch(setting, &setting_ms), setting_options), "setting reference");
    SettingErrorRef ser(sref);
    std::fprintf(stderr, "issue12: %s, %s: setting reference %.5f bits (range %.5f), %d evaluations, %.0f ms engine, %.1f s\n",
                 cv.name.c_str(), set.tfs[g.tf].name.c_str(), sref.best_bits, sref.range_bits(), sref.evaluations,
                 setting_ms, SecondsSince(tg));
    longest_group = std::max(longest_group, SecondsSince(t_group));
    const size_t first_row = rows.size(), first_case = cases.size();
    for (int size : g.sizes) {
      if (cases.size() > first_case && (stopped = out_of_time(longest_case))) break;
      const auto tc = Clock::now();
      ViewConfig q = base;
      q.camera.width = q.camera.height = size;
      const std::string name = cv.name + " · " + set.tfs[g.tf].name + " · " + std::to_string(size) + "^2";
      DenseInfo di;
      const WallTiming timing{engine, resident.get(), o.reps};
      auto rs = RunStrategies(ev, q, strategies, dense, name, &di, &timing);
      std::vector<Pose> poses;
      for (const auto& r : rs) poses.push_back(r.pose);
      const auto at_setting = ev.Eval(setting, poses, nullptr);
      for (size_t i = 0; i < rs.size(); ++i) {
        rs[i].at_r_bits = at_setting[i].mi.mi_bits;
        ser.See(rs[i].at_r_bits);
        rows.push_back(rs[i]);
      }
      dense_infos.push_back(di);
      CaseInfo ci{name, di.best, di.range};
      ci.seconds = SecondsSince(tc);
      longest_case = std::max(longest_case, ci.seconds);
      if (cases.size() == first_case) {
        ci.setting_ms = setting_ms;
        ci.seconds += std::chrono::duration<double>(tc - tg).count();
      }
      cases.push_back(ci);
      std::fprintf(stderr, "issue12: case %zu/%d %s: %.1f s (dense reference %d evaluations, %.0f ms engine); %.0f s elapsed\n",
                   cases.size(), selected, name.c_str(), ci.seconds, di.evaluations, di.ms, SecondsSince(t_start));
    }
    for (size_t i = first_row; i < rows.size(); ++i) rows[i].setting_error = ser.Error(rows[i].at_r_bits);
    for (size_t i = first_case; i < cases.size(); ++i) {
      cases[i].setting_best = ser.best;
      cases[i].setting_range = ser.max - ser.min;
    }
    if (stopped) break;
  }
  const double total_s = SecondsSince(t_start);

  // Output.
  const std::string kind = engine->kind() == EngineKind::kCuda ? "cuda" : "cpu";
  const std::string stem = "issue12-" + kind + (o.shards > 1 ? "-shard" + std::to_string(o.shard) + "of" + std::to_string(o.shards) : "");
  std::filesystem::create_directories(o.out_dir);
  const std::filesystem::path dir(o.out_dir);
  const bool full_setting = setting_options.scan_views == kSettingReference.scan_views && !o.quick;
  const std::string r_label = std::to_string(sr.side) + "^2, step " + Format(sr.step_factor, "%g") + ", the case's TF; best by F(" +
                              std::to_string(setting_options.scan_views) + ") without plane views, refined" +
                              (full_setting ? " (the full reference)" : " (a cheaper scan than the search regret's reference)") +
                              " and every returned pose";
  std::ofstream md(dir / (stem + ".md"));
  md << "## The study on the GPU: issue 12's case set (" << kind << ")\n\n"
     << "- Card: **" << Card(*engine) << "** · commit `" << GitCommit(o.binary_dir) << "` · " << UtcNow()
     << " · `accuracy_study" << o.args << "`.\n"
     << "- Cases: " << cases.size() << " done of " << selected << " selected (shard " << o.shard << "/" << o.shards
     << " of the " << total_cases << " in the set)"
     << (stopped ? ", **stopped by --max-seconds " + Format(o.max_seconds, "%g") + "**: the tables cover the cases done" : "")
     << "; " << Format(total_s / 60, "%.1f") << " minutes.\n"
     << "- Wall times: the median of " << o.reps << " runs of each query over the engine API. Presets: `preset fast` "
     << "and `preset accurate` are their search options at the case's image (search only); balanced is the default.\n\n";
  md << StrategySection(strategies, rows, dense_infos, dense, r_label,
                        "the volumes × transfer functions below (gpu_cases.h)");
  md << "### Cases\n\n| case | dense best (bits) | dense range | setting-reference best | setting range | "
        "setting-reference engine ms | case s |\n|---|---|---|---|---|---|---|\n";
  for (const CaseInfo& c : cases) {
    md << "| " << c.name << " | " << Format(c.dense_best, "%.5f") << " | " << Format(c.dense_range, "%.5f") << " | "
       << Format(c.setting_best, "%.5f") << " | " << Format(c.setting_range, "%.5f") << " | "
       << (c.setting_ms > 0 ? Format(c.setting_ms, "%.0f") : "(shared)") << " | " << Format(c.seconds, "%.1f") << " |\n";
  }
  md.close();
  // The rows with the card, commit and date on each (shards' CSVs concatenate).
  std::ofstream csv(dir / (stem + ".csv"));
  std::stringstream lines(StrategyCsv(rows));
  const std::string stamp = ",\"" + Card(*engine) + "\"," + GitCommit(o.binary_dir) + "," + UtcNow();
  bool header = true;
  for (std::string line; std::getline(lines, line); header = false) csv << line << (header ? ",card,commit,date" : stamp) << "\n";
  std::fprintf(stderr, "accuracy_study: %zu of %d cases%s; wrote %s.md and .csv in %.0f s\n", cases.size(), selected,
               stopped ? " (stopped by --max-seconds)" : "", (dir / stem).string().c_str(), total_s);
  return 0;
}

int MergeIssue12(const Issue12Options& o) {
  std::vector<StrategyRow> rows;
  std::vector<Strategy> strategies;
  std::vector<std::string> stamps, files, lines;
  std::vector<std::string> case_names;
  std::string header;
  std::stringstream list(o.merge);
  for (std::string file; std::getline(list, file, ',');) {
    std::ifstream in(file);
    if (!in || !std::getline(in, header)) {
      std::cerr << "accuracy_study: --merge: cannot read " << file << "\n";
      return 1;
    }
    const auto names = CsvFields(header);
    auto col = [&](const char* n) { return static_cast<size_t>(std::find(names.begin(), names.end(), n) - names.begin()); };
    const size_t c_case = col("case"), c_size = col("size"), c_strategy = col("strategy"), c_reg = col("search_regret_frac"),
                 c_bits = col("search_regret_bits"), c_set = col("setting_error_frac"), c_ms = col("ms"), c_wall = col("wall_ms"),
                 c_evals = col("evaluations"), c_batches = col("batches"), c_rounds = col("rounds"), c_pruned = col("pruned"),
                 c_card = col("card"), c_commit = col("commit"), c_date = col("date");
    files.push_back(file);
    for (std::string line; std::getline(in, line);) {
      const auto f = CsvFields(line);
      if (f.size() < names.size()) continue;
      auto num = [&](size_t c) { return c < f.size() && !f[c].empty() && f[c] != "–" ? std::stod(f[c]) : NAN; };
      StrategyRow r;
      r.case_name = f[c_case];
      r.size = std::stoi(f[c_size]);
      r.strategy = f[c_strategy];
      r.search_regret = num(c_reg);
      r.search_regret_bits = num(c_bits);
      r.setting_error = num(c_set);
      r.ms = num(c_ms);
      r.wall_ms = std::isfinite(num(c_wall)) ? num(c_wall) : -1;
      r.evaluations = static_cast<int>(num(c_evals));
      r.batches = static_cast<int>(num(c_batches));
      r.rounds = static_cast<int>(num(c_rounds));
      r.pruned = static_cast<int>(num(c_pruned));
      rows.push_back(r);
      lines.push_back(line);
      if (std::none_of(strategies.begin(), strategies.end(), [&](const Strategy& s) { return s.name == r.strategy; })) {
        strategies.push_back({r.strategy, {}, 0});
      }
      if (std::find(case_names.begin(), case_names.end(), r.case_name) == case_names.end()) case_names.push_back(r.case_name);
      if (c_date < f.size()) {
        const std::string stamp = f[c_card] + " · commit `" + f[c_commit] + "` · " + f[c_date].substr(0, 10);
        if (std::find(stamps.begin(), stamps.end(), stamp) == stamps.end()) stamps.push_back(stamp);
      }
    }
  }
  std::filesystem::create_directories(o.out_dir);
  const std::filesystem::path dir(o.out_dir);
  std::ofstream md(dir / "issue12-merged.md");
  md << "## The study on the GPU: issue 12's case set (merged)\n\n- " << case_names.size() << " cases from";
  for (const auto& f : files) md << " `" << std::filesystem::path(f).filename().string() << "`";
  md << "; ";
  for (size_t i = 0; i < stamps.size(); ++i) md << (i ? "; " : "") << stamps[i];
  md << ". Each shard's own section has its cases, references and timings.\n\n";
  md << StrategySection(strategies, rows, {}, ReferenceOptions{}, "as in each shard's section",
                        "issue 12's volumes × transfer functions (gpu_cases.h)");
  std::ofstream csv(dir / "issue12-merged.csv");
  csv << header << "\n";
  for (const auto& l : lines) csv << l << "\n";
  std::fprintf(stderr, "accuracy_study: merged %zu rows (%zu cases) into %s\n", rows.size(), case_names.size(),
               (dir / "issue12-merged.md").string().c_str());
  return 0;
}

}  // namespace vopt::study
