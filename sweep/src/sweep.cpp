#include "kite/sweep.hpp"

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
// its points might not be the ones this version evaluates.
constexpr int kCheckpointVersion = 5;

BatchItem evaluate_one(const Params& p, Method method, const OrbitSeed* warm, bool want_seed) {
    BatchItem item;
    OrbitSeed seed;
    static_cast<PointResult&>(item) =
        evaluate_guarded([&] { return simulate(p, method, nullptr, warm, want_seed ? &seed : nullptr); });
    if (item.code) item.seed = seed;  // an evaluation that threw hands on no orbit
    return item;
}

// Appends whole lines to the checkpoint: one write() per line, so a kill leaves at most
// one partial line at the end, which resuming drops.
class CheckpointWriter {
public:
    explicit CheckpointWriter(const std::string& path) : path_(path) {
        fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
        if (fd_ < 0) throw InputError(path + ": cannot write the checkpoint file (" + std::strerror(errno) + ")");
    }
    ~CheckpointWriter() {
        if (fd_ >= 0) ::close(fd_);
    }
    CheckpointWriter(const CheckpointWriter&) = delete;
    CheckpointWriter& operator=(const CheckpointWriter&) = delete;

    void line(const std::string& text) {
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

private:
    std::string path_;
    int fd_ = -1;
};

Json header_json(const Study& s, std::size_t n) {
    Json h;
    h["kite_version"] = kVersion;
    h["checkpoint"] = kCheckpointTag;
    h["version"] = kCheckpointVersion;
    h["points"] = n;
    h["study"] = s.json;
    return h;
}

// Reading a checkpoint back: its header must be this study's, written by this version;
// each later line is one point's result, with its orbit seed when a successor needs it.
class CheckpointReader {
public:
    CheckpointReader(const std::string& path, const Study& s, std::vector<Json>& results,
                     std::vector<OrbitSeed>& seeds)
        : path_(path), study_(s), results_(results), seeds_(seeds) {}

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
        if (j.value("version", 0) != kCheckpointVersion || j.value("kite_version", "") != kVersion ||
            j.value("points", std::size_t{0}) != results_.size() || j["study"] != study_.json)
            throw InputError(path_ + ": the checkpoint was written for a different study or version of " +
                             study_.source + kAgain);
    }

    OrbitSeed seed_of(const Json& a) const {
        std::array<double, OrbitSeed::kSize> v{};
        if (!a.is_array() || a.size() != v.size()) damaged();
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
    std::vector<Json>& results_;
    std::vector<OrbitSeed>& seeds_;
    std::size_t line_no_ = 0, count_ = 0;
};

// The chains as [begin, end) ranges of point indices, in point order.
std::vector<std::pair<std::size_t, std::size_t>> chain_ranges(std::size_t n, const Chains& c) {
    const std::size_t row = std::max<std::size_t>(c.row, 1), len = std::max<std::size_t>(c.chain, 1);
    std::vector<std::pair<std::size_t, std::size_t>> out;
    for (std::size_t b = 0; b < n; b += row)
        for (std::size_t i = b; i < std::min(b + row, n); i += len) out.emplace_back(i, std::min({i + len, b + row, n}));
    return out;
}

}  // namespace

