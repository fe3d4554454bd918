#include "kite/mpi.hpp"

#include "engine.hpp"

#include <chrono>
#include <cstdlib>
#include <string>

#if KITE_HAVE_MPI
#include <mpi.h>

#include <algorithm>
#include <charconv>
#include <deque>
#include <string_view>
#include <mutex>
#include <thread>

#include <time.h>
#endif

namespace kite {

bool built_with_mpi() { return KITE_HAVE_MPI != 0; }

bool launched_by_mpi() {
    for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_RANK"})
        if (std::getenv(v)) return true;
    return false;
}

#if !KITE_HAVE_MPI

MpiSession::MpiSession() = default;
MpiSession::~MpiSession() = default;

SweepRun run_sweep_mpi(const MpiSession&, const Study& s, const std::vector<Params>& points, const SweepOptions& o,
                       MpiStats*) {
    return run_sweep(s, points, o);
}

#else

namespace {

using Json = nlohmann::ordered_json;
using Clock = std::chrono::steady_clock;

constexpr int kTagRequest = 1;  // worker -> coordinator: {"threads", "final"?} then result lines
constexpr int kTagWork = 2;     // coordinator -> worker: {"work": [[begin, end, seed...], ...]} or {"stop": true}

[[noreturn]] void mpi_failed(int code, const std::string& what) {
    char text[MPI_MAX_ERROR_STRING];
    int len = 0;
    MPI_Error_string(code, text, &len);
    throw std::runtime_error("MPI: " + what + " failed: " + std::string(text, static_cast<std::size_t>(len)));
}

void check(int code, const char* what) {
    if (code != MPI_SUCCESS) mpi_failed(code, what);
}

void send_text(const std::string& text, int dest, int tag) {
    check(MPI_Send(text.data(), static_cast<int>(text.size()), MPI_CHAR, dest, tag, MPI_COMM_WORLD), "MPI_Send");
}

// A message of `tag` from `source` (MPI_ANY_SOURCE: any), if one is waiting.
bool try_receive(int source, int tag, std::string& text, int& from) {
    int flag = 0;
    MPI_Status st;
    check(MPI_Iprobe(source, tag, MPI_COMM_WORLD, &flag, &st), "MPI_Iprobe");
    if (!flag) return false;
    int count = 0;
    check(MPI_Get_count(&st, MPI_CHAR, &count), "MPI_Get_count");
    text.assign(static_cast<std::size_t>(count), '\0');
    check(MPI_Recv(text.data(), count, MPI_CHAR, st.MPI_SOURCE, tag, MPI_COMM_WORLD, MPI_STATUS_IGNORE), "MPI_Recv");
    from = st.MPI_SOURCE;
    return true;
}

// Waits for a message without spinning a core (Open MPI's blocking receive polls).
std::string receive(int source, int tag) {
    std::string text;
    int from = 0;
    while (!try_receive(source, tag, text, from)) std::this_thread::sleep_for(std::chrono::microseconds(200));
    return text;
}

Json work_json(const std::vector<engine::Work>& batch) {
    Json list = Json::array();
    for (const auto& w : batch) {
        Json item = Json::array({w.begin, w.end});
        for (const OrbitSeed& seed : w.seeds) item.push_back(seed.to_array());
        list.push_back(item);
    }
    Json j;
    j["work"] = list;
    return j;
}

std::vector<engine::Work> work_of(const Json& j) {
    std::vector<engine::Work> out;
    for (const auto& item : j.at("work")) {
        engine::Work w{item.at(0).get<std::size_t>(), item.at(1).get<std::size_t>(), {}};
        for (std::size_t s = 2; s < item.size(); ++s) {
            const auto v = item.at(s).get<std::vector<double>>();
            w.seeds.push_back(OrbitSeed::from_array(v));
        }
        out.push_back(w);
    }
    return out;
}

const std::string kStop = R"({"stop":true})";

// The CPU time of the calling thread: the coordinator's own cost, whatever else runs.
double thread_seconds() {
    timespec ts{};
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// A rank other than 0: asks for chains, evaluates them, sends back their lines.
void worker(const Study& s, const std::vector<Params>& points, const SweepOptions& o) {
    const Chains chains = Chains::of(s);
    engine::EvaluateOptions eo;
    eo.method = s.method;
    eo.threads = o.threads;
    eo.warm = chains.chain > 1;
    eo.chain_axis = chains.axis;
    eo.evaluator = o.evaluator;
    eo.cancel = o.cancel;
    Json head;
    head["threads"] = worker_threads(o.threads);
    std::string lines;
    for (;;) {
        const bool final = o.cancel && o.cancel->load();
        head["final"] = final;
        send_text(head.dump() + "\n" + lines, 0, kTagRequest);
        lines.clear();
        if (final) return;
        const Json reply = Json::parse(receive(0, kTagWork));
        if (reply.contains("stop")) return;
        engine::evaluate_work(points, work_of(reply), eo, [&](std::size_t i, const BatchItem& item) {
            lines += engine::point_line(i, item, engine::seed_needed(i, chains.row, chains.chain)) + "\n";
        });
    }
}

// Rank 0.
class Coordinator {
public:
    Coordinator(const MpiSession& mpi, const Study& s, const std::vector<Params>& points, const SweepOptions& o)
        : mpi_(mpi), s_(s), points_(points), o_(o), chains_(Chains::of(s)) {}

    SweepRun run(MpiStats* stats) {
        const auto t0 = Clock::now();
        run_.results.assign(points_.size(), Json());
        lines_.assign(points_.size(), std::string());
        std::vector<OrbitSeed> seeds(points_.size());
        try {
            ckpt_ = engine::open_checkpoint(s_, o_, run_, seeds);
        } catch (...) {
            stop_all();
            throw;
        }
        const auto mine = shard_chains(s_, o_.shard);
        for (const auto& c : mine) {
            total_ += c.size();
            for (std::size_t i = c.begin; i < c.end; ++i) done_ += run_.results[i].is_null() ? 0 : 1;
        }
        const auto work = engine::pending_work(mine, run_.results, seeds, chains_.chain > 1);
        pending_.assign(work.begin(), work.end());
        stats_.ranks = mpi_.size();
        stats_.points.assign(static_cast<std::size_t>(mpi_.size()), 0);
        if (o_.progress) o_.progress(done_, total_);

        std::thread local([this] { evaluate_locally(); });
        try {
            serve();
        } catch (...) {
            cancel_local_ = true;
            local.join();
            throw;
        }
        local.join();
        drain_local();
        parse_lines();
        run_.complete = done_ == total_;
        run_.seconds = std::chrono::duration<double>(Clock::now() - t0).count();
        if (stats) *stats = stats_;
        return run_;
    }

private:
    bool cancelled() const { return o_.cancel && o_.cancel->load(); }

    // Tells every other rank to stop, at its first request (before any work is handed out).
    void stop_all() {
        for (int r = 1; r < mpi_.size(); ++r) {
            receive(r, kTagRequest);
            send_text(kStop, r, kTagWork);
        }
    }

    // Up to `want` chains, fewer towards the end so the ranks finish together.
    std::vector<engine::Work> take_batch(std::size_t want) {
        const std::lock_guard lock(mutex_);
        std::vector<engine::Work> out;
        if (cancelled()) return out;
        const std::size_t share = std::max<std::size_t>(1, pending_.size() / (2 * static_cast<std::size_t>(mpi_.size())));
        const std::size_t n = std::min({want, share, pending_.size()});
        for (std::size_t k = 0; k < n; ++k) {
            out.push_back(pending_.front());
            pending_.pop_front();
        }
        return out;
    }

    // Rank 0's own share, on a thread of its own (the main thread serves the other ranks).
    void evaluate_locally() {
        engine::EvaluateOptions eo;
        eo.method = s_.method;
        eo.threads = o_.threads;
        eo.warm = chains_.chain > 1;
        eo.chain_axis = chains_.axis;
        eo.evaluator = o_.evaluator;
        eo.cancel = &cancel_local_;
        const std::size_t want = 2 * static_cast<std::size_t>(worker_threads(o_.threads));
        try {
            for (;;) {
                if (cancelled()) cancel_local_ = true;
                const auto batch = take_batch(want);
                if (batch.empty() || cancel_local_) break;
                engine::evaluate_work(points_, batch, eo, [&](std::size_t i, const BatchItem& item) {
                    std::string line = engine::point_line(i, item, engine::seed_needed(i, chains_.row, chains_.chain));
                    const std::lock_guard lock(mutex_);
                    inbox_.push_back(std::move(line));
                    if (cancelled()) cancel_local_ = true;
                });
            }
        } catch (...) {
            const std::lock_guard lock(mutex_);
            local_error_ = std::current_exception();
        }
        local_done_ = true;
    }

    // A finished point's line: into the checkpoint at once, into the results at the end
    // (parsing it here would make the coordinator's main thread the bottleneck).
    void take(std::string_view line, int rank) {
        constexpr std::string_view kHead = R"({"index":)";
        if (line.substr(0, kHead.size()) != kHead) return;
        std::size_t i = 0;
        const char* at = line.data() + kHead.size();
        if (std::from_chars(at, line.data() + line.size(), i).ec != std::errc{} || i >= lines_.size() ||
            !run_.results[i].is_null() || !lines_[i].empty())
            return;
        if (ckpt_) unwritten_.append(line).push_back('\n');
        lines_[i] = line;
        ++run_.evaluated;
        ++done_;
        ++stats_.points[static_cast<std::size_t>(rank)];
        if (o_.progress) o_.progress(done_, total_);
    }

    // The lines taken since the last flush, in one write: a kill during it leaves whole
    // lines and at most one cut short at the end, which resuming drops.
    void flush() {
        if (!ckpt_ || unwritten_.empty()) return;
        unwritten_.pop_back();  // line() adds the last newline
        ckpt_->line(unwritten_);
        unwritten_.clear();
    }

    // The results of this run's lines, as a single process takes them (on every thread).
    void parse_lines() {
        for_each_slot(lines_.size(), o_.threads, [this](std::size_t i) {
            if (lines_[i].empty()) return;
            std::size_t index = 0;
            run_.results[i] = engine::line_result(lines_[i], index);
            std::string().swap(lines_[i]);
        });
    }

    bool drain_local() {
        std::vector<std::string> lines;
        {
            const std::lock_guard lock(mutex_);
            lines.swap(inbox_);
            if (local_error_) std::rethrow_exception(local_error_);
        }
        for (const auto& l : lines) take(l, 0);
        flush();
        return !lines.empty();
    }

    void serve() {
        std::vector<bool> stopped(static_cast<std::size_t>(mpi_.size()), false);
        int running = mpi_.size() - 1;
        std::string text;
        int from = 0;
        Clock::time_point cancel_at{};
        while (running > 0 || !local_done_) {
            bool busy = false;
            const double t = thread_seconds();
            if (try_receive(MPI_ANY_SOURCE, kTagRequest, text, from)) {
                busy = true;
                ++stats_.messages;
                const std::size_t nl = text.find('\n');
                const Json head = Json::parse(text.substr(0, nl));
                const std::string_view all(text);
                for (std::size_t at = nl + 1; at < all.size();) {
                    const std::size_t end = std::min(all.find('\n', at), all.size());
                    take(all.substr(at, end - at), from);
                    at = end + 1;
                }
                flush();
                if (head.value("final", false)) {
                    stopped[static_cast<std::size_t>(from)] = true;
                    --running;
                } else {
                    const auto batch = take_batch(2 * head.value("threads", std::size_t{1}));
                    if (batch.empty()) {
                        send_text(kStop, from, kTagWork);
                        stopped[static_cast<std::size_t>(from)] = true;
                        --running;
                    } else {
                        send_text(work_json(batch).dump(), from, kTagWork);
                    }
                }
            }
            busy = drain_local() || busy;
            if (busy) stats_.busy_seconds += thread_seconds() - t;
            if (cancelled()) {
                // Every rank got the signal too (mpirun passes it on): wait a little for
                // their last points, then stop without them. Within half a second: mpirun
                // follows its SIGTERM with a SIGKILL one second later (Open MPI 4.1), and
                // when a rank died the others may never answer.
                if (cancel_at == Clock::time_point{}) cancel_at = Clock::now();
                if (Clock::now() - cancel_at > std::chrono::milliseconds(100)) break;
            }
            if (!busy) std::this_thread::sleep_for(std::chrono::microseconds(200));
        }
    }

    const MpiSession& mpi_;
    const Study& s_;
    const std::vector<Params>& points_;
    const SweepOptions& o_;
    const Chains chains_;
    SweepRun run_;
    std::unique_ptr<engine::CheckpointWriter> ckpt_;
    std::vector<std::string> lines_;  // this run's line of each point taken
    std::string unwritten_;
    std::size_t total_ = 0, done_ = 0;
    std::mutex mutex_;  // guards pending_, inbox_ and local_error_
    std::deque<engine::Work> pending_;
    std::vector<std::string> inbox_;
    std::exception_ptr local_error_;
    std::atomic<bool> cancel_local_{false}, local_done_{false};
    MpiStats stats_;
};

}  // namespace

MpiSession::MpiSession() {
    if (!launched_by_mpi()) return;
    int provided = 0;
    MPI_Init_thread(nullptr, nullptr, MPI_THREAD_FUNNELED, &provided);
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
    MPI_Comm_size(MPI_COMM_WORLD, &size_);
    active_ = true;
}

MpiSession::~MpiSession() {
    if (active_) MPI_Finalize();
}

SweepRun run_sweep_mpi(const MpiSession& mpi, const Study& s, const std::vector<Params>& points,
                       const SweepOptions& o, MpiStats* stats) {
    if (!mpi.active()) return run_sweep(s, points, o);
    if (mpi.rank() != 0) {
        worker(s, points, o);
        return {};
    }
    return Coordinator(mpi, s, points, o).run(stats);
}

#endif

}  // namespace kite
