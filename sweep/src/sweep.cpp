#include "kite/sweep.hpp"

#include "engine.hpp"
#include "kite/version.hpp"

#include <cerrno>
#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <exception>
#include <mutex>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <fcntl.h>
#include <unistd.h>

namespace kite {

namespace {

using Json = nlohmann::ordered_json;

constexpr const char* kCheckpointTag = "kitepower sweep checkpoint";
// Version 2: warm-start chains, and the orbit seeds they need in the lines. Version 3:
// the model holds the arm at rest on a held flywheel (heavy loads now converge), so the
// points of an older checkpoint would not match the ones this version evaluates.
// Version 4: the orbit method's fallback march hands the orbit back to Newton's method,
// which changes the points that fell back (to the orbit tolerance, and a few statuses),
// and every point reports rhs_evaluations. Version 5: the header names the kite version
// that wrote it ("kite_version", first), and a checkpoint of another version is refused:
// its points might not be the ones this version evaluates. Version 6: the header names the
// shard the run evaluates ("shard": {"index", "count"}; 1 of 1 for a whole study).
constexpr int kCheckpointVersion = 6;

BatchItem evaluate_one(const Params& p, Method method, const OrbitSeed* warm, bool want_seed,
                       const Evaluator& evaluator) {
    BatchItem item;
    OrbitSeed seed;
    OrbitSeed* out = want_seed ? &seed : nullptr;
    static_cast<PointResult&>(item) = evaluate_guarded([&] {
        return evaluator ? evaluator(p, method, warm, out) : simulate(p, method, nullptr, warm, out);
    });
    if (item.code) item.seed = seed;  // an evaluation that threw hands on no orbit
    return item;
}

Json shard_object(const Shard& shard) {
    Json j;
    j["index"] = shard.index;
    j["count"] = shard.count;
    return j;
}

Json header_json(const Study& s, std::size_t n, const Shard& shard) {
    Json h;
    h["kite_version"] = kVersion;
    h["checkpoint"] = kCheckpointTag;
    h["version"] = kCheckpointVersion;
    h["points"] = n;
    h["shard"] = shard_object(shard);
    h["study"] = s.json;
    return h;
}

// Reading a checkpoint back: its header must be this study's, written by this version;
// each later line is one point's result, with its orbit seed when a successor needs it.
class CheckpointReader {
public:
    CheckpointReader(const std::string& path, const Study& s, const Shard& shard, std::vector<Json>& results,
                     std::vector<OrbitSeed>& seeds)
        : path_(path), study_(s), shard_(shard), results_(results), seeds_(seeds) {}

    // Returns the byte length of the valid part (a final line cut short by a kill is
    // dropped) and the number of points it held.
    std::pair<std::size_t, std::size_t> read() {
        std::ifstream in(path_, std::ios::binary);
        std::stringstream buf;
        buf << in.rdbuf();
        const std::string data = buf.str();
        std::size_t pos = 0, valid = 0;
        while (pos < data.size()) {
            const std::size_t nl = data.find('\n', pos);
            if (nl == std::string::npos) break;  // cut short by an interruption: drop it
            ++line_no_;
            Json j = parse(data.substr(pos, nl - pos));
            if (line_no_ == 1)
                check_header(j);
            else
                take_point(std::move(j));
            pos = nl + 1;
            valid = pos;
        }
        if (line_no_ == 0) valid = 0;  // not even a header: start the file again
        return {valid, count_};
    }

private:
    static constexpr const char* kAgain = "; delete it to start the sweep over";

    [[noreturn]] void damaged() const {
        throw InputError(path_ + ": line " + std::to_string(line_no_) + " of the checkpoint is damaged" + kAgain);
    }

    Json parse(const std::string& line) const {
        try {
            return Json::parse(line);
        } catch (const nlohmann::json::parse_error&) {
            damaged();
        }
    }

    void check_header(const Json& j) const {
        if (!j.is_object() || j.value("checkpoint", "") != kCheckpointTag)
            throw InputError(path_ + ": not a kitepower sweep checkpoint" + kAgain);
        const Json version = j.contains("version") ? j["version"] : Json();
        if (version != kCheckpointVersion)
            throw InputError(path_ + ": the checkpoint is of format version " + version.dump() + " (kite " +
                             j.value("kite_version", "before 0.2.0") + "); this kite (" + kVersion +
                             ") reads version " + std::to_string(kCheckpointVersion) +
                             " only, so it was written for a different study or version" + kAgain);
        if (j.value("kite_version", "") != kVersion || j.value("points", std::size_t{0}) != results_.size() ||
            j["study"] != study_.json)
            throw InputError(path_ + ": the checkpoint was written for a different study or version of " +
                             study_.source + kAgain);
        if (j["shard"] != shard_object(shard_))
            throw InputError(path_ + ": the checkpoint is of shard " + shard_text(j["shard"]) + ", not of " +
                             (shard_.whole() ? std::string("the whole study") : "shard " + shard_.text()) +
                             "; give the same --shard as the interrupted run" + kAgain);
    }

