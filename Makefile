# make demo | make test | make build | make deps   (see README.md)
# Not `build`: rosrun skips every executable under <package>/build/, so `rosrun urgr urgr_node` failed.
BUILD ?= build-urgr
PY := /usr/bin/python3
CMAKE_FLAGS ?=
# Both flags: catkin and Debian's pluginlib look for Python in two different ways (PLATFORM.md).
CMAKE_ARGS := -DPYTHON_EXECUTABLE=$(PY) -DPython3_EXECUTABLE=$(PY) $(CMAKE_FLAGS)

.PHONY: deps build test demo clean

deps:
	scripts/install_deps.sh

build: deps
	cmake -S . -B $(BUILD) $(CMAKE_ARGS)
	cmake --build $(BUILD) -j2

test: build
	scripts/run_tests.sh $(BUILD)

demo: build
	scripts/demo.sh $(BUILD)

clean:
	rm -rf $(BUILD)
