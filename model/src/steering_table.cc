#include "vopt/model/steering_table.h"

#include <array>
#include <type_traits>

namespace vopt::model {
namespace {

template <auto kOption>
constexpr SteeringOptionRow Row(engine::OptionSpec spec) {
  using T = std::remove_cvref_t<decltype(SteeringOptions{}.*kOption)>;
  return {spec, [](const SteeringOptions& o) { return engine::ToNumber(o.*kOption); },
          [](SteeringOptions& o, double v) { o.*kOption = engine::FromNumber<T>(v); }};
}

using S = SteeringOptions;
using enum engine::OptionType;

const std::array kRows = {
    Row<&S::switch_margin>({"switch_margin", kDouble, 0, 1, false, 0, 1, "", "a fraction of the MI range",
                            "move to another basin only when its robust score beats the current one's by this"}),
    Row<&S::max_turn_deg>({"max_turn_deg", kDouble, 0, 180, false, 0, 1, "degrees", "0: no limit",
                           "the most the pose turns in one timestep (great circle)"}),
    Row<&S::path_points>({"path_points", kInt, 0, 64, false, 0, 1, "", "0: none",
                          "intermediate poses on the great circle from the previous pose to the new one"}),
    Row<&S::min_change>({"min_change", kDouble, 0, 1, false, 0, 1, "", "a total-variation distance; 0: always search",
                         "keep the pose without a search when consecutive value histograms are closer than this"}),
};

}  // namespace

std::span<const SteeringOptionRow> SteeringOptionTable() { return kRows; }

const SteeringOptionRow* FindSteeringOption(std::string_view name) {
  return engine::FindRow(SteeringOptionTable(), name);
}

}  // namespace vopt::model
