// `accuracy_study --cases issue12` (issue 12, item 4): every strategy and
// preset on gpu_cases.h's case set. Per case: the dense reference under the
// case's settings (engine::ReferenceScan, F(2000) refined) and the search
// regret of each strategy against it; per (volume, TF) the setting
// reference (kSettingReference: 1024^2, step 0.25) and each returned pose's
// setting error under it; the median wall time of each query over the
// engine API and its launches. Writes issue12-ENGINE[-shardIofN].md and
// .csv in the output folder, stamped with card, commit and date.
#pragma once

#include <string>

#include "vopt/engine/engine.h"

namespace vopt::study {

struct Issue12Options {
  bool quick = false;          // 32^3 volumes, 32^2 and 48^2 images, few strategies
  std::string volumes, sizes;  // comma-separated subsets (a substring of the volume's name; sides)
  std::string strategies;      // comma-separated substrings of strategy names (empty: all)
  int shard = 1, shards = 1;   // --shard I/N
  double max_seconds = 0;      // > 0: no case starts after this many seconds
  int reps = 3;                // timed runs per strategy and case (median)
  int setting_scan_views = 0;  // > 0: the setting reference's scan (cheaper than the constant's)
  bool list = false;           // --list: print the selected cases and stop
  std::string merge;           // --merge A.csv,B.csv: one section from shards' CSVs (no engine run)
  std::string out_dir, args, binary_dir;
};

// --shard I/N, --max-seconds S, --reps R, --setting-scan N, --strategies A,B, --list, --merge A,B
// at argv[*i]: true when taken (*i then at its last argument).
bool ParseIssue12Flag(int argc, char** argv, int* i, Issue12Options* options);

// 0 on success; the tables cover the cases done.
int RunIssue12(engine::Engine* engine, const Issue12Options& options);

// --merge: the shards' CSVs (issue12-*.csv) as one section and one CSV,
// issue12-merged.md and .csv in the output folder.
int MergeIssue12(const Issue12Options& options);

}  // namespace vopt::study
