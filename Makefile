# hec: two commands for a newcomer (make demo, make test); the rest for developers.
SHELL := /bin/bash
TOOLS := $(CURDIR)/cmake/tools/node_modules/.bin
export PATH := $(TOOLS):$(PATH)
JOBS ?= $(shell nproc)
BUILD ?= build
CONFIGURE = cmake -S . -B $(1) -G Ninja -DCMAKE_CXX_COMPILER=clang++-19 $(2)

.PHONY: setup build test demo asan test-asan clean

setup:
	@bash cmake/setup.sh

build: setup
	@[ -f $(BUILD)/build.ninja ] || $(call CONFIGURE,$(BUILD),-DCMAKE_BUILD_TYPE=Release)
	cmake --build $(BUILD) -j $(JOBS)

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

demo: build
	$(BUILD)/bin/hec algebra-demo

# The whole suite under AddressSanitizer + UndefinedBehaviorSanitizer.
test-asan: setup
	@[ -f build-asan/build.ninja ] || $(call CONFIGURE,build-asan,-DCMAKE_BUILD_TYPE=Debug -DHEC_SANITIZE=ON)
	cmake --build build-asan -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --test-dir build-asan --output-on-failure -j $(JOBS)

clean:
	rm -rf build build-asan build-web