void evaluate_all(const std::vector<Params>& points, Method method, int threads,
                  const std::function<void(std::size_t, const BatchItem&)>& on_done,
                  const std::function<bool(std::size_t)>& skip, const std::atomic<bool>* cancel,
                  const Chains& chains) {
    const auto ranges = chain_ranges(points.size(), chains);
    const bool warm = chains.chain > 1;
    std::mutex done_mutex;
    std::atomic<bool> failed{false};  // on_done threw: evaluate nothing more
    for_each_slot(ranges.size(), threads, [&](std::size_t k) {
        const auto [begin, end] = ranges[k];
        OrbitSeed seed;  // the orbit of the chain's previous point, if it converged
        for (std::size_t i = begin; i < end; ++i) {
            if ((cancel && cancel->load()) || failed.load()) break;
            if (skip && skip(i)) {
                seed = warm && chains.seed_of ? chains.seed_of(i) : OrbitSeed{};
                continue;
            }
            const BatchItem item = evaluate_one(points[i], method, warm && seed.valid() ? &seed : nullptr, warm);
            seed = item.seed;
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

namespace {

// Opens the checkpoint (none without o.checkpoint): a new one gets its header; with
// `resume` an existing one is read back into `run` and `seeds` and cut to its valid part.
std::unique_ptr<CheckpointWriter> open_checkpoint(const Study& s, const SweepOptions& o, SweepRun& run,
                                                  std::vector<OrbitSeed>& seeds) {
    if (o.checkpoint.empty()) return nullptr;
    const bool exists = ::access(o.checkpoint.c_str(), F_OK) == 0;
    if (exists && !o.resume)
        throw InputError(o.checkpoint + ": a checkpoint of an interrupted run is here; pass --resume to finish "
                         "it, or delete it to start over");
    std::size_t valid = 0;
    if (exists) {
        const auto [len, count] = CheckpointReader(o.checkpoint, s, run.results, seeds).read();
        valid = len;
        run.resumed = count;
        if (::truncate(o.checkpoint.c_str(), static_cast<off_t>(valid)) != 0)
            throw InputError(o.checkpoint + ": cannot write the checkpoint file (" + std::strerror(errno) + ")");
    }
    auto ckpt = std::make_unique<CheckpointWriter>(o.checkpoint);
    if (valid == 0) ckpt->line(header_json(s, run.results.size()).dump());
    return ckpt;
}

}  // namespace

SweepRun run_sweep(const Study& s, const std::vector<Params>& points, const SweepOptions& o) {
    const auto t0 = std::chrono::steady_clock::now();
    SweepRun run;
    run.results.assign(points.size(), Json());

    std::vector<OrbitSeed> seeds(points.size());  // of the points done in an earlier run
    Chains chains = Chains::of(s);
    const std::unique_ptr<CheckpointWriter> ckpt = open_checkpoint(s, o, run, seeds);

    chains.seed_of = [&seeds](std::size_t i) { return seeds[i]; };
    // Whether a later point of i's chain starts from i's orbit: then its seed goes into
    // the checkpoint, for a resumed run.
    const std::size_t row = chains.row, len = chains.chain;
    const auto seeds_next = [row, len](std::size_t i) {
        const std::size_t r = i % row;
        return len > 1 && r % len != len - 1 && r + 1 < row;
    };

    std::size_t done = run.resumed;
    if (o.progress) o.progress(done, points.size());
    evaluate_all(
        points, s.method, o.threads,
        [&](std::size_t i, const BatchItem& item) {
            Json line;
            line["index"] = i;
            const Json result = result_json(item);
            for (const auto& [k, v] : result.items()) line[k] = v;
            if (ckpt && item.seed.valid() && seeds_next(i)) line["seed"] = item.seed.to_array();
            const std::string text = line.dump();
            if (ckpt) ckpt->line(text);
            // The grid takes the line as read back, exactly as a resumed run would.
            Json back = Json::parse(text);
            back.erase("index");
            back.erase("seed");
            run.results[i] = std::move(back);
            ++run.evaluated;
            ++done;
            if (o.progress) o.progress(done, points.size());
        },
        [&](std::size_t i) { return !run.results[i].is_null(); }, o.cancel, chains);

    run.complete = done == points.size();
    run.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return run;
}

namespace {

std::vector<GridPoint> grid_points(const std::vector<Params>& points, const SweepRun& run) {
    std::vector<GridPoint> out;
    for (std::size_t i = 0; i < points.size(); ++i)
        if (!run.results[i].is_null()) out.push_back({i, points[i], run.results[i]});
    return out;
}

}  // namespace

Json grid_json(const Study& s, const std::vector<Params>& points, const SweepRun& run) {
    return grid_json(s.json, grid_points(points, run), points.size(), run.seconds);
}

std::string grid_csv(const Study& s, const std::vector<Params>& points, const SweepRun& run) {
    return grid_csv(s.varying(), grid_points(points, run));
}

std::string checkpoint_path(const std::string& output) { return output + ".checkpoint"; }

}  // namespace kite
