# hec: two commands for a newcomer (make demo, make test); the rest for developers.
SHELL := /bin/bash
TOOLS := $(CURDIR)/cmake/tools/node_modules/.bin
export PATH := $(TOOLS):$(PATH)
JOBS ?= $(shell nproc)
BUILD ?= build
CONFIGURE = cmake -S . -B $(1) -G Ninja -DCMAKE_CXX_COMPILER=clang++-19 $(2)

.PHONY: setup build test demo asan test-asan clean web test-web bench bench-ci fuzz fuzz-build fuzz-ci python format format-check

setup:
	@bash cmake/setup.sh

build: setup
	@[ -f $(BUILD)/build.ninja ] || $(call CONFIGURE,$(BUILD),-DCMAKE_BUILD_TYPE=Release)
	cmake --build $(BUILD) -j $(JOBS)

# The Python package (python/): built with everything else into $(BUILD)/python/hec; this target
# builds just it. Use it with PYTHONPATH=$(BUILD)/python, or install it into the interpreter's
# site-packages with `cmake --install $(BUILD) --component python` (docs/library.md).
python: setup
	@[ -f $(BUILD)/build.ninja ] || $(call CONFIGURE,$(BUILD),-DCMAKE_BUILD_TYPE=Release)
	cmake --build $(BUILD) -j $(JOBS) --target hec_python_package

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)
	$(MAKE) --no-print-directory test-web

