// The `kite` program: the command line over the simulation core, the sweep engine and the
// optimiser. Each command is in its own file (command.hpp); this file parses, dispatches
// and turns errors into exit statuses.
//
// Exit statuses: 0 success; 2 bad input (nothing written); 3 the work ran but a result is
// not valid (its status says why; the JSON is still written); 1 internal error.
#include "command.hpp"

#include "kite/params.hpp"
#include "kite/version.hpp"

#include <algorithm>
#include <iostream>
#include <string>
#include <string_view>
#include <vector>

namespace {

using namespace kite::cli;

std::vector<std::string> names_of(const std::vector<CLI::App*>& apps) {
    std::vector<std::string> out;
    for (const auto* a : apps) out.push_back(a->get_name());
    return out;
}

std::string joined(const std::vector<std::string>& names) {
    std::string out;
    for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
}

// "unknown KIND 'NAME'; did you mean ...?" among `candidates`.
std::string unknown(std::string_view kind, const std::string& name, const std::vector<std::string>& candidates,
                    const std::string& allowed = {}) {
    const std::vector<std::string_view> views(candidates.begin(), candidates.end());
    return kite::unknown_name_message(kind, name, kite::close_matches(name, views), allowed);
}

// The chosen command, deepest first chosen ("kite bench sweep": bench's sweep).
CLI::App* chosen(CLI::App& app) {
    CLI::App* at = &app;
    for (auto subs = at->get_subcommands(); !subs.empty(); subs = at->get_subcommands()) at = subs.front();
    return at;
}

// "kite bench sweep".
std::string command_path(const CLI::App* app) {
    std::string path;
    for (; app; app = app->get_parent()) path = app->get_parent() ? " " + app->get_name() + path : "kite" + path;
    return path;
}

// "unknown option '--thread'; did you mean '--threads'?", matched without the dashes.
std::string unknown_option(const CLI::App& app, const std::string& option) {
    std::vector<std::string> names;
    for (const auto* opt : app.get_options())
        for (const auto& n : opt->get_lnames()) names.push_back(n);
    const std::vector<std::string_view> views(names.begin(), names.end());
    const std::size_t bare = std::min(option.find_first_not_of('-'), option.size());
    auto near = kite::close_matches(std::string_view(option).substr(bare), views);
    for (auto& n : near) n = "--" + n;
    return kite::unknown_name_message("option", option, near);
}

// Arguments CLI11 did not expect: a misspelt option or nested command gets "did you mean".
// Returns false when there were none.
bool report_extras(CLI::App& app) {
    CLI::App* at = chosen(app);
    std::vector<std::string> extras = at->remaining();
    if (extras.empty()) extras = app.remaining(true);
    if (extras.empty()) return false;
    const std::string first = extras.front().substr(0, extras.front().find('='));
    const auto subs = at->get_subcommands([](const CLI::App*) { return true; });
    std::string what;
    if (first.size() > 1 && first.starts_with("-"))
        what = unknown_option(*at, first);
    else if (!subs.empty())
        what = unknown("command", first, names_of(subs), "commands: " + joined(names_of(subs)));
    else
        return false;
    const std::string where = command_path(at);
    std::cerr << where << ": " << what << " (see '" << where << " --help')\n";
    return true;
}

int parse(CLI::App& app, int argc, char** argv) {
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        // An unexpected argument explains most other errors ("kite --verison": no command).
        if (report_extras(app)) return kExitBadInput;
        const std::string where = command_path(chosen(app));
        std::cerr << where << ": " << e.what() << " (see '" << where << " --help')\n";
        return kExitBadInput;
    }
    return -1;  // parsed: run the command
}

int run(int argc, char** argv) {
    CLI::App app{"kite: simulate, sweep and optimise the 1 kW kite-powered rocking-arm system of "
                 "Olinger & Goela (2010)."};
    app.footer(kExitFooter);
    app.set_version_flag("--version", std::string("kite ") + kite::kVersion, "Print the version and exit.");
    app.require_subcommand(1);

    // In the order the help lists them: one design, many designs, the best designs, the rest.
    const std::vector<Command> commands{add_simulate(app),    add_transient(app), add_sweep(app),
                                        add_merge(app),       add_sensitivity(app), add_optimize(app),
                                        add_power_curve(app), add_aep(app),       add_params(app),
                                        add_bench(app)};
    std::vector<std::string> names;
    for (const auto& c : commands) names.push_back(c.app->get_name());

    if (argc == 1) {
        std::cerr << "kite: a command is required: " << joined(names) << " (see 'kite --help')\n";
        return kExitBadInput;
    }
    if (argv[1][0] != '-' && std::find(names.begin(), names.end(), argv[1]) == names.end()) {
        std::cerr << "kite: " << unknown("command", argv[1], names, "commands: " + joined(names))
                  << "; see 'kite --help'\n";
        return kExitBadInput;
    }
    if (const int status = parse(app, argc, argv); status >= 0) return status;

    for (const auto& c : commands) {
        if (!c.app->parsed()) continue;
        try {
            return c.run();
        } catch (const kite::InputError& e) {
            std::cerr << "kite " << c.app->get_name() << ": " << e.what() << '\n';
            return kExitBadInput;
        }
    }
    return kExitInternal;  // unreachable: require_subcommand(1)
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return run(argc, argv);
    } catch (const std::exception& e) {
        std::cerr << "kite: internal error: " << e.what() << '\n';
        return kite::cli::kExitInternal;
    }
}
