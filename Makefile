# rarbot — every target does the set-up it needs first, idempotently (stamps under .stamps/).
#   make demo        set-up, build, then the main job (see README)
#   make test        set-up, build, then every test: ctest (gtest) and pytest
# `make help` lists all targets.
SHELL := /bin/bash
.DEFAULT_GOAL := help
PY := .venv/bin/python
BUILD := build/cpp
JOBS ?= $(shell nproc)
CMAKE := .venv/bin/cmake
export CMAKE_BUILD_PARALLEL_LEVEL := $(JOBS)

.PHONY: help setup system venv build install test test-cpp test-python test-sanitize robot-build bench demo demo-quick lint format clean

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | column -t -s $$'\t'

setup: system venv  ## install system packages and the venv (idempotent)

system:  ## Debian packages (apt-get; skipped when all are present)
	@bash scripts/setup_system.sh

venv: system  ## .venv with torch, build and runtime requirements
	@bash scripts/setup_venv.sh

.stamps/cmake-configure: CMakeLists.txt $(wildcard cmake/*.cmake) | venv
	@mkdir -p .stamps
	$(CMAKE) -S . -B $(BUILD) -G Ninja -DCMAKE_BUILD_TYPE=Release -DRARBOT_BUILD_PYTHON=ON \
	  -DPython_EXECUTABLE=$(abspath $(PY))
	@touch $@

build: venv .stamps/cmake-configure  ## C++ core, rarbot._core, deploy binary, gtests, benchmarks (build/cpp)
	$(CMAKE) --build $(BUILD) -j $(JOBS)

# One build tree: the extension is build/cpp's, linked into the source package, and the
# editable install adds the package's metadata and the `rarbot` script without compiling
# (wheel.cmake=false). `pip install .` / `pip wheel .` build the extension themselves. CORE_SO
# is expanded when used, once the venv exists (a fresh clone has none when make starts).
CORE_SO = rarbot/_core$(shell $(PY) -c 'import sysconfig; print(sysconfig.get_config_var("EXT_SUFFIX"))' 2>/dev/null)
.stamps/pip-install: pyproject.toml | venv
	@mkdir -p .stamps
	.venv/bin/pip --disable-pip-version-check -q install --no-build-isolation --no-deps \
	  -C wheel.cmake=false -e .
	@touch $@

install: build .stamps/pip-install  ## editable install of the package, rarbot._core from build/cpp
	@ln -sfn $(abspath $(BUILD))/bindings/$(notdir $(CORE_SO)) python/$(CORE_SO)
	@$(PY) -c 'import rarbot._core as c, sys; sys.exit(0 if "$(abspath $(BUILD))" in __import__("os").path.realpath(c.__file__) else "rarbot._core is not build/cpp'"'"'s: " + c.__file__)'

test: build install test-cpp test-python  ## every test: ctest + pytest

test-cpp: build  ## gtests through ctest
	cd $(BUILD) && ctest --output-on-failure -j $(JOBS) --timeout 600

test-python: install  ## pytest (fails when no test is collected)
	$(PY) -m pytest -q --durations=10

test-sanitize: venv  ## gtests under AddressSanitizer + UBSan (build/asan)
	$(CMAKE) -S . -B build/asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRARBOT_SANITIZE=ON \
	  -DRARBOT_BUILD_BENCHMARKS=OFF -DRARBOT_BUILD_APPS=OFF -DPython_EXECUTABLE=$(abspath $(PY))
	$(CMAKE) --build build/asan -j $(JOBS)
	# DemoFile.RandomCorruptionNeverCrashes feeds random corruptions to libhdf5 itself, and
	# Debian's HDF5 1.10.8 has a heap-use-after-free in H5Aexists on some of them (inside the
	# library, not rarbot); the buffer's guard against damaged files is the manifest sha256 +
	# chunk checksums. That one test runs in the normal build only, as does AotiBackend.* (it
	# compiles an AOTInductor package, 30-45 s of Python and g++ the sanitizer does not see).
	cd build/asan && ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --output-on-failure -j $(JOBS) --timeout 900 -E 'RandomCorruptionNeverCrashes|AotiBackend' 

robot-build: venv  ## rarbot-deploy for a robot's computer: no MuJoCo, GL or Python (build/robot), checked
	$(CMAKE) -S . -B build/robot -G Ninja -DCMAKE_BUILD_TYPE=Release -DRARBOT_WITH_SIM=OFF \
	  -DRARBOT_WITH_PYTHON=OFF -DRARBOT_BUILD_TESTS=OFF -DRARBOT_BUILD_BENCHMARKS=OFF
	$(CMAKE) --build build/robot -j $(JOBS) --target rarbot-deploy
	bash scripts/check_robot_only.sh build/robot/cpp/apps/rarbot-deploy

bench: build install  ## benchmarks: printed figures with same-run reference ratios
	$(PY) -m pip install -q -r requirements/bench.txt  # ONNX Runtime, the servo step's reference
	$(PY) -m rarbot.bench --build-dir $(BUILD)

demo: build install  ## the main job (paper protocol, 350 episodes; ~17 min from a fresh clone on 2 cores)
	$(PY) -m rarbot.cli demo --out out/demo

demo-quick: build install  ## the main job on a reduced set (~1 min after the build)
	$(PY) -m rarbot.cli demo --quick --out out/demo-quick

EXPERIMENTS := general-objects data-scaling replay-vs-policy retrieval-backbones

experiments: build install  ## the paper's four experiments, full size (results/; docs/results.md)
	for e in $(EXPERIMENTS); do $(PY) -m rarbot.cli experiment $$e --out results || exit 1; done

experiments-quick: build install  ## the four experiments reduced (--quick; results-quick/)
	for e in $(EXPERIMENTS); do $(PY) -m rarbot.cli experiment $$e --quick --out results-quick || exit 1; done

lint: venv  ## ruff + clang-format --dry-run
	.venv/bin/ruff check python training tests/python
	.venv/bin/ruff format --check python training tests/python
	find cpp bindings tests/cpp -name '*.cc' -o -name '*.h' | xargs clang-format --dry-run --Werror

format: venv  ## apply ruff format and clang-format
	.venv/bin/ruff format python training tests/python
	find cpp bindings tests/cpp -name '*.cc' -o -name '*.h' | xargs clang-format -i

clean:  ## remove build outputs (keeps .venv)
	rm -rf build .stamps/cmake-configure .stamps/pip-install
