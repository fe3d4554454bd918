// Evaluates the paper's baseline design with the installed core and prints its power as
// the kite program's JSON prints it; lists one study point with the sweep library and
// checks the optimisation layer links.
#include <kite/optimize.hpp>
#include <kite/params.hpp>
#include <kite/simulate.hpp>
#include <kite/study.hpp>

#include <iostream>

int main() {
    kite::Params p;
    kite::finalize(p);
    const kite::Result r = kite::simulate(p, kite::Method::orbit);
    const auto power = r.metrics.get("power_W");
    if (!kite::is_success(r.status) || !power) {
        std::cerr << "baseline: " << kite::status_name(r.status) << '\n';
        return 1;
    }
    const auto study = kite::parse_study(
        nlohmann::ordered_json::parse(R"({"name": "one", "axes": [{"parameter": "V0", "values": [6]}]})"), "consumer");
    if (kite::expand(study).size() != 1 || kite::opt::objective_names().empty()) return 1;
    std::cout << r.metrics.to_json()["power_W"].dump() << '\n';
    return 0;
}
