# kitepower: build, test and reproduce.
#   make            build (build/kite)
#   make test       install missing packages, build, run the whole test suite (ctest)
#   make test-asan  the test suite built with AddressSanitizer and UBSan (build-asan/)
#   make fuzz       build and run the libFuzzer targets (clang 14, build-fuzz/)
#   make reproduce  install missing packages, build, run the main job into results/
#   make deps       install the missing Debian packages (as root), or name them
#   make install    build, then install into PREFIX (default /usr/local)
#
# README.md says how to use them; docs/ has the model, the methods and the validation.
# Packages come from Debian only. Run as root on Debian, missing ones are installed with
# apt-get; otherwise the exact apt-get line is printed and make stops.

BUILD_DIR  ?= build
BUILD_TYPE ?= Release
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
RESULTS    ?= results/paper
KITE       := $(BUILD_DIR)/kite
# The paper's studies, one per figure (Figs. 6-12); Figs. 3-5 come from the baseline trace.
PAPER_STUDIES := $(sort $(wildcard studies/paper/fig*.json))
# Debian's matplotlib serves Debian's interpreter; another python3 first on PATH may lack it.
PYTHON ?= $(shell for p in /usr/bin/python3 python3; do $$p -c 'import matplotlib' >/dev/null 2>&1 && { command -v $$p; break; }; done)

# Everything the project builds and runs with, including the sweep, optimisation and
# plotting layers, so the install step lives in one place.
DEB_PACKAGES := cmake g++ make libeigen3-dev libnlopt-cxx-dev nlohmann-json3-dev catch2 \
                libcli11-dev python3-matplotlib
# Boost.Random's Sobol' sequence (header-only); Open MPI for `mpirun -n N kite sweep` and its test.
DEB_PACKAGES += libboost-dev libopenmpi-dev openmpi-bin
DEB_PACKAGES += pybind11-dev python3-dev python3-numpy python3-pytest python3-pandas
# The fuzzing stage's compiler and runtime (libFuzzer comes with clang's runtime).
FUZZ_PACKAGES := clang-14 libclang-rt-14-dev libomp-14-dev
# Seconds each libFuzzer target runs in `make fuzz`.
FUZZ_SECONDS ?= 20
FUZZ_TARGETS := params study simulate
# fuzz_simulate reads two bytes per parameter decision: start from full-length inputs.
FUZZ_FLAGS_simulate := -max_len=256 -len_control=0

.PHONY: all deps deps-fuzz configure build test test-asan fuzz check-python reproduce clean

all: build

# Installs (as root) or names (otherwise) the Debian packages in $(1) that are missing.
define install_missing
	@missing=""; \
	for p in $(1); do \
	  dpkg-query -W -f='$${Status}' $$p 2>/dev/null | grep -q "install ok installed" || missing="$$missing $$p"; \
	done; \
	if [ -z "$$missing" ]; then exit 0; fi; \
	if [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then \
	  echo "Installing missing Debian packages:$$missing"; \
	  apt-get update -q && DEBIAN_FRONTEND=noninteractive apt-get install -y -q $$missing; \
	else \
	  echo "Missing Debian packages:$$missing"; \
	  echo "Install them with:  sudo apt-get install$$missing"; \
	  exit 1; \
	fi
endef

deps:
	$(call install_missing,$(DEB_PACKAGES))

deps-fuzz: deps
	$(call install_missing,$(FUZZ_PACKAGES))

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)

configure: deps $(BUILD_DIR)/CMakeCache.txt

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

# The whole test suite built with AddressSanitizer and UndefinedBehaviorSanitizer; any
# report fails the run (-fno-sanitize-recover, and ASan aborts on its first error). The
# README's tour is left to the normal build: it reruns, at ASan's speed (80 s), commands
# whose code the CLI tests already run here.
test-asan: deps
	cmake --preset asan
	cmake --build --preset asan -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --preset asan -j $(JOBS) -E "README's tour runs as written"

# Each libFuzzer target for FUZZ_SECONDS, from the corpus kept in tests/fuzz/corpus (seeds,
# the inputs behind past findings, and a merged corpus of earlier runs; new
# finds go to build-fuzz/corpus). -timeout=1 makes any input slower than a second a failure.
fuzz: deps-fuzz
	cmake --preset fuzz
	cmake --build --preset fuzz -j $(JOBS) --target $(addprefix fuzz_,$(FUZZ_TARGETS))
	@for t in $(FUZZ_TARGETS); do \
	  mkdir -p build-fuzz/corpus/$$t; \
	  echo "fuzz_$$t for $(FUZZ_SECONDS) s"; \
	  flags=""; [ $$t = simulate ] && flags="$(FUZZ_FLAGS_simulate)"; \
	  build-fuzz/tests/fuzz/fuzz_$$t -max_total_time=$(FUZZ_SECONDS) -timeout=1 -rss_limit_mb=2048 $$flags \
	    -print_final_stats=1 -artifact_prefix=build-fuzz/ build-fuzz/corpus/$$t tests/fuzz/corpus/$$t \
	    2>build-fuzz/fuzz_$$t.log || { tail -40 build-fuzz/fuzz_$$t.log; exit 1; }; \
	  grep -E "stat::number_of_executed_units|stat::new_units_added" build-fuzz/fuzz_$$t.log; \
	done

