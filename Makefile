# make demo | make test | make build | make deps   (see README.md)
# Not `build`: rosrun skips every executable under <package>/build/, so `rosrun urgr urgr_node` failed.
BUILD ?= build-urgr
PY := /usr/bin/python3
CMAKE_FLAGS ?=
# Both flags: catkin finds Python with find_package(PythonInterp) and Debian's pluginlib (through
# image_transport) with FindPython3; a python3 earlier on PATH than /usr/bin would otherwise break the
# configure (remove the build folder after a failed one: it caches the bad path).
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
