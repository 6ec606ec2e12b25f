# quadmotion: `make demo` and `make test` are the two set-up commands of the README.
BUILD     ?= build
JOBS      ?= $(shell nproc)
CMAKE_GEN := $(shell command -v ninja >/dev/null 2>&1 && echo "-G Ninja")
# Extra configure options, e.g. CMAKE_ARGS=-DQUADMOTION_WERROR=ON (.ci/run does that).
CMAKE_ARGS ?=

.PHONY: all deps build demo test test-asan bench fuzz format clean install

all: build

deps:
	@bash scripts/install-deps.sh

$(BUILD)/CMakeCache.txt:
	@bash scripts/install-deps.sh
	cmake -S . -B $(BUILD) $(CMAKE_GEN) -DCMAKE_BUILD_TYPE=Release $(CMAKE_ARGS)

build: deps $(BUILD)/CMakeCache.txt
	cmake --build $(BUILD) -j $(JOBS)

demo: build
	./$(BUILD)/quadmotion demo

test: build
	ctest --test-dir $(BUILD) --output-on-failure -j $(JOBS)

# The library, headers, CMake package (find_package(quadmotion)) and CLI into $(PREFIX), and the
# Python package into that prefix's platlib of the Python it was built for (python/CMakeLists.txt).
PREFIX ?= /usr/local
install: build
	cmake --install $(BUILD) --prefix $(PREFIX)

# The sanitizer build: clang, Debug with -O1 (asserts on, fast enough), AddressSanitizer and
# UndefinedBehaviorSanitizer in every target, libFuzzer coverage in the library so that the
# fuzz targets build in the same tree; no benchmarks, Python module or browser viewer (their
# tests run in `make test`). `make test-asan` runs the whole CTest suite in it, `make fuzz`
# builds the fuzz targets there (.ci/run runs each for 60 s).
ASAN_BUILD ?= build-asan
$(ASAN_BUILD)/CMakeCache.txt:
	@bash scripts/install-deps.sh
	cmake -S . -B $(ASAN_BUILD) $(CMAKE_GEN) -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ \
	  -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-g -O1" "-DCMAKE_C_FLAGS_DEBUG=-g -O1" \
	  -DQUADMOTION_SANITIZE=ON -DQUADMOTION_BUILD_FUZZ=ON -DQUADMOTION_BUILD_BENCH=OFF \
	  -DQUADMOTION_BUILD_PYTHON=OFF -DQUADMOTION_BUILD_VIEWER=OFF $(CMAKE_ARGS)

test-asan: deps $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j $(JOBS)
	ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
	  ctest --test-dir $(ASAN_BUILD) --output-on-failure -j $(JOBS)

bench: build
	@for b in $(BUILD)/bench/bench_*; do [ -x "$$b" ] && "$$b" --benchmark_counters_tabular=true; done

# libFuzzer targets for the readers and the JSON API (fuzz/CMakeLists.txt lists them), in the
# sanitizer build: ./$(ASAN_BUILD)/fuzz/fuzz_c3d ../shared/data/c3d -max_total_time=60
fuzz: deps $(ASAN_BUILD)/CMakeCache.txt
	cmake --build $(ASAN_BUILD) -j $(JOBS) --target fuzz_all

format:
	clang-format -i $$(git ls-files '*.cpp' '*.hpp')

clean:
	rm -rf $(BUILD) $(ASAN_BUILD)
