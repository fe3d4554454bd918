// Sweeps interrupted by real signals (SIGKILL at a random moment, SIGINT, SIGTERM), then
// resumed: nothing is lost and the grid is the uninterrupted one.
#include "support.hpp"

#include "kite/sweep.hpp"

#include <catch2/catch.hpp>

#include <chrono>
#include <cmath>
#include <csignal>
#include <map>
#include <random>
#include <thread>

#include <fcntl.h>
#include <spawn.h>

extern char** environ;

using namespace kite_test;
using Json = nlohmann::ordered_json;

namespace {

pid_t spawn(const std::vector<std::string>& args) {
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 2, (args.back() + ".stderr").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    pid_t pid = -1;
    const int rc = posix_spawn(&pid, argv[0], &fa, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&fa);
    REQUIRE(rc == 0);
    return pid;
}

int wait_status(pid_t pid, bool& signaled, int& sig) {
    int raw = 0;
    ::waitpid(pid, &raw, 0);
    signaled = WIFSIGNALED(raw);
    sig = signaled ? WTERMSIG(raw) : 0;
    return WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
}


int count_lines(const fs::path& p) { return fs::exists(p) ? lines(slurp(p)) : 0; }

// The paper method keeps each point short; the interruption is what is tested here.
// 40 points; 20 under the sanitizers, where each point is several times slower and
// 20 still leave many points on either side of any interruption.
const char* kStudy = kSanitized
    ? R"({"name": "kill", "method": "paper", "axes": [{"parameter": "V0", "values": [5.5, 7]},
    {"parameter": "WLOAD", "range": {"from": 50, "to": 140, "count": 10}}]})"
    : R"({"name": "kill", "method": "paper", "axes": [{"parameter": "V0", "values": [5.5, 6, 6.5, 7]},
    {"parameter": "WLOAD", "range": {"from": 50, "to": 140, "count": 10}}]})";

}  // namespace

TEST_CASE("A sweep killed with SIGKILL at a random moment, then resumed, gives the uninterrupted grid") {
    const auto d = scratch("sigkill");
    std::ofstream(d / "s.json") << kStudy;
    const std::string exe = KITE_EXE, study = (d / "s.json").string();

    const auto t0 = std::chrono::steady_clock::now();
    const std::string whole = (d / "whole.json").string();
    bool sg = false;
    int sig = 0;
    REQUIRE(wait_status(spawn({exe, "sweep", study, "--quiet", "--threads", "2", "--output", whole}), sg, sig) == 0);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

    std::mt19937_64 rng(7);
    std::uniform_real_distribution<double> when(0.15, 0.85);
    int interrupted = 0;
    for (int trial = 0; trial < 3; ++trial) {
        const std::string out = (d / ("run" + std::to_string(trial) + ".json")).string();
        const pid_t pid = spawn({exe, "sweep", study, "--quiet", "--threads", "2", "--output", out});
        std::this_thread::sleep_for(std::chrono::duration<double>(when(rng) * seconds));
        ::kill(pid, SIGKILL);
        wait_status(pid, sg, sig);
        const bool was_killed = sg && sig == SIGKILL && fs::exists(out + ".checkpoint");
        interrupted += was_killed;
        INFO("trial " << trial << ": killed " << was_killed << ", checkpoint lines " << count_lines(out + ".checkpoint"));
        if (was_killed) CHECK_FALSE(fs::exists(out));
        REQUIRE(wait_status(spawn({exe, "sweep", study, "--quiet", "--resume", "--output", out}), sg, sig) == 0);
        CHECK(without_seconds(slurp(out)) == without_seconds(slurp(whole)));
        CHECK(slurp(d / ("run" + std::to_string(trial) + ".csv")) == slurp(d / "whole.csv"));
        CHECK_FALSE(fs::exists(out + ".checkpoint"));
    }
    CHECK(interrupted >= 1);
    for (const auto& e : fs::directory_iterator(d)) CHECK(e.path().string().find(".tmp.") == std::string::npos);
}

TEST_CASE("SIGINT and SIGTERM stop a sweep cleanly with its checkpoint and a message on how to resume") {
    const auto d = scratch("sigterm");
    std::ofstream(d / "s.json") << kStudy;
    const std::string exe = KITE_EXE, study = (d / "s.json").string();
    const std::string whole = (d / "whole.json").string();
    bool sg = false;
    int sig = 0;
    REQUIRE(wait_status(spawn({exe, "sweep", study, "--quiet", "--output", whole}), sg, sig) == 0);
    for (const int s : {SIGINT, SIGTERM}) {
        const std::string out = (d / (std::to_string(s) + ".json")).string();
        const pid_t pid = spawn({exe, "sweep", study, "--threads", "1", "--output", out});
        // Wait for the header and two points in the checkpoint, then signal.
        for (int i = 0; i < 2000 && count_lines(out + ".checkpoint") < 3; ++i)
            std::this_thread::sleep_for(std::chrono::milliseconds(5));
        ::kill(pid, s);
        const int status = wait_status(pid, sg, sig);
        INFO("signal " << s);
        CHECK_FALSE(sg);
        CHECK(status == 128 + s);
        const std::string err = slurp(out + ".stderr");
        CHECK_THAT(err, Catch::Contains(s == SIGINT ? "SIGINT" : "SIGTERM") && Catch::Contains("--resume") &&
                            Catch::Contains(".checkpoint"));
        CHECK(count_lines(out + ".checkpoint") >= 3);
        CHECK_FALSE(fs::exists(out));
        REQUIRE(wait_status(spawn({exe, "sweep", study, "--quiet", "--resume", "--output", out}), sg, sig) == 0);
        CHECK(without_seconds(slurp(out)) == without_seconds(slurp(whole)));
    }
}
