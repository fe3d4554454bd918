// The `kite` program: the command line over the simulation core, the sweep engine and the
// optimiser. Each command is in its own file (command.hpp); this file parses, dispatches
// and turns errors into exit statuses.
//
// Exit statuses: 0 success; 2 bad input (nothing written); 3 the work ran but a result is
// not valid (its status says why; the JSON is still written); 1 internal error.
#include "command.hpp"

#include "kite/params.hpp"

#include <iostream>
#include <string>
#include <string_view>
#include <vector>

namespace {

int run(int argc, char** argv) {
    using namespace kite::cli;
    CLI::App app{"kite: simulate, sweep and optimise the 1 kW kite-powered rocking-arm system of "
                 "Olinger & Goela (2010)."};
    app.footer(kExitFooter);
    app.require_subcommand(1);

    const std::vector<Command> commands{add_simulate(app), add_params(app), add_bench(app)};
    std::string names;
    for (const auto& c : commands) names += (names.empty() ? "" : ", ") + c.app->get_name();

    if (argc == 1) {
        std::cerr << "kite: a command is required: " << names << " (see 'kite --help')\n";
        return kExitBadInput;
    }
    if (argv[1][0] != '-') {
        bool known = false;
        for (const auto& c : commands) known = known || c.app->get_name() == argv[1];
        if (!known) {
            std::cerr << "kite: unknown command '" << argv[1] << "'; commands: " << names << " (see 'kite --help')\n";
            return kExitBadInput;
        }
    }
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::string where = "kite";
        for (const auto& c : commands)
            if (c.app->parsed()) where += " " + c.app->get_name();
        std::cerr << where << ": " << e.what() << " (see '" << where << " --help')\n";
        return kExitBadInput;
    }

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