    static std::string shard_text(const Json& j) {
        if (!j.is_object() || !j.contains("index") || !j.contains("count")) return j.dump();
        if (j["count"] == 1) return "1/1 (the whole study)";
        return j["index"].dump() + "/" + j["count"].dump();
    }

    OrbitSeed seed_of(const Json& a) const {
        if (!a.is_array() || (a.size() != OrbitSeed::kSize && a.size() != OrbitSeed::kElasticSize)) damaged();
        std::vector<double> v(a.size());
        for (std::size_t k = 0; k < v.size(); ++k) {
            if (!a[k].is_number()) damaged();
            v[k] = a[k].get<double>();
        }
        try {
            return OrbitSeed::from_array(v);
        } catch (const std::invalid_argument&) {
            damaged();
        }
    }

    void take_point(Json j) {
        if (!j.is_object() || !j.contains("index") || !j["index"].is_number_unsigned() ||
            j["index"].get<std::size_t>() >= results_.size() || !j.contains("status") || !j["status"].is_string() ||
            !j.contains("metrics") || !j["metrics"].is_object())
            damaged();
        const auto i = j["index"].get<std::size_t>();
        j.erase("index");
        if (j.contains("seed")) {
            seeds_[i] = seed_of(j["seed"]);
            j.erase("seed");
        }
        if (results_[i].is_null()) ++count_;
        results_[i] = std::move(j);
    }

