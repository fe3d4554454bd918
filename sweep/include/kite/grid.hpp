// The result grid, the one output format of a batch of designs: a sweep's points, and the
// best design of each step of an optimisation (`kite optimize --grid`). JSON and CSV.
//
//   {"kite_version", "study", "points": [{"parameters", "polar"?, "status", "message"?, "metrics"}],
//    "summary": {"points", "converged", "failed", "seconds"}}
// ("polar": a study with a polar axis, the point's polar file as the study writes it).
// CSV: index, each varying parameter, status, every metric (empty when absent; the metrics
// of metric_names(), then any other the points carry), message.
#pragma once

#include "kite/batch.hpp"
#include "kite/params.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace kite {

// One point of a grid: its parameters and its result {"status", "message"?, "metrics"}.
struct GridPoint {
    GridPoint() = default;
    GridPoint(std::size_t i, Params p, nlohmann::ordered_json r, std::optional<nlohmann::ordered_json> polar_file = {})
        : index(i), params(std::move(p)), result(std::move(r)), polar(std::move(polar_file)) {}
    std::size_t index = 0;  // the point's number in its study (the CSV's first column)
    Params params;
    nlohmann::ordered_json result;
    // With a polar axis: the point's value on it as the study writes it (a path, or null
    // for the built-in laws); the grid's "polar" and the CSV's polar column.
    std::optional<nlohmann::ordered_json> polar;
};

// {"status", "message"? (when not empty), "metrics"}.
nlohmann::ordered_json result_json(const PointResult& r);
// True for the name of a status that is a valid result (converged, completed, recovered).
bool is_success_name(const std::string& status);

// The grid document; `total` is the number of points the study has, `seconds` its time.
nlohmann::ordered_json grid_json(const nlohmann::ordered_json& study, const std::vector<GridPoint>& points,
                                 std::size_t total, double seconds);
// The same points as CSV, with a column for each of `varying`; a null entry is the polar
// axis's column "polar" (each point's `polar`: the path quoted, empty for null).
std::string grid_csv(const std::vector<const ParamInfo*>& varying, const std::vector<GridPoint>& points);
// The same with the `extra` columns right after the core's metrics, whether or not a point
// has them (an optimised power curve's electrical power, say), then any other metric.
std::string grid_csv(const std::vector<const ParamInfo*>& varying, const std::vector<GridPoint>& points,
                     const std::vector<std::string>& extra);

// The CSV path beside an output file: x.json -> x.csv, otherwise x + ".csv".
std::string csv_path(const std::string& output);

}  // namespace kite
