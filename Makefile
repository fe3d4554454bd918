# kitepower: build, test and reproduce.
#   make            build (build/kite)
#   make test       install missing packages, build, run the whole test suite (ctest)
#   make reproduce  install missing packages, build, run the main job into results/
#
# Packages come from Debian only. Run as root on Debian, missing ones are installed with
# apt-get; otherwise the exact apt-get line is printed and make stops.

BUILD_DIR  ?= build
BUILD_TYPE ?= Release
JOBS       ?= $(shell nproc 2>/dev/null || echo 2)
RESULTS    ?= results/paper
KITE       := $(BUILD_DIR)/kite

# Everything the project builds and runs with, including the sweep, optimisation and
# plotting layers, so the install step lives in one place.
DEB_PACKAGES := cmake g++ make libeigen3-dev libnlopt-cxx-dev nlohmann-json3-dev catch2 \
                libcli11-dev python3-matplotlib

.PHONY: all deps configure build test reproduce clean

all: build

deps:
	@missing=""; \
	for p in $(DEB_PACKAGES); do \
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

$(BUILD_DIR)/CMakeCache.txt:
	cmake -S . -B $(BUILD_DIR) -DCMAKE_BUILD_TYPE=$(BUILD_TYPE)

configure: deps $(BUILD_DIR)/CMakeCache.txt

build: configure
	cmake --build $(BUILD_DIR) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD_DIR) --output-on-failure -j $(JOBS)

# The main job: the paper's baseline design, by the converged method (the answer) and by
# the paper's own procedure (for comparison), with the time trace of Figs. 3-5.
reproduce: build
	@mkdir -p $(RESULTS)
	$(KITE) simulate studies/paper/baseline.json --trace $(RESULTS)/baseline_trace.csv \
	  --output $(RESULTS)/baseline_converged.json > /dev/null
	$(KITE) simulate studies/paper/baseline.json --method paper \
	  --output $(RESULTS)/baseline_paper.json > /dev/null
	@echo "Wrote $(RESULTS)/baseline_converged.json, $(RESULTS)/baseline_paper.json, $(RESULTS)/baseline_trace.csv"

# The design optimisations (studies/optimize, README "Optimisation") into results/optimize/:
# (a) the best load at the baseline, (b) load, counterweight and the angle-of-attack schedule
# at V0 = 6 m/s with a tether that never pushes, (c) the optimal power curve, V0 = 4-10 m/s,
# also as a result grid (JSON and CSV) for the plots. About two minutes on two cores.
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

clean:
	rm -rf $(BUILD_DIR)
