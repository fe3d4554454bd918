// `kite params`: the parameter registry as a table or as JSON.
#include "command.hpp"

#include "kite/params.hpp"

#include <algorithm>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace kite::cli {

namespace {

// The polar file's line: not a number, so not in the registry (params.hpp, kPolarKey).
constexpr const char* kPolarText =
    "polar file: the kite's CL and CD against alpha_eff (columns alpha_deg, CL, CD) in place of Eqs. 5-6; "
    "a path relative to the file that gives it";

int run_params(bool as_json) {
    const Params defaults;
    if (as_json) {
        nlohmann::ordered_json list = nlohmann::ordered_json::array();
        for (const auto& info : registry()) {
            nlohmann::ordered_json e;
            e["name"] = info.name;
            e["unit"] = info.unit;
            e["default"] = value_json(info, get_user(defaults, info));
            e["min"] = info.min;
            e["max"] = info.max;
            e["min_exclusive"] = info.min_open;
            e["integer"] = info.kind == Kind::integer;
            if (info.kind == Kind::choice) {
                const auto names = choices(info);
                e["choices"] = std::vector<std::string>(names.begin(), names.end());
            }
            e["group"] = info.group;
            e["description"] = info.description;
            list.push_back(e);
        }
        std::cout << list.dump(2) << '\n';
        return kExitOk;
    }
    // Each column as wide as its longest entry, plus two spaces.
    const auto default_text = [&](const ParamInfo& info) {
        std::ostringstream def;
        if (info.kind == Kind::choice)
            def << value_json(info, get_user(defaults, info)).get<std::string>();
        else
            def << std::setprecision(6) << get_user(defaults, info);
        return def.str();
    };
    std::size_t name_w = 0, default_w = 9, range_w = 0;
    for (const auto& info : registry()) {
        name_w = std::max(name_w, info.name.size());
        default_w = std::max(default_w, default_text(info).size());
        range_w = std::max(range_w, range_text(info).size());
    }
    const int name_col = static_cast<int>(name_w + 2), default_col = static_cast<int>(default_w + 2),
              range_col = static_cast<int>(range_w + 2);
    std::string_view group;
    std::cout << std::left;
    for (const auto& info : registry()) {
        if (info.group != group) {
            group = info.group;
            std::cout << (group == "kite" ? "" : "\n") << "[" << group << "]\n";
        }
        std::cout << "  " << std::setw(name_col) << info.name << std::setw(9) << info.unit << std::setw(default_col)
                  << default_text(info)
                  << std::setw(range_col) << range_text(info) << info.description << '\n';
    }
    std::cout << "\n[polar table]\n  " << std::setw(name_col) << kPolarKey << std::setw(9) << "path"
              << std::setw(default_col) << "none" << std::setw(range_col) << "a CSV file" << kPolarText << '\n';
    std::cout << "\nColumns: name, unit, default, valid range (or the names allowed), description. Angles are in "
                 "degrees.\n";
    return kExitOk;
}

}  // namespace

Command add_params(CLI::App& parent) {
    auto as_json = std::make_shared<bool>(false);
    CLI::App* app =
        parent.add_subcommand("params", "List every parameter: name, unit, default, valid range, description.");
    app->add_flag("--json", *as_json, "Print the registry as a JSON array instead of a table.");
    return {app, [as_json] { return run_params(*as_json); }};
}

}  // namespace kite::cli
