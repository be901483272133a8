# Thin wrapper over CMake presets; see README.md.
PRESET ?= release
BUILD_DIR ?= build
PREFIX ?= /usr/local
JOBS ?= $(shell nproc)

.PHONY: all build deps configure tools demo test install clean

all: build

deps:
	@scripts/deps.sh

# The presets generate Ninja files (both cores stay busy across targets); a
# build folder an earlier checkout configured for Make is reconfigured once.
configure: deps
	@if [ -f $(BUILD_DIR)/CMakeCache.txt ] && ! grep -q '^CMAKE_GENERATOR:INTERNAL=Ninja$$' $(BUILD_DIR)/CMakeCache.txt; then \
	  echo "delaylab: $(BUILD_DIR) was configured for another generator; configuring it afresh for Ninja"; \
	  rm -rf $(BUILD_DIR)/CMakeCache.txt $(BUILD_DIR)/CMakeFiles; fi
	@cmake --preset $(PRESET) >/dev/null

# Everything, the tests and benchmarks included.
build: configure
	@cmake --build --preset $(PRESET) -j $(JOBS)

# What running experiments needs, and nothing more: the CLI, the report
# library and the plugins (target delaylab_tools).
tools: configure
	@echo "delaylab: building the CLI, the report library and the plugins (the tests are built by make test)"
	@cmake --build --preset $(PRESET) -j $(JOBS) --target delaylab_tools

demo: tools
	@scripts/demo.sh

test: build
	@ctest --preset $(PRESET) -j $(JOBS)

install: tools
	@cmake --install $(BUILD_DIR) --prefix $(PREFIX)

clean:
	rm -rf build build-* out
