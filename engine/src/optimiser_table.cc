#include "vopt/engine/optimiser_table.h"

#include <array>
#include <type_traits>

#include "vopt/engine/limits.h"
#include "vopt/engine/number_text.h"

namespace vopt::engine {
namespace {

// A row over OptimiserOptions::*kOption and OptimiserOverrides::*kOverride.
template <auto kOption, auto kOverride>
constexpr OptimiserOptionRow Row(OptionSpec spec) {
  using T = std::remove_cvref_t<decltype(OptimiserOptions{}.*kOption)>;
  return {spec,
          [](const OptimiserOptions& o) { return ToNumber(o.*kOption); },
          [](OptimiserOptions& o, double v) { o.*kOption = FromNumber<T>(v); },
          [](const OptimiserOverrides& o) -> std::optional<double> {
            const auto& x = o.*kOverride;
            if (!x) return std::nullopt;
            return ToNumber(*x);
          },
          [](OptimiserOverrides& o, double v) { o.*kOverride = FromNumber<T>(v); }};
}

using O = OptimiserOptions;
using V = OptimiserOverrides;
using enum OptionType;
constexpr double kMillion = 1000000;
constexpr std::array<const char*, 2> kObjectives = {"maximize", "minimize"};
// ViewMetric's order (docs/spec.md §5 "Other metrics").
constexpr std::array<const char*, 6> kMetrics = {"data_colour_mi", "viewpoint_entropy", "depth_entropy",
                                                 "data_entropy",   "dds",               "vmi"};

const std::array kRows = {
    Row<&O::coarse_views, &V::coarse_views>(
        {"coarse_views", kInt, 0, static_cast<double>(kMaxMapViews), false, 0, 1, "", "0: no scan",
         "views of the coarse Fibonacci scan, always made in full (max_evals never cuts it)", "--coarse", "N"}),
    Row<&O::plane_views, &V::plane_views>(
        {"plane_views", kInt, 0, 100000, false, 0, 4, "", "0: none",
         "views per coordinate great circle added to the scan", "--plane-views", "Q"}),
    Row<&O::scan_width, &V::scan_width>(
        {"scan_width", kInt, 0, kMaxImageSide, false, 0, 1, "", "0: the query's image",
         "the scan's image width (another size than the query's only picks the starts)"}),
    Row<&O::scan_height, &V::scan_height>(
        {"scan_height", kInt, 0, kMaxImageSide, false, 0, 1, "", "0: the query's image",
         "the scan's image height, 0 exactly when scan_width is 0"}),
    Row<&O::starts, &V::starts>({"starts", kInt, 0, 1000, false, 0, 1, "", "0: the seeds only",
                                 "basins: Nelder-Mead starts from the scan's best views", "--starts", "K"}),
    Row<&O::basin_sep_deg, &V::basin_sep_deg>(
        {"basin_sep_deg", kDouble, 0, 180, false, 0, 1, "degrees", "0: 1.5 scan spacings",
         "the least great-circle distance between two starts", "--basin-sep", "DEG"}),
    Row<&O::evals_per_start, &V::evals_per_start>(
        {"evals_per_start", kInt, 0, kMillion, false, 3, 1, "", "0: no cap",
         "at most this many evaluations per start, its simplex included", "--evals-per-start", "N"}),
    Row<&O::prune_rounds, &V::prune_rounds>(
        {"prune_rounds", kInt, 0, kMillion, false, 0, 1, "", "0: never prune",
         "after this many rounds a start behind the best by more than prune_margin stops", "--prune-rounds",
         "R"}),
    Row<&O::prune_margin, &V::prune_margin>(
        {"prune_margin", kDouble, 0, 1000, false, 0, 1, "", "a fraction of the scan's MI range",
         "how far behind the best view a pruned start is", "--prune-margin", "F"}),
    Row<&O::polish_evals, &V::polish_evals>(
        {"polish_evals", kInt, 0, kMillion, false, 0, 1, "", "0: no polish",
         "a final Nelder-Mead run from the best view, at most this many evaluations", "--polish", "N"}),
    Row<&O::max_evals, &V::max_evals>(
        {"max_evals", kInt, 1, kMillion, false, 0, 1, "", "the Nelder-Mead budget; the coarse scan is not counted",
         "evaluations after the scan, all starts and the polish together", "--max-evals", "N"}),
    Row<&O::tol_deg, &V::tol_deg>({"tol_deg", kDouble, 0, 180, true, 0, 1, "degrees", "",
                                   "a run stops when its simplex spans less than this (great-circle)", "--tol",
                                   "DEG"}),
    Row<&O::initial_step_deg, &V::initial_step_deg>(
        {"initial_step_deg", kDouble, 0, 90, false, 0, 1, "degrees",
         "0: half the scan's spacing, or 10 degrees without a scan", "the initial simplex's step",
         "--initial-step", "DEG"}),
    Row<&O::pose_budget_ms, &V::pose_budget_ms>(
        {"pose_budget_ms", kDouble, 0, kMaxPoseBudgetMs, false, 0, 1, "ms", "0: none",
         "a latency budget: the search answers its best view so far once this is spent", "--pose-budget", "MS"}),
    Row<&O::top, &V::top>({"top", kInt, 1, kMaxTopViews, false, 0, 1, "", "1: the answer only",
                           "best-N: the answer, then each run's best view far enough from every view taken",
                           "--top", "N"}),
    Row<&O::min_separation_deg, &V::min_separation_deg>(
        {"min_separation_deg", kDouble, 0, 180, true, 0, 1, "degrees", "",
         "the least great-circle distance between two of the top views", "--min-separation", "DEG"}),
    Row<&O::objective, &V::objective>({"objective", kChoice, 0, 0, false, 0, 1, "", "",
                                       "take the highest (maximize) or the lowest (minimize) MI as best",
                                       nullptr, "", kObjectives}),
    Row<&O::metric, &V::metric>({"metric", kChoice, 0, 0, false, 0, 1, "", "",
                                 "what a view's score measures (docs/spec.md §5): the data-colour MI or another "
                                 "metric of the same pass",
                                 "--metric", "NAME", kMetrics}),
    Row<&O::speculate, &V::speculate>(
        {"speculate", kBool, 0, 0, false, 0, 1, "", "",
         "evaluate a reflection's follow-ups in its batch: the same search in fewer, wider batches",
         "--speculate", ""}),
};

bool IsSeparator(char c) { return c == ',' || c == ' ' || c == '\t' || c == '\n'; }

}  // namespace

std::span<const OptimiserOptionRow> OptimiserOptionTable() { return kRows; }

const OptimiserOptionRow* FindOptimiserOption(std::string_view name) {
  return FindRow(OptimiserOptionTable(), name);
}

Status ParseOptimiserText(std::string_view text, OptimiserOverrides* out, const std::string& context) {
  OptimiserOverrides v = *out;
  size_t i = 0;
  while (i < text.size()) {
    if (IsSeparator(text[i])) {
      ++i;
      continue;
    }
    size_t end = i;
    while (end < text.size() && !IsSeparator(text[end])) ++end;
    const std::string_view pair = text.substr(i, end - i);
    i = end;
    const size_t eq = pair.find('=');
    const std::string_view name = pair.substr(0, eq);
    const OptimiserOptionRow* row = FindOptimiserOption(name);
    if (row == nullptr || eq == std::string_view::npos) {
      std::string names;
      for (const auto& r : kRows) names += (names.empty() ? "" : ", ") + std::string(r.spec.name);
      return InvalidArgument(context + ": '" + Printable(pair) + "' invalid: expected NAME=VALUE with NAME one of " +
                             names);
    }
    VOPT_ASSIGN_OR_RETURN(double value, ParseValue(row->spec, pair.substr(eq + 1), context + ": " + row->spec.name));
    row->set_override(v, value);
  }
  *out = v;
  return Status::Ok();
}

}  // namespace vopt::engine
