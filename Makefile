# One place owns the virtual environment: every target below creates or refreshes .venv as needed,
# so nobody has to activate anything by hand.  Re-running a target is fast: the install step only
# runs again when a requirements or packaging file changes.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed
SHARE  := $(VENV)/.share-installed
OUT    ?= out

.PHONY: demo test bench soak venv clean

venv: $(STAMP) $(SHARE)

# The typed interfaces (interfaces/*: .msg, .srv, .action) are generated with rosidl and
# installed into the venv by scripts/build_interfaces.py; any change to them re-runs it.
INTERFACE_FILES := $(wildcard interfaces/*/CMakeLists.txt interfaces/*/package.xml \
                     interfaces/*/msg/*.msg interfaces/*/srv/*.srv interfaces/*/action/*.action)

# $(call step,WHAT,ROUGHLY,COMMAND): say what a set-up step does and about how long it takes
# before it runs (pip and the interface build are otherwise silent for a minute), then how long
# it took.
step = @printf '%s (%s) ...\n' "$(1)" "$(2)"; started=$$(date +%s); $(3) \
	&& printf '  ... done in %s s\n' "$$(( $$(date +%s) - started ))"

$(STAMP): requirements.txt requirements-dev.txt requirements-interfaces.txt \
          requirements-cluster.txt setup.py setup.cfg \
          package.xml scripts/system_deps.sh scripts/build_interfaces.py $(INTERFACE_FILES)
	@bash scripts/system_deps.sh
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(call step,pip: pinning pip itself in $(VENV),a few seconds,\
	    $(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip==26.3)
	$(call step,pip: installing the pinned wheels (ROS 2 Jazzy and rosbags and numpy and \
	    scipy and pybullet and open3d and Ray and the test tools),about a minute the first time and \
	    seconds after,$(PY) -m pip install --quiet --disable-pip-version-check \
	    -r requirements-dev.txt -r requirements-interfaces.txt -r requirements-cluster.txt)
	$(call step,pip: installing this package in editable mode,a few seconds,\
	    $(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .)
	$(call step,interfaces: building the typed messages and services with rosidl,about a \
	    minute the first time,$(PY) scripts/build_interfaces.py)
	@touch $(STAMP)

# An editable install installs no data files: put setup.py's data_files (config/, urdf/,
# msg_docs/, package.xml, the ament index marker) under .venv/share/ as a ROS install has them.
SHARE_FILES := $(wildcard config/* urdf/*.urdf msg_docs/*.md resource/*) package.xml setup.py
$(SHARE): $(STAMP) $(SHARE_FILES) scripts/install_share.py
	$(PY) scripts/install_share.py
	@touch $(SHARE)

demo: $(STAMP) $(SHARE)
	$(VENV)/bin/fingertip-grasp demo --out $(OUT)

# The -O smoke test: fast tests of input validation, run under python -O, which strips every
# assert (no validation may rely on one; the S101 check below keeps asserts out of the product
# code, the tests keep theirs).
OPTIMISED_SMOKE := test/core/test_tunables.py test/core/test_cloud.py test/ros/test_pointcloud2.py \
    test/ros/test_parameters.py test/core/test_planner.py::test_config_is_one_source_with_ranges \
    test/sim/test_grasp_scene.py::test_contact_physics_refuses_bad_settings
# The core and sim tests run a second time under another OpenBLAS kernel than this CPU's:
# float results differ in their last bits between CPUs, and the tests must hold on any.
OTHER_KERNEL_TESTS := test/core test/sim

# Static errors first (undefined names, unused imports; no assert in product code); then the
# suite; the -O smoke test; then the core and sim tests under another OpenBLAS kernel. pytest
# exits non-zero (5) when it collects nothing, so an empty selection fails too.
test: $(STAMP) $(SHARE)
	$(VENV)/bin/ruff check --quiet --select F,E9 fingertip_grasp_ros test bench scripts
	$(VENV)/bin/ruff check --quiet --select S101 fingertip_grasp_ros
	$(PY) -m pytest
	$(PY) -O -m pytest -q -k 'not fuzz' $(OPTIMISED_SMOKE)
	$(PY) scripts/other_openblas_kernel.py $(OTHER_KERNEL_TESTS)

bench: $(STAMP)
	$(PY) bench/fingertip_space_bench.py
	$(PY) bench/reachability_bench.py
	$(PY) bench/planner_bench.py --profile
	$(PY) bench/scene_bench.py
	$(PY) bench/completion_bench.py
	$(PY) bench/node_latency_bench.py
	$(PY) bench/typed_latency_bench.py
	$(PY) bench/cloud_transport_bench.py

# Long runs (10 minutes and more): the soak and a live-node fuzz.
soak: $(STAMP)
	$(PY) bench/soak_bench.py --minutes 10
	$(PY) bench/fuzz_node_bench.py --messages 3000

clean:
	rm -rf $(VENV) build install log $(OUT) .pytest_cache
