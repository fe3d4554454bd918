// `kite bench`: benchmarks that print their figures (not tests). Each benchmark is a
// nested subcommand.
#include "command.hpp"

#include <memory>

namespace kite::cli {

Command add_bench(CLI::App& parent) {
    CLI::App* bench = parent.add_subcommand("bench", "Benchmarks that print their figures: kite bench sweep.");
    bench->require_subcommand(1);
    auto nested = std::make_shared<std::vector<Command>>();
    nested->push_back(add_bench_sweep(*bench));
    return {bench, [nested] {
                for (const auto& c : *nested)
                    if (c.app->parsed()) return c.run();
                return kExitBadInput;
            }};
}

}  // namespace kite::cli
