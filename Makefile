# mrnav: one-command setup, run and test on a machine with Python 3.11 and no ROS installed.
#   make run    set up (if needed) and run the main job: python -m mrnav_sim.bringup
#   make test   set up (if needed) and run the whole test suite
#   make setup  the shared, idempotent first step (venv, pinned ROS 2 Jazzy wheels, mrnav_msgs, packages)

PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip --disable-pip-version-check -q
ROOT := $(CURDIR)
MSG_SRC := $(wildcard src/mrnav_msgs/msg/*.msg) $(wildcard src/mrnav_msgs/action/*.action) src/mrnav_msgs/CMakeLists.txt src/mrnav_msgs/package.xml src/mrnav_msgs/cmake/pypi_wheel_includes.cmake
TF2_MSG_SRC := $(wildcard interfaces/tf2_msgs/msg/*.msg) interfaces/tf2_msgs/CMakeLists.txt interfaces/tf2_msgs/package.xml src/mrnav_msgs/cmake/pypi_wheel_includes.cmake
PY_PKGS := src/mrnav_sim src/mrnav_planner src/mrnav_controller
RUN_ARGS ?=
TEST_ARGS ?=
# Wheelhouse of the real ros2 CLI and launch / launch_testing (not on PyPI): installed into the venv when present.
MRNAV_ROS2_TOOLS ?= ../shared/ros2-tools
ROS2_TOOL_PKGS := ros2cli ros2topic ros2node ros2service ros2interface ros2pkg ros2param ros2run ros2action \
  ros2lifecycle rosidl_runtime_py launch launch_xml launch_yaml launch_testing launch_testing_ros ros2launch

.PHONY: setup ros2-tools build-tf2-msgs run test bench bench-planning lock clean

setup: $(VENV)/.stamp-packages ros2-tools

# Installs the wheelhouse offline (--no-index: the PyPI name 'launch' is an unrelated package), again only when
# the folder or its checksums change; without the folder, setup goes on as before and says so.
ros2-tools: $(VENV)/.stamp-packages
	@if [ -f "$(MRNAV_ROS2_TOOLS)/SHA256SUMS" ]; then \
	  key="$$(cd "$(MRNAV_ROS2_TOOLS)" && pwd) $$(sha256sum < "$(MRNAV_ROS2_TOOLS)/SHA256SUMS" | cut -c1-16)"; \
	  if [ "$$(cat $(VENV)/.stamp-ros2-tools 2>/dev/null)" = "$$key" ]; then \
	    echo "make setup: ros2 CLI and launch_testing from $(MRNAV_ROS2_TOOLS) are installed"; \
	  else \
	    echo "make setup: installing the ros2 CLI and launch_testing from $(MRNAV_ROS2_TOOLS)"; \
	    $(PIP) install --no-index --find-links "$(MRNAV_ROS2_TOOLS)" $(ROS2_TOOL_PKGS) && echo "$$key" > $(VENV)/.stamp-ros2-tools; \
	  fi; \
	elif [ -f $(VENV)/.stamp-ros2-tools ]; then \
	  echo "make setup: no ros2 CLI wheelhouse at $(MRNAV_ROS2_TOOLS); the one installed from $$(cut -d' ' -f1 $(VENV)/.stamp-ros2-tools) stays"; \
	else \
	  echo "make setup: no ros2 CLI wheelhouse at $(MRNAV_ROS2_TOOLS) (MRNAV_ROS2_TOOLS=DIR names one):"; \
	  echo "            tests/conformance will be skipped"; \
	fi

$(PY):
	$(PYTHON) -m venv $(VENV)

$(VENV)/.stamp-deps: requirements.lock | $(PY)
	$(PIP) install -r requirements.lock
	touch $@

# $(call build_interfaces,NAME,SOURCE_DIR): build a rosidl interface package with cmake against the wheels and
# install it into the venv (log: build-NAME.log).
define build_interfaces
	rm -rf build/$(1)
	AMENT_PREFIX_PATH=$(ROOT)/$(VENV) PATH=$(ROOT)/$(VENV)/bin:$$PATH cmake -S $(2) -B build/$(1) \
	  -DCMAKE_PREFIX_PATH=$(ROOT)/$(VENV) -DCMAKE_INSTALL_PREFIX=$(ROOT)/$(VENV) \
	  -DPython3_EXECUTABLE=$(ROOT)/$(PY) -DBUILD_TESTING=OFF > build-$(1).log 2>&1 \
	  || { tail -30 build-$(1).log; exit 1; }
	AMENT_PREFIX_PATH=$(ROOT)/$(VENV) PATH=$(ROOT)/$(VENV)/bin:$$PATH cmake --build build/$(1) -j2 >> build-$(1).log 2>&1 \
	  || { tail -30 build-$(1).log; exit 1; }
	cmake --install build/$(1) >> build-$(1).log 2>&1 || { tail -30 build-$(1).log; exit 1; }
endef

$(VENV)/.stamp-msgs: $(VENV)/.stamp-deps $(MSG_SRC)
	$(call build_interfaces,mrnav_msgs,src/mrnav_msgs)
	$(PY) -c "import mrnav_msgs.msg, mrnav_msgs.action"
	@echo "mrnav_msgs built and installed into $(VENV)"
	touch $@

# tf2_msgs (the /tf topic's TFMessage) is not on PyPI: built from interfaces/tf2_msgs unless a tf2_msgs that is not
# this build is installed (a ROS 2 installation's, a later wheel's).
$(VENV)/.stamp-tf2-msgs: $(VENV)/.stamp-deps $(TF2_MSG_SRC)
	@if $(PY) -c "import tf2_msgs.msg" 2>/dev/null && ! grep -q "built by mrnav" $(VENV)/share/tf2_msgs/package.xml 2>/dev/null; then \
	  echo "make setup: tf2_msgs is installed; interfaces/tf2_msgs is not built"; \
	else \
	  $(MAKE) --no-print-directory build-tf2-msgs; \
	fi
	touch $@

build-tf2-msgs:
	$(call build_interfaces,tf2_msgs,interfaces/tf2_msgs)
	$(PY) -c "import tf2_msgs.msg"
	@echo "tf2_msgs (TFMessage) built and installed into $(VENV)"

$(VENV)/.stamp-packages: $(VENV)/.stamp-msgs $(VENV)/.stamp-tf2-msgs $(foreach p,$(PY_PKGS),$(p)/setup.py) tools/ament_register.py
	$(PIP) install --no-deps --no-build-isolation $(foreach p,$(PY_PKGS),-e $(p))
	$(PY) tools/ament_register.py $(VENV)
	touch $@

run: setup
	$(PY) -m mrnav_sim.bringup $(RUN_ARGS)

test: setup
	$(PY) -m pytest tests $(TEST_ARGS)

bench: setup
	$(PY) bench/sim_step.py
	$(PY) bench/tracking.py
	$(PY) bench/graph.py

bench-planning: setup
	$(PY) -m pip --disable-pip-version-check -q install --no-deps -r requirements/bench-planning.txt
	$(PY) bench/planning.py

lock:
	rm -rf /tmp/mrnav-lock-venv && $(PYTHON) -m venv /tmp/mrnav-lock-venv
	/tmp/mrnav-lock-venv/bin/pip install -q -r requirements/runtime.in -r requirements/build.in
	/tmp/mrnav-lock-venv/bin/python tools/freeze_lock.py > requirements.lock

clean:
	rm -rf $(VENV) build build-*.log