    const std::string& path_;
    const Study& study_;
    const Shard& shard_;
    std::vector<Json>& results_;
    std::vector<OrbitSeed>& seeds_;
    std::size_t line_no_ = 0, count_ = 0;
};

}  // namespace

namespace engine {

CheckpointWriter::CheckpointWriter(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    if (fd_ < 0) throw InputError(path + ": cannot write the checkpoint file (" + std::strerror(errno) + ")");
}

CheckpointWriter::~CheckpointWriter() {
    if (fd_ >= 0) ::close(fd_);
}

void CheckpointWriter::line(const std::string& text) {
    const std::string s = text + "\n";
    std::size_t off = 0;
    while (off < s.size()) {
        const ssize_t n = ::write(fd_, s.data() + off, s.size() - off);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw std::runtime_error(path_ + ": writing the checkpoint failed (" + std::strerror(errno) + ")");
        }
        off += static_cast<std::size_t>(n);
    }
}

std::unique_ptr<CheckpointWriter> open_checkpoint(const Study& s, const SweepOptions& o, SweepRun& run,
                                                  std::vector<OrbitSeed>& seeds) {
    if (o.checkpoint.empty()) return nullptr;
    const bool exists = ::access(o.checkpoint.c_str(), F_OK) == 0;
    if (exists && !o.resume)
        throw InputError(o.checkpoint + ": a checkpoint of an interrupted run is here; pass --resume to finish "
                         "it, or delete it to start over");
    std::size_t valid = 0;
    if (exists) {
        const auto [len, count] = CheckpointReader(o.checkpoint, s, o.shard, run.results, seeds).read();
        valid = len;
        run.resumed = count;
        if (::truncate(o.checkpoint.c_str(), static_cast<off_t>(valid)) != 0)
            throw InputError(o.checkpoint + ": cannot write the checkpoint file (" + std::strerror(errno) + ")");
    }
    auto ckpt = std::make_unique<CheckpointWriter>(o.checkpoint);
    if (valid == 0) ckpt->line(header_json(s, run.results.size(), o.shard).dump());
    return ckpt;
}

std::vector<Work> pending_work(const std::vector<ChainRange>& chains, const std::vector<Json>& results,
                               const std::vector<OrbitSeed>& seeds, bool warm) {
    std::vector<Work> out;
    for (const auto& c : chains) {
        std::size_t b = c.begin;
        while (b < c.end && !results[b].is_null()) ++b;
        if (b == c.end) continue;
        Work w{b, c.end, {}};
        // The orbits of the chain's points before b, back to the last one without an
        // orbit (as the uninterrupted run keeps them: evaluate_work).
        if (warm)
            for (std::size_t k = b; k > c.begin && w.seeds.size() < kPredictorSeeds && seeds[k - 1].valid(); --k)
                w.seeds.insert(w.seeds.begin(), seeds[k - 1]);
        out.push_back(w);
    }
    return out;
}

void evaluate_work(const std::vector<Params>& points, const std::vector<Work>& work, const EvaluateOptions& o,
                   const std::function<void(std::size_t, const BatchItem&)>& on_done) {
    std::mutex done_mutex;
    std::atomic<bool> failed{false};  // on_done threw: evaluate nothing more
    for_each_slot(work.size(), o.threads, [&](std::size_t k) {
        const Work& w = work[k];
        // The orbits of the chain's points before i, oldest first, and where they are
        // along it: a point without an orbit (it failed) restarts the history.
        std::vector<OrbitSeed> earlier = w.seeds;
        std::vector<double> at;
        const auto position = [&](std::size_t i) {
            return o.chain_axis ? points[i].*o.chain_axis : static_cast<double>(i);
        };
        for (std::size_t j = 0; j < earlier.size(); ++j) at.push_back(position(w.begin - earlier.size() + j));
        const auto keep = [&](std::size_t i, const OrbitSeed& s) {
            if (!s.valid()) {
                earlier.clear();
                at.clear();
                return;
            }
            if (earlier.size() == kPredictorSeeds) {
                earlier.erase(earlier.begin());
                at.erase(at.begin());
            }
            earlier.push_back(s);
            at.push_back(position(i));
        };
        for (std::size_t i = w.begin; i < w.end; ++i) {
            if ((o.cancel && o.cancel->load()) || failed.load()) break;
            if (o.skip && o.skip(i)) {
                keep(i, o.warm && o.seed_of ? o.seed_of(i) : OrbitSeed{});
                continue;
            }
            OrbitSeed seed;
            if (o.warm && !earlier.empty()) seed = predict_seed(earlier, at, position(i));
            const BatchItem item =
                evaluate_one(points[i], o.method, o.warm && seed.valid() ? &seed : nullptr, o.warm, o.evaluator);
            keep(i, item.seed);
            const std::lock_guard lock(done_mutex);
            try {
                on_done(i, item);
            } catch (...) {
                failed = true;
                throw;  // for_each_slot rethrows it once the other chains stop
            }
        }
    });
}

bool seed_needed(std::size_t i, std::size_t row, std::size_t chain) {
    const std::size_t r = i % row;
    return chain > 1 && r % chain != chain - 1 && r + 1 < row;
}

std::string point_line(std::size_t i, const BatchItem& item, bool with_seed) {
    Json line;
    line["index"] = i;
    const Json result = result_json(item);
    for (const auto& [k, v] : result.items()) line[k] = v;
    if (with_seed && item.seed.valid()) line["seed"] = item.seed.to_array();
    return line.dump();
}

Json line_result(const std::string& text, std::size_t& index) {
    Json back = Json::parse(text);
    index = back.at("index").get<std::size_t>();
    back.erase("index");
    back.erase("seed");
    return back;
}

}  // namespace engine

std::vector<ChainRange> chain_ranges(std::size_t n, const Chains& c) {
    const std::size_t row = std::max<std::size_t>(c.row, 1), len = std::max<std::size_t>(c.chain, 1);
    std::vector<ChainRange> out;
    for (std::size_t b = 0; b < n; b += row)
        for (std::size_t i = b; i < std::min(b + row, n); i += len) out.push_back({i, std::min({i + len, b + row, n})});
    return out;
}

std::vector<ChainRange> chain_ranges(const Study& s) { return chain_ranges(s.size(), Chains::of(s)); }

Shard parse_shard(const std::string& text, const std::string& source) {
    const auto bad = [&](const std::string& why) -> Shard {
        throw InputError(source + ": '" + text + "' " + why + "; expected K/N, shard K of N, 1 <= K <= N <= 100000 "
                         "(for a Slurm array: --shard $((SLURM_ARRAY_TASK_ID+1))/$SLURM_ARRAY_TASK_COUNT)");
    };
    const std::size_t slash = text.find('/');
    if (slash == std::string::npos) return bad("has no '/'");
    const auto whole = [&](const std::string& t, std::size_t& v) {
        if (t.empty() || t.size() > 6 || t.find_first_not_of("0123456789") != std::string::npos) return false;
        v = std::stoul(t);
        return true;
    };
    Shard s;
    if (!whole(text.substr(0, slash), s.index) || !whole(text.substr(slash + 1), s.count))
        return bad("is not two whole numbers");
    if (s.count < 1 || s.count > 100000 || s.index < 1 || s.index > s.count) return bad("is out of range");
    return s;
}

