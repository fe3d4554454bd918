// Shard files and their merge: a study split over processes that know nothing of each
// other (a scheduler's job array, GNU parallel), then put back together.
//
// `kite sweep STUDY --shard K/N` evaluates the chains shard_chains() gives shard K and
// writes a shard file:
//   {"kite_version", "shard": {"index": K, "count": N}, "study",
//    "points": [{"index", "parameters", "status", "message"?, "metrics"}],
//    "summary": {"points", "converged", "failed", "seconds"}}
// (summary.points: the shard's points). merge_shards() checks a set of them against the
// study and gives the run a single process would have made, so grid_json() and grid_csv()
// write the single-process grid byte for byte, apart from summary.seconds (the sum of the
// shards' seconds).
#pragma once

#include "kite/sweep.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace kite {

// The shard file of a complete shard run.
nlohmann::ordered_json shard_json(const Study& s, const std::vector<Params>& points, const SweepRun& run,
                                  const Shard& shard);

// The whole study's run from its shard files. Throws InputError naming the culprit: a file
// that is not a shard file, is of another study, kite version or shard count, repeats a
// shard or lacks one of its points; or a shard that no file holds.
SweepRun merge_shards(const Study& s, const std::vector<Params>& points, const std::vector<std::string>& files);

// A complete result grid of the study read back (`kite sensitivity --from-grid`): the
// points' results as the run held them. Throws InputError when the file is not a grid of
// this study and version, or lacks points.
SweepRun read_grid(const Study& s, const std::vector<Params>& points, const std::string& file);

}  // namespace kite
