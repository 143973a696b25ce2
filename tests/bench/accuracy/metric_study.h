// `accuracy_study --cases metrics` (issue 37 item 1): per view metric
// (docs/spec.md §5 "Other metrics") and volume, the default search's regret
// against the dense reference under that metric (engine::AnswerBestView
// with a ReferenceScan), its time, and the agreement between metrics: the
// great-circle angle between their reference best views. Writes
// metrics-ENGINE.md and .csv in the output folder, stamped with card,
// commit and date; with --kit the preference kit too.
#pragma once

#include <string>

#include "vopt/engine/engine.h"

namespace vopt::study {

struct MetricStudyOptions {
  bool quick = false;       // small volumes, 64^2 images, a small reference
  std::string volumes;      // comma-separated substrings of volume names (empty: all)
  std::string out_dir, args, binary_dir;
  // --kit DIR: the preference kit (docs/preference.md): per volume the
  // metrics' returned views and 2 random ones, rendered plain in a shuffled
  // order (DIR/VOLUME/view_A.png ...), every one scored under every metric
  // (DIR/key.csv), and the metrics' agreement with each other on them.
  std::string kit_dir;
  bool no_reference = false;  // --no-reference: searches only (no regret), e.g. for the kit alone
};

// 0 on success.
int RunMetricStudy(engine::Engine* engine, const MetricStudyOptions& options);

}  // namespace vopt::study
