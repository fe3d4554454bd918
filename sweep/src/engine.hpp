// The sweep engine's parts that the single-process run (sweep.cpp) and the MPI run
// (mpi.cpp) share: the checkpoint, the lines it holds, and the evaluation of chains.
// Internal to the sweep library.
#pragma once

#include "kite/sweep.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

namespace kite::engine {

using Json = nlohmann::ordered_json;

// Appends whole lines to the checkpoint: one write() per line, so a kill leaves at most
// one partial line at the end, which resuming drops.
class CheckpointWriter {
public:
    explicit CheckpointWriter(const std::string& path);
    ~CheckpointWriter();
    CheckpointWriter(const CheckpointWriter&) = delete;
    CheckpointWriter& operator=(const CheckpointWriter&) = delete;
    void line(const std::string& text);

private:
    std::string path_;
    int fd_ = -1;
};

// Opens the checkpoint (none without o.checkpoint): a new one gets its header; with
// o.resume an existing one is read back into `run` (run.results sized already) and
// `seeds`, and cut to its valid part.
std::unique_ptr<CheckpointWriter> open_checkpoint(const Study& s, const SweepOptions& o, SweepRun& run,
                                                  std::vector<OrbitSeed>& seeds);

// A chain, or the rest of one: the points [begin, end) evaluated in order, the first
// started from the orbits of the points before it in the chain (`seeds`, oldest first, at
// most kPredictorSeeds; empty for a chain's first point): the newest, or a prediction
// from them (predict_seed).
inline constexpr std::size_t kPredictorSeeds = 3;
struct Work {
    std::size_t begin = 0, end = 0;
    std::vector<OrbitSeed> seeds;
};
// What is left of `chains`: each chain from its first point without a result, with the
// orbits of the points before it (with warm starts), back to one without an orbit.
std::vector<Work> pending_work(const std::vector<ChainRange>& chains, const std::vector<Json>& results,
                               const std::vector<OrbitSeed>& seeds, bool warm);

struct EvaluateOptions {
    Method method = Method::orbit;
    int threads = 0;
    bool warm = false;  // chains start each point from the one before it
    Evaluator evaluator;
    const std::atomic<bool>* cancel = nullptr;
    std::function<bool(std::size_t)> skip;          // a point done already
    std::function<OrbitSeed(std::size_t)> seed_of;  // a skipped point's seed
    // The parameter a chain moves along, whose values place its points for the
    // prediction of the next orbit (predict_seed); null: the points' indices.
    double Params::*chain_axis = nullptr;
};
// Evaluates the work items on OpenMP threads, one item per task; on_done(i, item) is
// called one at a time.
void evaluate_work(const std::vector<Params>& points, const std::vector<Work>& work, const EvaluateOptions& o,
                   const std::function<void(std::size_t, const BatchItem&)>& on_done);

// Whether a later point of i's chain starts from i's orbit: then the checkpoint line of i
// carries its seed, for a resumed run.
bool seed_needed(std::size_t i, std::size_t row, std::size_t chain);
// The checkpoint line of point i.
std::string point_line(std::size_t i, const BatchItem& item, bool with_seed);
// A checkpoint line as the grid takes it (read back, without "index" and "seed"), and
// its point's index.
Json line_result(const std::string& text, std::size_t& index);

}  // namespace kite::engine
