#include "kite/batch.hpp"

#include <omp.h>

#include <exception>
#include <vector>

namespace kite {

PointResult evaluate_guarded(const std::function<Result()>& evaluate) {
    PointResult out;
    try {
        const Result r = evaluate();
        out.code = r.status;
        out.ok = is_success(r.status);
        out.status = std::string(status_name(r.status));
        out.message = r.message;
        out.metrics = r.metrics;
    } catch (const std::exception& e) {
        out = PointResult{};
        out.status = kInternalErrorStatus;
        out.message = std::string("the evaluation failed: ") + e.what();
    } catch (...) {
        out = PointResult{};
        out.status = kInternalErrorStatus;
        out.message = "the evaluation failed: an unknown exception";
    }
    return out;
}

int worker_threads(int threads) { return threads > 0 ? threads : omp_get_max_threads(); }

void for_each_slot(std::size_t n, int threads, const std::function<void(std::size_t)>& task) {
    std::vector<std::exception_ptr> errors(n);  // a slot each, like the outputs
    const auto count = static_cast<long>(n);
#pragma omp parallel for schedule(dynamic, 1) num_threads(worker_threads(threads))
    for (long k = 0; k < count; ++k) {
        // An exception must not leave an OpenMP region: keep it in the task's slot.
        try {
            task(static_cast<std::size_t>(k));
        } catch (...) {
            errors[static_cast<std::size_t>(k)] = std::current_exception();
        }
    }
    for (const auto& e : errors)
        if (e) std::rethrow_exception(e);
}

}  // namespace kite
