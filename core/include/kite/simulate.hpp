// One evaluation of a design: integrate the model with located events and report the
// cycle metrics of MODEL.md section 6 with an honest status.
#pragma once

#include "kite/params.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kite {

enum class Method {
    paper,      // RK4 at dt, discard t_discard, average paper_cycles whole cycles (the paper's procedure)
    converged,  // RK4 at dt until the periodic orbit converges to orbit_rtol, then report its cycle
};
std::string_view method_name(Method m);
// nullopt for an unknown name.
std::optional<Method> parse_method(std::string_view name);

enum class Status {
    converged,          // converged method: the periodic orbit met orbit_rtol
    completed,          // paper method: the procedure ran to its end (no convergence claim)
    not_converged,      // t_max reached first
    no_oscillation,     // the arm came to rest, or reached no new minimum for kNoOscillationSeconds
    kite_out_of_range,  // tether angle left (0, 180) deg: the kite reached the ground
    arm_out_of_range,   // arm angle reached +-90 deg: past vertical
    non_finite,         // the state became NaN or infinite (keep last: the help text lists up to it)
};
std::string_view status_name(Status s);
// True for the statuses whose metrics describe a valid result (converged, completed).
bool is_success(Status s);

// The arm must reach a new minimum within this many simulated seconds, or the run ends
// with status no_oscillation.
inline constexpr double kNoOscillationSeconds = 200.0;

// Named metrics in a fixed order; a metric that was not computed is absent.
class Metrics {
public:
    void set(std::string_view name, double value);
    std::optional<double> get(std::string_view name) const;
    const std::vector<std::pair<std::string, double>>& items() const { return items_; }
    nlohmann::ordered_json to_json() const;

private:
    std::vector<std::pair<std::string, double>> items_;
};

// The metric names a successful evaluation reports, in output order.
const std::vector<std::string_view>& metric_names();

// One row of a time trace (Figs. 3-5). Angles in radians here; the CSV writer converts.
struct TraceRow {
    double t, theta, omega, omegaG, omegaF, phi, V2A, Ft, alpha, alpha_eff, gamma, beta;
    double VK, VR, CL, CD, PK, PLOAD, x, z;
    bool engaged;
};

struct Result {
    Status status = Status::not_converged;
    std::string message;  // what happened, for a person; empty when nothing to add
    Metrics metrics;
};

// Runs one evaluation. `p` must have passed finalize(). If `trace` is given, the rows of
// the reported cycles (one orbit for `converged`, paper_cycles for `paper`) are appended.
Result simulate(const Params& p, Method method, std::vector<TraceRow>* trace = nullptr);

// Writes the trace as CSV with a header naming each column and its unit (angles in deg).
void write_trace_csv(std::ostream& out, const std::vector<TraceRow>& rows);

}  // namespace kite
