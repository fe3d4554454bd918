// Sweep studies: a study file names base parameters and axes; expanding it gives the
// list of parameter sets, in a fixed order, that the sweep engine evaluates.
//
// File format:
//   {"name": "...", "description": "...", "method": "orbit", "warm_start": true,
//    "base": {"NAME": value, ...},
//    "axes": [{"parameter": "V0", "values": [5, 6, 7]},
//             {"parameter": "WLOAD", "range": {"from": 20, "to": 200, "count": 19}},
//             {"zip": [{"parameter": ..., ...}, {"parameter": ..., ...}]}],
//    "links": [{"parameter": "WK", "proportional_to": "AK", "factor": 2.2}]}
// "method" defaults to "orbit". Axes combine as a product, the first axis outermost
// (slowest) and the last innermost. The axes inside a "zip" advance together and must
// have the same length. A link sets its parameter to factor x the other parameter's
// value at each point (interface units).
// With "warm_start" (the default) the points are evaluated in chains of up to kWarmChain
// consecutive points along the innermost axis, each started from the orbit of the one
// before it (see sweep.hpp).
//
// The polar file is an axis too: {"parameter": "polar", "values": ["a.csv", null, ...]},
// each value a polar file's path relative to the study file, or null for Eqs. 5-6. Every
// file is read when the study is. It takes listed values only (no range, no sample, no
// link), and an innermost axis holding it is never warm-started (its points are not
// neighbours along a line).
//
// A sampled axis draws its points instead of listing them (design.hpp):
//   {"sample": {"design": "latin_hypercube" | "sobol" | "saltelli", "points": N,
//               "seed": S, "scramble": true,
//               "parameters": [{"parameter": "V0", "from": 4, "to": 8}, ...]}}
// is a zip of one axis per parameter, each value from + (to - from) u with u from the
// design; it combines with the other axes as any zip does. A sampled innermost axis is
// never warm-started (its neighbours are far apart). "sensitivity" settings
// {"metrics", "bootstrap", "confidence", "seed"} serve `kite sensitivity`, whose study has
// one axis, a "saltelli" sample.
#pragma once

#include "kite/design.hpp"
#include "kite/params.hpp"
#include "kite/polar.hpp"
#include "kite/simulate.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace kite {

// One parameter varied over a list of values (in interface units), or the polar file
// (kPolarKey; param null): then each value is an index into `labels` and `polars`.
struct Axis {
    const ParamInfo* param = nullptr;
    std::vector<double> values;
    // The polar axis: each value as the study writes it (a path, or null for Eqs. 5-6),
    // and its table (null: none).
    std::vector<nlohmann::ordered_json> labels;
    std::vector<std::shared_ptr<const Polar>> polars;
    bool is_polar() const { return param == nullptr; }
    // The parameter's name, or "polar".
    std::string_view name() const { return param ? param->name : kPolarKey; }
};

// Axes that advance together (a plain axis is a group of one).
struct AxisGroup {
    std::vector<Axis> axes;
    // A sampled group ("sample" in the study): its design and its number of (base) points.
    std::optional<Design> design;
    std::size_t sample_points = 0;
    std::vector<std::pair<double, double>> ranges;  // each axis's [from, to)
    std::size_t size() const { return axes.front().values.size(); }
};

struct Link {
    const ParamInfo* param = nullptr;   // set at each point
    const ParamInfo* source = nullptr;  // to factor x this parameter's value
    double factor = 1.0;
};

// The largest number of points a study may expand to.
inline constexpr std::size_t kMaxStudyPoints = 1'000'000;
// The longest chain of warm-started points. Chains are fixed by the study alone, never by
// the number of threads, so results stay deterministic; short chains keep enough of them
// to share among the threads.
inline constexpr std::size_t kWarmChain = 8;

// The "sensitivity" settings of a study (`kite sensitivity`, sensitivity.hpp).
struct SensitivitySettings {
    std::vector<std::string> metrics{"cp"};  // the metrics whose indices are computed
    std::size_t bootstrap = 1000;            // bootstrap resamples for the intervals
    double confidence = 0.95;                // of the intervals
    std::uint64_t seed = 1;                  // of the resampling
};

struct Study {
    nlohmann::ordered_json json;  // the study as read, for the result grid
    std::string source;           // the file it came from, for messages
    std::string name;
    std::string description;
    Method method = Method::orbit;
    bool warm_start = true;       // start each point from its chain predecessor's orbit
    Params base;                  // defaults with "base" applied (not finalized)
    std::vector<AxisGroup> groups;
    std::vector<Link> links;
    SensitivitySettings sensitivity;

    std::size_t size() const;  // number of points
    // Points per warm-start chain: kWarmChain or the innermost axis's length, whichever
    // is smaller; 1 (every point on its own) without warm starts, with the paper method,
    // or when the innermost axis is sampled or holds the polar file.
    std::size_t chain_length() const;
    // Points per row of the innermost axis (chains never cross a row).
    std::size_t row_length() const { return groups.empty() ? 1 : groups.back().size(); }
    // The parameters that vary between points: axis parameters, then link targets (the
    // registry's only: a polar axis is not among them).
    std::vector<const ParamInfo*> varying() const;
    // The CSV's columns of varying parameters: varying() with a null entry where the polar
    // axis is among the axes (grid_csv, grid.hpp).
    std::vector<const ParamInfo*> columns() const;
    // The polar axis, or nullptr when the study has none.
    const Axis* polar_axis() const;
    // The polar axis's value at point i, as the study writes it (a path or null); null
    // without a polar axis.
    nlohmann::ordered_json polar_label(std::size_t i) const;
    // The index of point i's value along each group of axes (the odometer of expand()).
    std::vector<std::size_t> position(std::size_t i) const;
};

// A linked parameter's value, factor x source, without binary noise: 2.2 x 25 gives 55,
// not 55.00000000000001 (the rule is at the definition).
double linked_value(double factor, double source);

// Parses and checks a study; every problem is an InputError naming `source`, the key path
// and what is allowed. Values are range-checked here; expand() checks each whole point.
Study parse_study(const nlohmann::ordered_json& j, const std::string& source);
// Reads a study file (malformed JSON is reported with its line and column).
Study load_study(const std::string& path);

// Every point's parameters, finalized, in the study's order. Throws InputError naming the
// point when a combination is invalid (for example theta_asc >= theta_dsc).
std::vector<Params> expand(const Study& s);

}  // namespace kite