demo: build
	@mkdir -p $(BUILD)/demo && echo "== Real data: MoveIt calibration's 50 eye-to-hand samples (tests/data/moveit-eye-to-hand) =="
	$(BUILD)/bin/hec import moveit tests/data/moveit-eye-to-hand/pose_samples.json -o $(BUILD)/demo/moveit.json
	$(BUILD)/bin/hec calibrate $(BUILD)/demo/moveit.json
	@echo && echo "== Simulated endoscope, 100 frames, 10 % robot pose spikes: the robust method rejects them =="
	$(BUILD)/bin/hec simulate --frames 100 --spike-fraction 0.1 --seed 1 -o $(BUILD)/demo/endoscope.json
	$(BUILD)/bin/hec calibrate $(BUILD)/demo/endoscope.json
	@echo && echo "== A session whose camera rotation axes are nearly parallel: the verdict says so, next-pose says what to record =="
	$(BUILD)/bin/hec simulate --scenario free-robot --seed 1 -o $(BUILD)/demo/poor.json
	$(BUILD)/bin/hec calibrate $(BUILD)/demo/poor.json | sed -n '/^Verdict/,$$p'
	$(BUILD)/bin/hec next-pose $(BUILD)/demo/poor.json | sed -n '/^Predicted/,/^From/p'
	@echo && echo "== A continuous recording: robot poses at 100 Hz, images at 25 Hz stamped 35 ms late; calibrate finds the offset =="
	$(BUILD)/bin/hec simulate --stream --time-offset -0.035 --seed 2 -o $(BUILD)/demo/stream.json
	$(BUILD)/bin/hec calibrate $(BUILD)/demo/stream.json | grep -E '^(Time offset|Against)'
	@echo && echo "== Real images (ViSP Franka, 8 chessboard views): corners detected, X refined on every corner (--criterion image) =="
	$(BUILD)/bin/hec import visp tests/data/visp-franka-eye-in-hand -o $(BUILD)/demo/visp.json
	$(BUILD)/bin/hec detect $(BUILD)/demo/visp.json -o $(BUILD)/demo/visp-detected.json
	$(BUILD)/bin/hec calibrate $(BUILD)/demo/visp-detected.json --criterion image | grep -E '^(Criterion|Uncertainty)'
	@echo && echo "== The same kind of data, method by method (the paper's Table 1) =="
	$(BUILD)/bin/hec experiment table1 --seeds 1

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer but the many-seed studies
# (doctest suite "study", docs/reliability.md); -O1 keeps Eigen and the image rendering fast
# enough, assertions stay on (no NDEBUG), line tables only for a quicker build. The same build,
# with coverage instrumentation, holds the libFuzzer targets (make fuzz).
ASAN_CONFIGURE = $(call CONFIGURE,build-asan,-DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -gline-tables-only" -DHEC_SANITIZE=ON -DHEC_FUZZ=ON)
test-asan: setup
	@[ -f build-asan/build.ninja ] || $(ASAN_CONFIGURE)
	cmake --build build-asan -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --test-dir build-asan --output-on-failure -j $(JOBS)

# The browser viewer: hec_core built with Emscripten (cmake/emscripten.cmake) into build-web/,
# the static site copied to $(BUILD)/web/ (index.html at its root). See docs/web.md.
web:
	@bash cmake/setup.sh --web
	@cmp -s web/package-lock.json web/node_modules/.hec-lock-stamp || \
	  { (cd web && npm ci --no-audit --no-fund --loglevel=error) && cp web/package-lock.json web/node_modules/.hec-lock-stamp; }
	@[ -f build-web/build.ninja ] || cmake -S . -B build-web -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/emscripten.cmake \
	  -DHEC_NATIVE=OFF -DCMAKE_BUILD_TYPE=Release -DHEC_NATIVE_CLI=$(CURDIR)/$(BUILD)/bin/hec
	cmake --build build-web -j $(JOBS)
	rm -rf $(BUILD)/web && mkdir -p $(BUILD) && cp -r build-web/site $(BUILD)/web
	@echo "web: static site in $(BUILD)/web (serve it with: node web/serve.mjs $(BUILD)/web)"

# Tests of the browser build (node + headless Chromium) against the native tool.
test-web: build web
	ctest --test-dir build-web/web --output-on-failure

# Accuracy and speed next to OpenCV's calibrateHandEye: writes docs/benchmarks.md and docs/plots/
# (bench/hec_bench.cpp, bench/plots.gp), the browser build against native too (so it builds the web
# site first). About 12 minutes; bench-ci is a bounded quick run that
# writes into $(BUILD)/bench-ci/ instead of docs/.
bench: build web
	$(BUILD)/bin/hec_bench --data $(BUILD)/bench-data

bench-ci: build
	@mkdir -p $(BUILD)/bench-ci/plots
	$(BUILD)/bin/hec_bench --quick --data $(BUILD)/bench-ci/data --out $(BUILD)/bench-ci/benchmarks.md --plots $(BUILD)/bench-ci/plots

# libFuzzer targets (tests/fuzz, docs/reliability.md) built with ASan + UBSan in build-asan/. Each
# runs FUZZ_SECONDS (default 85), JOBS targets at a time on one core each, starting from its
# committed seeds; the corpus it grows stays in build-asan/fuzz/corpus/, crash inputs in
# build-asan/fuzz/crashes/ (add them to tests/fuzz/corpus/<target>/ with a regression test).
# fuzz-ci: 30 s per target from a fixed libFuzzer seed (FUZZ_SEED=0 means a random one).
FUZZ_TARGETS := session visp moveit csv tum camera_info target aesop calibrate
FUZZ_SECONDS ?= 85
FUZZ_SEED ?= 0
fuzz-build: setup
	@[ -f build-asan/build.ninja ] || $(ASAN_CONFIGURE)
	cmake --build build-asan -j $(JOBS) --target $(addprefix fuzz_,$(FUZZ_TARGETS))

fuzz: fuzz-build
	@printf '%s\n' $(FUZZ_TARGETS) | xargs -P $(JOBS) -I{} bash cmake/fuzz-one.sh {} $(FUZZ_SECONDS) $(FUZZ_SEED)

fuzz-ci:
	$(MAKE) --no-print-directory fuzz FUZZ_SECONDS=30 FUZZ_SEED=1

# C++ layout by .clang-format (clang-format-19): `make format` applies it, `make format-check`
# (part of CI) fails on any file that differs, naming it.
FORMAT_FILES = $(shell git ls-files '*.cpp' '*.cppm' '*.hpp')
format: setup
	clang-format-19 -i $(FORMAT_FILES)

format-check: setup
	@clang-format-19 --dry-run -Werror $(FORMAT_FILES) 2>&1 | grep -E '^[^ ].*: error:' | cut -d: -f1 | sort -u | \
	  sed 's/^/format-check: not formatted (make format): /' | { ! grep . ; } && echo "format-check: $(words $(FORMAT_FILES)) files formatted"

clean:
	rm -rf build build-asan build-web