# The figures need a Python 3 with matplotlib; say so before any work if there is none.
# PYTHON is expanded here, after deps has installed python3-matplotlib.
check-python: deps
	@if [ -z "$(PYTHON)" ] || ! "$(PYTHON)" -c 'import matplotlib' >/dev/null 2>&1; then \
	  echo "No Python 3 with matplotlib found (tried $(or $(PYTHON),/usr/bin/python3 and python3 on PATH))."; \
	  echo "Install Debian's python3-matplotlib (make deps does), or pass PYTHON=/path/to/python3."; \
	  exit 1; \
	fi

# The main job: the paper's baseline design, its periodic orbit by the converged method (the
# reference; its trace, at RK4's 2 ms steps, draws Figs. 3-5) and by the paper's own
# procedure (for comparison); every paper study as a result grid (JSON and CSV); the figures and summary.md from
# those files (docs/validation.md sets them beside the paper's values). Sweeps run with
# --resume, so an interrupted `make reproduce` continues where it stopped.
reproduce: check-python build
	@mkdir -p $(RESULTS)
	$(KITE) simulate studies/paper/baseline.json --method converged --trace $(RESULTS)/baseline_trace.csv \
	  --output $(RESULTS)/baseline_converged.json --quiet
	$(KITE) simulate studies/paper/baseline.json --method paper \
	  --output $(RESULTS)/baseline_paper.json --quiet
	@for s in $(PAPER_STUDIES); do \
	  echo "$(KITE) sweep $$s --output $(RESULTS)/$$(basename $$s)"; \
	  $(KITE) sweep $$s --output $(RESULTS)/$$(basename $$s) --resume || exit $$?; \
	done
	$(PYTHON) studies/plot.py $(RESULTS)
	@echo "Wrote the grids, figures and $(RESULTS)/summary.md"

# The design optimisations (studies/optimize; docs/formats.md, "Optimisation studies")
# into results/optimize/: (a) the best load at the baseline, (b) load, counterweight and
# the angle-of-attack schedule at V0 = 6 m/s with a tether that never pushes, (c) the
# optimal power curve, V0 = 4-10 m/s, also as a result grid (JSON and CSV) for the plots.
# About 6 s of CPU time (orbit method).
OPT_RESULTS ?= results/optimize
.PHONY: reproduce-optimize
reproduce: reproduce-optimize
reproduce-optimize: build
	@mkdir -p $(OPT_RESULTS)
	$(KITE) optimize studies/optimize/best_load.json --output $(OPT_RESULTS)/best_load.json
	$(KITE) optimize studies/optimize/design_v6.json --output $(OPT_RESULTS)/design_v6.json
	$(KITE) optimize studies/optimize/power_curve.json --output $(OPT_RESULTS)/power_curve_outcome.json \
	  --grid $(OPT_RESULTS)/power_curve.json
	@echo "Wrote $(OPT_RESULTS)/best_load.json, design_v6.json, power_curve.json (grid), power_curve.csv, power_curve_outcome.json"

# The baseline through gusts (studies/transient; docs/methods.md, "Transients") into
# results/transient/: the gust-amplitude study as a result grid, the record of the largest
# of its gusts with its trace, and their figures. A few seconds.
TRANSIENT_RESULTS ?= results/transient
.PHONY: reproduce-transient
reproduce: reproduce-transient
reproduce-transient: check-python build
	@mkdir -p $(TRANSIENT_RESULTS)
	$(KITE) sweep studies/transient/gust_amplitude.json --output $(TRANSIENT_RESULTS)/gust_amplitude.json --quiet
	$(KITE) transient studies/paper/baseline.json --gust 4,10,2 --output $(TRANSIENT_RESULTS)/gust.json \
	  --trace $(TRANSIENT_RESULTS)/gust_trace.csv --quiet
	$(PYTHON) studies/plot_transient.py $(TRANSIENT_RESULTS)

# Installs the kite program, the libraries with their headers and CMake package, and the
# Python package kitepower under PREFIX (README.md, "Install into a prefix").
PREFIX ?= /usr/local
.PHONY: install
install: build
	cmake --install $(BUILD_DIR) --prefix $(PREFIX)

clean:
	rm -rf $(BUILD_DIR) build-asan build-fuzz

# The optimal power curve of studies/site (four settings re-optimised at each wind speed
# within real-hardware limits; docs/power-curves.md) and its annual energy at a class-4
# site (Rayleigh, mean 6 m/s at 10 m) into results/site/, with its figures.
SITE_RESULTS ?= results/site
.PHONY: reproduce-site
reproduce: reproduce-site
reproduce-site: check-python build
	@mkdir -p $(SITE_RESULTS)
	$(KITE) power-curve studies/site/site_power_curve.json --output $(SITE_RESULTS)/site_power_curve.json
	$(KITE) aep $(SITE_RESULTS)/site_power_curve.json --rayleigh mean=6 --height 10 --output $(SITE_RESULTS)/aep.json
	$(PYTHON) studies/plot.py --site $(SITE_RESULTS)
	@echo "Wrote $(SITE_RESULTS)/site_power_curve.json (grid), site_power_curve.csv, aep.json and the figures"
