// kitepower._core: the C++ side of the Python package. It calls the same functions as the
// `kite` program (parameter files and registry, simulate, the sweep engine, the
// optimisation layer), so a design gives the same bits from Python as from the command
// line. The Python layer (python/kitepower) turns what these functions return into
// result objects, NumPy arrays and pandas frames.
//
// kite::InputError becomes kitepower.InputError (a ValueError) with the same one-line
// message. Every long call releases the GIL; a sweep runs on its own thread while the
// calling thread polls for signals, so Ctrl-C (KeyboardInterrupt) stops it between points.
#include "kite/io.hpp"
#include "kite/optimize.hpp"
#include "kite/params.hpp"
#include "kite/reader.hpp"
#include "kite/simulate.hpp"
#include "kite/study.hpp"
#include "kite/sweep.hpp"
#include "kite/version.hpp"

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace py = pybind11;

namespace {

using kite::InputError;

// A Python value as the JSON value a parameter file would hold, so that apply_json()
// checks it and words any complaint as it does for a file. Integers (Python's and NumPy's)
// stay integers, reals become doubles; anything else keeps its type for the message.
nlohmann::json to_json_value(py::handle v) {
    PyObject* o = v.ptr();
    if (PyBool_Check(o)) return o == Py_True;
    if (PyFloat_Check(o)) return PyFloat_AsDouble(o);
    if (PyLong_Check(o) || (PyIndex_Check(o) && !PyFloat_Check(o))) {
        int overflow = 0;
        const py::object index = py::reinterpret_steal<py::object>(PyNumber_Index(o));
        if (!index) throw py::error_already_set();
        const long long n = PyLong_AsLongLongAndOverflow(index.ptr(), &overflow);
        if (overflow == 0) return n;
        return PyLong_AsDouble(index.ptr());
    }
    if (v.is_none()) return nullptr;
    if (py::isinstance<py::str>(v)) return v.cast<std::string>();
    if (PyNumber_Check(o)) {  // NumPy's float32, a Decimal, a Fraction: anything with __float__
        const double d = PyFloat_AsDouble(o);
        if (d == -1.0 && PyErr_Occurred()) throw py::error_already_set();
        return d;
    }
    return py::repr(v).cast<std::string>();
}

// Parameters from an optional file, then `values` (name -> value) under `source`.
kite::Params read_params(const std::optional<std::string>& file, const py::dict& values, const std::string& source) {
    kite::Params p;
    std::string where = source;
    if (file) {
        kite::apply_file(p, *file);
        where = *file;
    }
    if (!values.empty()) {
        // Known names with numbers take apply_json()'s own steps (find_param, then
        // set_user with the value as a double); anything else goes through apply_json()
        // itself, for its message.
        for (const auto& [k, v] : values) {
            if (!py::isinstance<py::str>(k))
                throw InputError(source + ": parameter names are strings, got " + py::repr(k).cast<std::string>());
            const auto name = k.cast<std::string>();
            const nlohmann::json value = to_json_value(v);
            const kite::ParamInfo* info = kite::find_param(name);
            if (info && value.is_number())
                kite::set_user(p, *info, value.get<double>(), source);
            else
                kite::apply_json(p, nlohmann::json{{name, value}}, source);
        }
        if (file) where += " with " + source;
    }
    kite::finalize(p, where);
    return p;
}

kite::Method read_method(const std::string& name) {
    const auto m = kite::parse_method(name);
    if (m) return *m;
    const auto names = kite::reader::method_names();
    const std::vector<std::string_view> views(names.begin(), names.end());
    throw InputError("method: " + kite::unknown_name_message("method", name, kite::close_matches(name, views),
                                                             "allowed: " + kite::method_list()));
}

int read_threads(const std::optional<int>& threads) {
    if (!threads) return 0;
    if (*threads < 0 || *threads > 1024)
        throw InputError("threads: " + std::to_string(*threads) +
                         " is out of range; allowed 0 to 1024 (0 or None: one per core)");
    return *threads;
}

// The registry's names as Python strings, made once (the module lives as long as the
// interpreter, so they are never freed).
const std::vector<py::object>& param_names() {
    static const auto* names = [] {
        auto* v = new std::vector<py::object>;
        for (const auto& info : kite::registry()) v->push_back(py::str(info.name.data(), info.name.size()));
        return v;
    }();
    return *names;
}

// Every parameter by name, interface units, integer parameters as Python ints.
py::dict params_dict(const kite::Params& p) {
    py::dict d;
    const auto reg = kite::registry();
    const auto& names = param_names();
    for (std::size_t i = 0; i < reg.size(); ++i) {
        const auto& info = reg[i];
        const double v = kite::get_user(p, info);
        if (info.kind == kite::Kind::integer && v == static_cast<double>(static_cast<long long>(v)))
            d[names[i]] = py::int_(static_cast<long long>(v));
        else if (info.kind == kite::Kind::choice)
            d[names[i]] = kite::value_json(info, v).get<std::string>();  // the choice's name
        else
            d[names[i]] = py::float_(v);
    }
    if (p.polar) d[py::str(std::string(kite::kPolarKey))] = kite::to_json(p)[std::string(kite::kPolarKey)].get<std::string>();
    return d;
}

py::dict metrics_dict(const kite::Metrics& m) {
    py::dict d;
    for (const auto& [name, value] : m.items()) {
        if (kite::is_count_metric(name) && value == static_cast<double>(static_cast<long long>(value)))
            d[py::str(name)] = py::int_(static_cast<long long>(value));
        else
            d[py::str(name)] = py::float_(value);
    }
    return d;
}

// The trace's columns, named and scaled as the trace CSV writes them (angles in degrees).
py::dict trace_dict(const std::vector<kite::TraceRow>& rows) {
    const auto n = static_cast<py::ssize_t>(rows.size());
    py::dict d;
    auto column = [&](const char* name, auto get, double scale) {
        py::array_t<double> a(n);
        auto w = a.mutable_unchecked<1>();
        for (py::ssize_t i = 0; i < n; ++i) w(i) = get(rows[static_cast<std::size_t>(i)]) / scale;
        d[name] = a;
    };
    const double deg = kite::deg;
#define KITE_COLUMN(name, field, scale) column(name, [](const kite::TraceRow& r) { return r.field; }, scale)
    KITE_COLUMN("t_s", t, 1.0);
    KITE_COLUMN("theta_deg", theta, deg);
    KITE_COLUMN("omega_radps", omega, 1.0);
    KITE_COLUMN("omegaG_radps", omegaG, 1.0);
    KITE_COLUMN("omegaF_radps", omegaF, 1.0);
    KITE_COLUMN("phi_deg", phi, deg);
    KITE_COLUMN("V2A_mps", V2A, 1.0);
    KITE_COLUMN("Ft_N", Ft, 1.0);
    KITE_COLUMN("alpha_deg", alpha, deg);
    KITE_COLUMN("alpha_eff_deg", alpha_eff, deg);
    KITE_COLUMN("gamma_deg", gamma, deg);
    KITE_COLUMN("beta_deg", beta, deg);
    KITE_COLUMN("VK_mps", VK, 1.0);
    KITE_COLUMN("VR_mps", VR, 1.0);
    KITE_COLUMN("CL", CL, 1.0);
    KITE_COLUMN("CD", CD, 1.0);
    KITE_COLUMN("PK_W", PK, 1.0);
    KITE_COLUMN("PLOAD_W", PLOAD, 1.0);
    KITE_COLUMN("x_m", x, 1.0);
    KITE_COLUMN("z_m", z, 1.0);
#undef KITE_COLUMN
    py::array_t<bool> engaged(n);
    auto e = engaged.mutable_unchecked<1>();
    for (py::ssize_t i = 0; i < n; ++i) e(i) = rows[static_cast<std::size_t>(i)].engaged;
    d["engaged"] = engaged;
    return d;
}

std::optional<kite::OrbitSeed> read_seed(const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>& a) {
    if (!a) return std::nullopt;
    const auto size = static_cast<std::size_t>(a->size());
    if (a->ndim() != 1 || (size != kite::OrbitSeed::kSize && size != kite::OrbitSeed::kElasticSize))
        throw InputError("warm: expected the seed of an earlier result (" + std::to_string(kite::OrbitSeed::kSize) +
                         " numbers, or " + std::to_string(kite::OrbitSeed::kElasticSize) +
                         " with an elastic tether: result.seed), got an array of " + std::to_string(a->size()));
    std::vector<double> v(size);
    const auto r = a->unchecked<1>();
    for (std::size_t i = 0; i < v.size(); ++i) v[i] = r(static_cast<py::ssize_t>(i));
    try {
        return kite::OrbitSeed::from_array(v);
    } catch (const std::invalid_argument&) {
        throw InputError("warm: the seed holds a number that is not finite");
    }
}

// One evaluation: (status, message, metrics, parameters, method, trace or None, seed or
// None, seconds of the evaluation itself).
py::tuple simulate(const std::optional<std::string>& file, const py::dict& values, const std::string& source,
                   const std::string& method_name, bool want_trace,
                   const std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>>& warm) {
    const kite::Params p = read_params(file, values, source);
    const kite::Method method = read_method(method_name);
    const std::optional<kite::OrbitSeed> seed_in = read_seed(warm);
    std::vector<kite::TraceRow> trace;
    kite::OrbitSeed seed_out;
    kite::Result r;
    double seconds = 0.0;
    {
        py::gil_scoped_release release;
        const auto t0 = std::chrono::steady_clock::now();
        r = kite::simulate(p, method, want_trace ? &trace : nullptr, seed_in ? &*seed_in : nullptr, &seed_out);
        seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    py::object trace_obj = py::none();
    if (want_trace && kite::is_success(r.status)) trace_obj = trace_dict(trace);
    py::object seed_obj = py::none();
    if (seed_out.valid()) {
        const auto arr = seed_out.to_array();
        py::array_t<double> a(static_cast<py::ssize_t>(arr.size()));
        std::copy(arr.begin(), arr.end(), a.mutable_data());
        seed_obj = a;
    }
    // The parameters go back as a Params object; the Python layer makes the dict when asked.
    return py::make_tuple(std::string(kite::status_name(r.status)), r.message, metrics_dict(r.metrics),
                          py::cast(p), std::string(kite::method_name(method)), trace_obj, seed_obj, seconds);
}

// For the benchmark: `reps` calls of kite::simulate in C++ on one design, each timed, in
// seconds (the same evaluation the Python simulate() makes, without the Python layer).
std::vector<double> time_simulate(const std::optional<std::string>& file, const py::dict& values,
                                  const std::string& method_name, int reps) {
    const kite::Params p = read_params(file, values, "time_simulate");
    const kite::Method method = read_method(method_name);
    std::vector<double> out;
    py::gil_scoped_release release;
    for (int i = 0; i < reps; ++i) {
        const auto t0 = std::chrono::steady_clock::now();
        kite::OrbitSeed seed;  // the call simulate() above makes
        const kite::Result r = kite::simulate(p, method, nullptr, nullptr, &seed);
        out.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (r.metrics.items().empty()) out.back() = -1.0;  // keeps the result alive
    }
    return out;
}

kite::Study read_sweep_study(const std::optional<std::string>& text, const std::optional<std::string>& path) {
    if (path) return kite::load_study(*path);
    return kite::parse_study(kite::parse_json_text_ordered(text.value_or("{}"), "study"), "study");
}

// Runs a sweep: (grid JSON text, the done points' indices, varying parameter names,
// total points, interrupted, checkpoint path or ""). The engine runs on a thread of its
// own with the GIL released; this thread wakes every 50 ms to run Python's signal
// handlers (and `progress`). A KeyboardInterrupt sets the engine's cancel flag, the
// points running finish, and the call returns with interrupted = True: the points done
// are in the grid (partial), and in the checkpoint when there is an output.
py::tuple sweep(const std::optional<std::string>& text, const std::optional<std::string>& path,
                const std::optional<int>& threads, const std::optional<std::string>& output, bool resume,
                const std::optional<py::function>& progress) {
    const kite::Study study = read_sweep_study(text, path);
    const std::vector<kite::Params> points = kite::expand(study);
    kite::SweepOptions so;
    so.threads = read_threads(threads);
    std::optional<kite::AtomicFile> grid_file, csv_file;  // unwritable outputs fail before any work
    if (output) {
        grid_file.emplace(*output);
        csv_file.emplace(kite::csv_path(*output));
        so.checkpoint = kite::checkpoint_path(*output);
        so.resume = resume;
    } else if (resume) {
        throw InputError("resume: True needs output, the grid file whose checkpoint (OUTPUT.checkpoint) it continues");
    }
    std::atomic<bool> cancel{false};
    std::atomic<std::size_t> done{0};
    so.cancel = &cancel;
    so.progress = [&](std::size_t d, std::size_t) { done.store(d); };

    kite::SweepRun run;
    std::exception_ptr failure;
    std::mutex m;
    std::condition_variable cv;
    bool finished = false;
    std::optional<py::error_already_set> python_error;
    {
        py::gil_scoped_release release;
        std::thread worker([&] {
            try {
                run = kite::run_sweep(study, points, so);
            } catch (...) {
                failure = std::current_exception();
            }
            const std::lock_guard<std::mutex> lock(m);
            finished = true;
            cv.notify_all();
        });
        std::size_t shown = std::numeric_limits<std::size_t>::max();
        std::unique_lock<std::mutex> lock(m);
        while (!finished) {
            cv.wait_for(lock, std::chrono::milliseconds(50));
            if (finished) break;
            lock.unlock();
            {
                const py::gil_scoped_acquire acquire;
                if (!python_error) {
                    if (PyErr_CheckSignals() != 0) {
                        python_error.emplace();
                        cancel.store(true);
                    } else if (progress && done.load() != shown) {
                        shown = done.load();
                        try {
                            (*progress)(shown, points.size());
                        } catch (py::error_already_set& e) {
                            python_error.emplace(std::move(e));
                            cancel.store(true);
                        }
                    }
                }
            }
            lock.lock();
        }
        lock.unlock();
        worker.join();
    }
    if (python_error && !python_error->matches(PyExc_KeyboardInterrupt)) throw std::move(*python_error);
    if (failure) std::rethrow_exception(failure);
    const bool interrupted = python_error.has_value() || !run.complete;
    python_error.reset();  // a KeyboardInterrupt: the Python layer raises its own, with the grid

    std::vector<std::size_t> indices;
    for (std::size_t i = 0; i < run.results.size(); ++i)
        if (!run.results[i].is_null()) indices.push_back(i);
    const nlohmann::ordered_json grid = kite::grid_json(study, points, run);
    if (!interrupted && output) {
        grid_file->commit(grid.dump(2) + "\n");
        csv_file->commit(kite::grid_csv(study, points, run));
        std::remove(so.checkpoint.c_str());
    }
    std::vector<std::string> varying;  // the CSV's columns: "polar" for a polar axis
    for (const auto* info : study.columns()) varying.emplace_back(info ? info->name : "polar");
    return py::make_tuple(grid.dump(), indices, varying, points.size(), interrupted,
                          interrupted && output ? so.checkpoint : std::string());
}

// Runs an optimisation study (its continuation too): the outcome document `kite optimize`
// writes, as JSON text, and the variables' names.
py::tuple optimize(const std::optional<std::string>& text, const std::optional<std::string>& path,
                   const std::string& base_dir, const std::optional<int>& threads) {
    const kite::opt::Study study = path ? kite::opt::load_study(*path)
                                        : kite::opt::parse_study(kite::parse_json_text_ordered(text.value_or("{}"), "study"),
                                                                 "study", base_dir);
    kite::opt::RunOptions ro;
    ro.threads = read_threads(threads);
    std::vector<kite::opt::StepOutcome> steps;
    {
        py::gil_scoped_release release;
        steps = kite::opt::run_continuation(study, ro);
    }
    const auto doc = study.continuation ? kite::opt::continuation_to_json(study, steps)
                                        : kite::opt::outcome_to_json(study, steps.front().outcome);
    std::vector<std::string> names;
    for (const auto& v : study.variables) names.push_back(v.name);
    return py::make_tuple(doc.dump(), names, study.continuation ? study.continuation->parameter : std::string());
}

py::list registry_list() {
    py::list out;
    const kite::Params defaults;
    kite::Params baseline;
    kite::finalize(baseline);
    for (const auto& info : kite::registry()) {
        py::dict d;
        d["name"] = std::string(info.name);
        d["unit"] = std::string(info.unit);
        const double v = kite::get_user(baseline, info);
        if (info.kind == kite::Kind::integer)
            d["default"] = py::int_(static_cast<long long>(v));
        else if (info.kind == kite::Kind::choice)
            d["default"] = kite::value_json(info, v).get<std::string>();
        else
            d["default"] = v;
        d["min"] = info.min;
        d["max"] = info.max;
        d["min_open"] = info.min_open;
        d["range"] = kite::range_text(info);
        d["kind"] = info.kind == kite::Kind::angle     ? "angle"
                    : info.kind == kite::Kind::integer ? "integer"
                    : info.kind == kite::Kind::choice  ? "choice"
                                                       : "real";
        d["group"] = std::string(info.group);
        d["description"] = std::string(info.description);
        out.append(d);
    }
    return out;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
    m.doc() = "The compiled core of kitepower; use the functions of the kitepower package instead.";
    auto& input_error = py::register_exception<InputError>(m, "InputError", PyExc_ValueError);
    input_error.attr("__doc__") =
        "Bad input: an unknown name, a value out of range, a malformed study. The message is the one\n"
        "line the kite program prints: the source, the name, the value, what is allowed and close matches.";
    m.attr("__version__") = kite::kVersion;
    py::class_<kite::Params>(m, "Params", "A design's parameters as the core holds them (kitepower.simulate's).")
        .def("to_dict", &params_dict, "Every parameter by name, interface units (angles in degrees).");
    m.def("registry", &registry_list, "The parameter registry as a list of dicts.");
    m.def("baseline", [] {
        kite::Params p;
        kite::finalize(p);
        return params_dict(p);
    }, "The paper's baseline design (Table 2) as a dict, IAD from Eq. 14.");
    m.def("metric_names", [] {
        std::vector<std::string> out;
        for (const auto n : kite::metric_names()) out.emplace_back(n);
        return out;
    }, "The metrics a successful evaluation reports, in output order.");
    m.def("method_names", &kite::reader::method_names, "The simulation methods.");
    m.def("status_names", [] {
        std::vector<std::string> out;
        for (int s = 0; s <= static_cast<int>(kite::Status::non_finite); ++s)
            out.emplace_back(kite::status_name(static_cast<kite::Status>(s)));
        return out;
    }, "The statuses of an evaluation.");
    m.def("simulate", &simulate, py::arg("file"), py::arg("values"), py::arg("source"), py::arg("method"),
          py::arg("trace"), py::arg("warm"), "One evaluation; see kitepower.simulate.");
    m.def("time_simulate", &time_simulate, py::arg("file"), py::arg("values"), py::arg("method"), py::arg("reps"),
          "Seconds of each of `reps` C++ calls of simulate on one design (for the benchmark).");
    m.def("sweep", &sweep, py::arg("text"), py::arg("path"), py::arg("threads"), py::arg("output"),
          py::arg("resume"), py::arg("progress"), "A sweep; see kitepower.sweep.");
    m.def("optimize", &optimize, py::arg("text"), py::arg("path"), py::arg("base_dir"), py::arg("threads"),
          "An optimisation; see kitepower.optimize.");
}
