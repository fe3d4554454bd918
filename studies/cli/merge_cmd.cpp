// `kite merge`: the shard files of a study (kite sweep --shard K/N) into its result grid,
// the one a single process writes.
#include "command.hpp"
#include "progress.hpp"

#include "kite/io.hpp"
#include "kite/shard.hpp"
#include "kite/sweep.hpp"

#include <memory>
#include <string>
#include <vector>

namespace kite::cli {

namespace {

struct MergeCliOptions {
    std::string study_file;
    std::vector<std::string> shards;
    std::string output;
    bool quiet = false;
};

int run_merge_command(const MergeCliOptions& o) {
    const Study study = load_study(o.study_file);
    const std::vector<Params> points = expand(study);
    const std::string output = o.output.empty() ? study.name + ".grid.json" : o.output;
    const std::string csv = csv_path(output);
    AtomicFile grid_file(output), csv_file(csv);
    const SweepRun run = merge_shards(study, points, o.shards);
    const nlohmann::ordered_json grid = grid_json(study, points, run);
    grid_file.commit(grid.dump(2) + "\n");
    csv_file.commit(grid_csv(study, points, run));
    const auto& summary = grid.at("summary");
    summary_line(o.quiet, "kite merge " + study.name + ": " + std::to_string(o.shards.size()) + " shards, " +
                              std::to_string(points.size()) + " points, " +
                              std::to_string(summary.at("converged").get<std::size_t>()) + " valid, " +
                              std::to_string(summary.at("failed").get<std::size_t>()) + " failed; wrote " + output +
                              " and " + csv);
    return kExitOk;
}

}  // namespace

Command add_merge(CLI::App& parent) {
    auto o = std::make_shared<MergeCliOptions>();
    CLI::App* app = parent.add_subcommand(
        "merge", "Merge the shard files of a study (kite sweep --shard K/N) into its result grid (JSON and CSV).");
    app->add_option("STUDY", o->study_file, "The sweep study the shards were run from (docs/formats.md).")
        ->type_name("STUDY.json")
        ->required();
    app->add_option("SHARDS", o->shards, "Every shard file of the study, one per shard, in any order.")
        ->type_name("FILE...")
        ->required();
    add_output_option(*app, o->output,
                      "Result grid file (default NAME.grid.json in the current directory); the CSV goes beside it");
    add_quiet_flag(*app, o->quiet);
    app->footer(
        "Each file must be a shard of this study written by this version of kite, every shard K/N must be\n"
        "there exactly once, and each must hold all its points. The grid is byte-identical to the one a\n"
        "single 'kite sweep' writes, apart from summary.seconds (here the sum of the shards' seconds).\n"
        "Exit status: 0 the grid was written; 2 a missing, duplicated, foreign or incomplete shard, or bad\n"
        "input (the message names it; nothing is written); 1 internal error.");
    return {app, [o] { return run_merge_command(*o); }};
}

}  // namespace kite::cli
