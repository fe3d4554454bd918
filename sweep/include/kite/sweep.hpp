// The sweep engine: evaluates a study's points in parallel, deterministically, with a
// checkpoint so an interrupted sweep loses nothing, and builds the result grid.
//
// Determinism: the points are listed first, the results are pre-sized and each task
// writes only its own slot (for_each_slot, batch.hpp). A task is one point, or with warm
// starts one chain of consecutive points evaluated in order, each started from the orbit
// of the one before it; the chains are fixed by the study, so the grid is the same on any
// number of threads. Each finished point is appended to the checkpoint as one JSON line
// (with its orbit seed when a later point of its chain starts from it), and the grid is
// assembled from those same lines, so a resumed sweep gives the grid an uninterrupted one
// gives, byte for byte.
#pragma once

#include "kite/batch.hpp"
#include "kite/grid.hpp"
#include "kite/study.hpp"

#include <nlohmann/json.hpp>

#include <atomic>
#include <cstddef>
#include <functional>
#include <string>
#include <vector>

namespace kite {

// Evaluates `points` with `threads` OpenMP threads (0: one per core). `on_done(i, r)` is
// called for each point as it finishes, one call at a time, from whichever thread ran it.
// A point is skipped when `skip` says so or once `cancel` is set. Exceptions from a
// point's evaluation become a failed result with status kInternalErrorStatus (the
// failure policy of evaluate_guarded, batch.hpp).
struct BatchItem : PointResult {
    OrbitSeed seed;  // with warm starts, the orbit found (valid() when converged)
};

// Warm-start chains: the points form rows of `row` consecutive points, each row is cut
// into chains of `chain` points (the last one may be shorter), and each point of a chain
// starts from the orbit of the one before it, or from rest when that one failed.
// `seed_of(i)` gives the seed of a skipped point (one done in an earlier run); it is
// called from the worker threads. chain = 1: every point on its own, from rest.
struct Chains {
    std::size_t row = 1;
    std::size_t chain = 1;
    std::function<OrbitSeed(std::size_t)> seed_of;
    // The parameter a chain moves along (the last axis), whose values place its points
    // for the prediction of the next orbit; null: the points' indices.
    double Params::*axis = nullptr;
    static Chains of(const Study& s) {
        Chains c{s.row_length(), s.chain_length(), {}};
        if (c.chain > 1) c.axis = s.groups.back().axes.front().param->member;  // not polar: chain_length()
        return c;
    }
};

void evaluate_all(const std::vector<Params>& points, Method method, int threads,
                  const std::function<void(std::size_t, const BatchItem&)>& on_done,
                  const std::function<bool(std::size_t)>& skip = {}, const std::atomic<bool>* cancel = nullptr,
                  const Chains& chains = {});

// One evaluation as the sweep engine makes it: the point, its method, the orbit to start
// from (nullptr: from rest) and where to put the orbit found (nullptr: not wanted). Empty:
// kite::simulate. Tests put a function of their own here (an analytic test function, say).
using Evaluator = std::function<Result(const Params&, Method, const OrbitSeed* warm, OrbitSeed* seed)>;

// A warm-start chain: the points [begin, end), evaluated in order.
struct ChainRange {
    std::size_t begin = 0, end = 0;
    std::size_t size() const { return end - begin; }
};
// The chains of `n` points, in point order.
std::vector<ChainRange> chain_ranges(std::size_t n, const Chains& c);
std::vector<ChainRange> chain_ranges(const Study& s);

// A share of a study for one process of many: shard `index` of `count`, 1-based, as
// `--shard K/N` gives it. Every chain belongs to exactly one shard.
struct Shard {
    std::size_t index = 1, count = 1;
    bool whole() const { return count == 1; }
    std::string text() const { return std::to_string(index) + "/" + std::to_string(count); }
};
// "K/N" with 1 <= K <= N <= 100000; an InputError naming `source` otherwise.
Shard parse_shard(const std::string& text, const std::string& source);
// The shard (0-based) of each chain: in point order, each chain goes to the shard with the
// fewest points so far (the lowest one on a tie), so the shares differ by less than one
// chain's length and each shard's chains are spread over the whole study.
std::vector<std::size_t> chain_shards(const std::vector<ChainRange>& chains, std::size_t count);
// The chains of one shard, in point order.
std::vector<ChainRange> shard_chains(const Study& s, const Shard& shard);

struct SweepOptions {
    int threads = 0;         // 0: one per core
    std::string checkpoint;  // checkpoint file; empty: none
    bool resume = false;     // continue from the checkpoint if it exists
    const std::atomic<bool>* cancel = nullptr;  // set (by a signal handler, say) to stop early
    // Called after each point, one call at a time: (points done, points in all).
    std::function<void(std::size_t, std::size_t)> progress;
    // Evaluate only this share of the study (its checkpoint names it); whole by default.
    Shard shard;
    // The evaluation; empty: kite::simulate.
    Evaluator evaluator;
};

struct SweepRun {
    // Per point {"status", "message"?, "metrics"}; null for a point not evaluated yet.
    std::vector<nlohmann::ordered_json> results;
    std::size_t resumed = 0;    // taken from the checkpoint
    std::size_t evaluated = 0;  // evaluated in this run
    bool complete = false;      // every point (of the shard, for a shard) has a result
    double seconds = 0.0;       // wall time of this run
};

// Runs the sweep. Throws InputError when the checkpoint exists without `resume`, belongs
// to another study or is damaged, or cannot be written.
SweepRun run_sweep(const Study& s, const std::vector<Params>& points, const SweepOptions& o);

// Point i of the study as a grid's point: with a polar axis, its label too.
GridPoint grid_point(const Study& s, std::size_t i, const Params& p, const nlohmann::ordered_json& result);

// The result grid of the points evaluated (grid.hpp): {"kite_version", "study", "points":
// [{"parameters", "polar"? (a polar axis's file), "status", "message"?, "metrics"}], "summary"}.
nlohmann::ordered_json grid_json(const Study& s, const std::vector<Params>& points, const SweepRun& run);
// One row per point: index, each varying parameter (the polar axis's among them, in its
// place), status, every metric, message.
std::string grid_csv(const Study& s, const std::vector<Params>& points, const SweepRun& run);

// The checkpoint path for an output file: OUTPUT.checkpoint.
std::string checkpoint_path(const std::string& output);

}  // namespace kite
