# DeepIG: two commands on a fresh machine.
#   make demo   installs what is missing, builds, runs the main job
#   make test   installs what is missing, builds, runs every C++ and Python test
PYTHON ?= python3
PIP := $(PYTHON) -m pip
APT_PACKAGES := libeigen3-dev libopencv-dev libgtest-dev clang-format
PY_BUILD_DEPS := "scikit-build-core>=0.10" "pybind11>=2.12" cmake ninja
PY_TEST_DEPS := torch==2.13.0 tensorboardX numpy gymnasium pettingzoo pillow matplotlib pytest ruff opencv-python-headless nbclient nbformat ipykernel scikit-learn rasterio xarray netCDF4 hypothesis mypy
# The RL libraries the adapters plug into (docs/ecosystem.md); torch stays pinned to 2.13.0.
PY_ECOSYSTEM_DEPS := torch==2.13.0 stable-baselines3==2.9.2 "ray[rllib]==2.61.0" torchrl==0.15.0
JOBS ?= 2

.PHONY: demo test deps build cpp-test cpp-tsan cpp-portable py-test lint bench clean fuzz

deps:
	@if ! dpkg -s $(APT_PACKAGES) >/dev/null 2>&1; then \
	  echo "installing Debian packages: $(APT_PACKAGES)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(APT_PACKAGES); \
	fi
	@$(PIP) install -q --disable-pip-version-check $(PY_BUILD_DEPS) $(PY_TEST_DEPS) $(PY_ECOSYSTEM_DEPS)

# Editable install with a fixed build directory: rebuilds are incremental.
build: deps
	$(PIP) install -q --disable-pip-version-check --no-build-isolation -e . -Cbuild-dir=build/editable

# C++ tests under AddressSanitizer + UndefinedBehaviorSanitizer.
cpp-test: deps
	cmake -S . -B build/cpp-test -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEEPIG_BUILD_TESTS=ON \
	  -DDEEPIG_SANITIZE=address,undefined
	cmake --build build/cpp-test -j $(JOBS)
	cd build/cpp-test && ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 \
	  ctest --output-on-failure -j $(JOBS)

# The threaded parts (thread pool, VecEnv) under ThreadSanitizer.
cpp-tsan: deps
	cmake -S . -B build/tsan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDEEPIG_BUILD_TESTS=ON \
	  -DDEEPIG_SANITIZE=thread
	cmake --build build/tsan -j $(JOBS) --target thread_pool_test vec_env_test trainer_test planner_test parameter_server_test evaluator_test training_stats_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/thread_pool_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/vec_env_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/trainer_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/planner_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/parameter_server_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/evaluator_test
	TSAN_OPTIONS=halt_on_error=1 ./build/tsan/training_stats_test

# The C++ core and its tests cross-compiled for aarch64 (no x86 intrinsics, no -march,
# no OpenCV: every concept but the human renderer) and run under qemu-user
# (docs/architecture.md, "Portability").
PORTABLE_APT := g++-aarch64-linux-gnu qemu-user
cpp-portable: deps
	@if ! dpkg -s $(PORTABLE_APT) >/dev/null 2>&1; then \
	  echo "installing Debian packages: $(PORTABLE_APT)"; \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $(PORTABLE_APT); \
	fi
	cmake -S . -B build/aarch64 -G Ninja -DCMAKE_TOOLCHAIN_FILE=cmake/aarch64-linux-gnu.cmake \
	  -DCMAKE_BUILD_TYPE=Release -DDEEPIG_BUILD_TESTS=ON -DDEEPIG_NATIVE=OFF \
	  -DDEEPIG_WITH_OPENCV=OFF -DDEEPIG_GTEST_SOURCE=/usr/src/googletest
	cmake --build build/aarch64 -j $(JOBS)
	# The thread-count determinism test takes 2 min under qemu; it runs natively and under TSan.
	cd build/aarch64 && ctest --output-on-failure -j $(JOBS) -E ResultsDoNotDependOnTheThreadCount

lint: deps
	$(PYTHON) -m ruff check python tests benchmarks tools examples
	clang-format --dry-run --Werror $$(find cpp -name '*.h' -o -name '*.cc')

py-test: build
	$(PYTHON) -m pytest -q tests
	$(PYTHON) -m mypy.stubtest deepig._core

test: cpp-test cpp-tsan cpp-portable py-test lint

# The property-based tests of tests/fuzz/ with the deep profile (1500 examples per
# property; make test runs them with 40).
fuzz: build
	DEEPIG_FUZZ_PROFILE=deep $(PYTHON) -m pytest -q tests/test_fuzz_api.py

demo: build
	$(PYTHON) -m deepig.demo --out results/demo

bench: build
	$(PYTHON) benchmarks/env_throughput.py
	$(PYTHON) benchmarks/gp_throughput.py
	$(PYTHON) benchmarks/trainer_throughput.py

clean:
	rm -rf build results