std::vector<std::size_t> chain_shards(const std::vector<ChainRange>& chains, std::size_t count) {
    std::vector<std::size_t> load(std::max<std::size_t>(count, 1), 0), out;
    out.reserve(chains.size());
    for (const auto& c : chains) {
        const auto k = static_cast<std::size_t>(std::min_element(load.begin(), load.end()) - load.begin());
        load[k] += c.size();
        out.push_back(k);
    }
    return out;
}

std::vector<ChainRange> shard_chains(const Study& s, const Shard& shard) {
    const auto all = chain_ranges(s);
    if (shard.whole()) return all;
    const auto owner = chain_shards(all, shard.count);
    std::vector<ChainRange> out;
    for (std::size_t k = 0; k < all.size(); ++k)
        if (owner[k] == shard.index - 1) out.push_back(all[k]);
    return out;
}

void evaluate_all(const std::vector<Params>& points, Method method, int threads,
                  const std::function<void(std::size_t, const BatchItem&)>& on_done,
                  const std::function<bool(std::size_t)>& skip, const std::atomic<bool>* cancel,
                  const Chains& chains) {
    std::vector<engine::Work> work;
    for (const auto& c : chain_ranges(points.size(), chains)) work.push_back({c.begin, c.end, {}});
    engine::EvaluateOptions eo;
    eo.method = method;
    eo.threads = threads;
    eo.warm = chains.chain > 1;
    eo.chain_axis = chains.axis;
    eo.cancel = cancel;
    eo.skip = skip;
    eo.seed_of = chains.seed_of;
    engine::evaluate_work(points, work, eo, on_done);
}

SweepRun run_sweep(const Study& s, const std::vector<Params>& points, const SweepOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    SweepRun run;
    run.results.assign(points.size(), Json());

    std::vector<OrbitSeed> seeds(points.size());  // of the points done in an earlier run
    const Chains chains = Chains::of(s);
    const std::unique_ptr<engine::CheckpointWriter> ckpt = engine::open_checkpoint(s, o, run, seeds);
    const std::vector<ChainRange> mine = shard_chains(s, o.shard);
    std::size_t total = 0, done = 0;
    for (const auto& c : mine) {
        total += c.size();
        for (std::size_t i = c.begin; i < c.end; ++i) done += run.results[i].is_null() ? 0 : 1;
    }

    engine::EvaluateOptions eo;
    eo.method = s.method;
    eo.threads = o.threads;
    eo.warm = chains.chain > 1;
    eo.chain_axis = chains.axis;
    eo.evaluator = o.evaluator;
    eo.cancel = o.cancel;
    eo.skip = [&](std::size_t i) { return !run.results[i].is_null(); };
    eo.seed_of = [&seeds](std::size_t i) { return seeds[i]; };
    const auto work = engine::pending_work(mine, run.results, seeds, eo.warm);

    if (o.progress) o.progress(done, total);
    engine::evaluate_work(points, work, eo, [&](std::size_t i, const BatchItem& item) {
        const std::string text = engine::point_line(i, item, ckpt && engine::seed_needed(i, chains.row, chains.chain));
        if (ckpt) ckpt->line(text);
        // The grid takes the line as read back, exactly as a resumed run would.
        std::size_t index = 0;
        run.results[i] = engine::line_result(text, index);
        ++run.evaluated;
        ++done;
        if (o.progress) o.progress(done, total);
    });

    run.complete = done == total;
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return run;
}

namespace {

std::vector<GridPoint> grid_points(const Study& s, const std::vector<Params>& points, const SweepRun& run) {
    std::vector<GridPoint> out;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (!run.results[i].is_null()) out.push_back(grid_point(s, i, points[i], run.results[i]));
    return out;
}

}  // namespace

GridPoint grid_point(const Study& s, std::size_t i, const Params& p, const Json& result) {
    GridPoint g(i, p, result);
    if (s.polar_axis()) g.polar = s.polar_label(i);
    return g;
}

Json grid_json(const Study& s, const std::vector<Params>& points, const SweepRun& run) {
    return grid_json(s.json, grid_points(s, points, run), points.size(), run.seconds);
}

std::string grid_csv(const Study& s, const std::vector<Params>& points, const SweepRun& run) {
    return grid_csv(s.columns(), grid_points(s, points, run));
}

std::string checkpoint_path(const std::string& output) { return output + ".checkpoint"; }

}  // namespace kite
