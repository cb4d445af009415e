# demos_ros developer commands. `make setup` once (idempotent), then `make test`.
SHELL := /bin/bash
VENV  := $(CURDIR)/.venv
PY    := $(VENV)/bin/python
# Every ROS process started from here stays on loopback, on its own domain, and
# loads the Fast DDS profile that lets large clouds through shared memory
# (config/ros/fastdds_shm.xml, unless FASTDDS_DEFAULT_PROFILES_FILE is set).
ROS_ENV := ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST \
           ROS_DOMAIN_ID=$${ROS_DOMAIN_ID:-$$(( RANDOM % 100 + 1 ))} \
           FASTDDS_DEFAULT_PROFILES_FILE=$${FASTDDS_DEFAULT_PROFILES_FILE:-$(CURDIR)/config/ros/fastdds_shm.xml} \
           AMENT_PREFIX_PATH=$(VENV) OMP_NUM_THREADS=$${OMP_NUM_THREADS:-1}

.PHONY: setup test demo bench colcon-test uninstall clean

setup:           ## create .venv, install dependencies, build and install msg/ + package
	./tools/setup.sh

test: setup      ## the whole test suite (fails when no test ran)
	$(ROS_ENV) $(PY) -m pytest test -ra

demo: setup      ## a dynamic scenario streamed into the perception node, recorded to out/demo/ (MCAP)
	$(ROS_ENV) $(PY) tools/demo.py $(DEMO_ARGS)

bench: setup     ## every benchmark, JSON written under bench/results/
	mkdir -p bench/results
	for b in bench/[!_]*.py; do $(ROS_ENV) $(PY) $$b --json bench/results/$$(basename $$b .py).json || exit 1; done

colcon-test: setup  ## `colcon build` of this repo in a scratch workspace against the venv
	$(ROS_ENV) ./tools/colcon_check.sh

uninstall:       ## remove what `make setup` installed into .venv from this package
	if [ -f build/cmake/install_manifest.txt ]; then xargs -a build/cmake/install_manifest.txt rm -f; fi
	rm -rf $(VENV)/lib/python3*/site-packages/demos_ros $(VENV)/lib/python3*/site-packages/demos_ros-*.egg-info \
	       $(VENV)/share/demos_ros $(VENV)/lib/demos_ros

clean:           ## remove build output (keeps .venv)
	rm -rf build
