// Test values for every row of engine::OptimiserOptionTable() and
// model::SteeringOptionTable(): one in its
// domain that differs from the default, and ones just outside it, so a test
// can walk the table and a row a layer forgot fails.
#pragma once

#include <cmath>
#include <vector>

#include "vopt/engine/optimiser_table.h"
#include "vopt/model/steering_table.h"

namespace vopt::testing {

// A value in spec's domain other than its default d, chosen so that all
// rows' values together are valid options.
inline double NonDefaultValue(const engine::OptionSpec& s, double d) {
  switch (s.type) {
    case engine::OptionType::kBool:
      return d != 0.0 ? 0.0 : 1.0;
    case engine::OptionType::kChoice:
      return d + 1 < static_cast<double>(s.choices.size()) ? d + 1 : 0.0;
    case engine::OptionType::kInt: {
      const double step = std::max<double>(s.multiple_of, 1);
      const double v = d + std::max(step, s.min_nonzero);
      return v <= s.hi ? v : d - step;
    }
    case engine::OptionType::kDouble:
      return d + 0.5 <= s.hi ? d + 0.5 : (s.lo + d) / 2;
  }
  return d;
}

// The optimiser's rows: other than OptimiserOptions{}'s.
inline double NonDefault(const engine::OptimiserOptionRow& row) {
  return NonDefaultValue(row.spec, row.get(engine::OptimiserOptions{}));
}

// The steering rows: other than a scene's default (SceneSettings{}.steering).
inline double NonDefault(const model::SteeringOptionRow& row) {
  return NonDefaultValue(row.spec, row.get(model::SceneSettings{}.steering));
}

// Values just outside row's domain (none for booleans).
template <class Row>
std::vector<double> OutOfDomain(const Row& row) {
  const engine::OptionSpec& s = row.spec;
  switch (s.type) {
    case engine::OptionType::kBool:
      return {2.0};
    case engine::OptionType::kChoice:
      return {-1.0, static_cast<double>(s.choices.size())};
    case engine::OptionType::kInt: {
      std::vector<double> out = {s.lo_open ? s.lo : s.lo - 1, s.hi + 1};
      if (s.min_nonzero > 1) out.push_back(s.min_nonzero - 1);
      if (s.multiple_of > 1) out.push_back(s.lo + s.multiple_of + 1);
      return out;
    }
    case engine::OptionType::kDouble:
      return {s.lo_open ? s.lo : s.lo - 0.5, s.hi + 0.5, std::nan("")};
  }
  return {};
}

}  // namespace vopt::testing
