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

$(STAMP): requirements.txt requirements-dev.txt requirements-interfaces.txt \
          requirements-cluster.txt setup.py setup.cfg \
          package.xml scripts/system_deps.sh scripts/build_interfaces.py $(INTERFACE_FILES)
	@bash scripts/system_deps.sh
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check --upgrade pip==26.3
	$(PY) -m pip install --quiet --disable-pip-version-check -r requirements-dev.txt \
	    -r requirements-interfaces.txt -r requirements-cluster.txt
	$(PY) -m pip install --quiet --disable-pip-version-check --no-deps --no-build-isolation -e .
	$(PY) scripts/build_interfaces.py
	@touch $(STAMP)

# An editable install installs no data files: put setup.py's data_files (config/, urdf/,
# msg_docs/, package.xml, the ament index marker) under .venv/share/ as a ROS install has them.
SHARE_FILES := $(wildcard config/* urdf/*.urdf msg_docs/*.md resource/*) package.xml setup.py
$(SHARE): $(STAMP) $(SHARE_FILES) scripts/install_share.py
	$(PY) scripts/install_share.py
	@touch $(SHARE)

demo: $(STAMP) $(SHARE)
	$(VENV)/bin/fingertip-grasp demo --out $(OUT)

# Static errors first (undefined names, unused imports); then the suite, twice: as usual, and
# under python -O (no validation may rely on assert).
test: $(STAMP) $(SHARE)
	$(VENV)/bin/ruff check --quiet --select F,E9 fingertip_grasp_ros test bench scripts
	$(PY) -m pytest
	$(PY) -O -m pytest -q

bench: $(STAMP)
	$(PY) bench/fingertip_space_bench.py
	$(PY) bench/reachability_bench.py
	$(PY) bench/planner_bench.py --profile
	$(PY) bench/scene_bench.py
	$(PY) bench/node_latency_bench.py
	$(PY) bench/typed_latency_bench.py
	$(PY) bench/cloud_transport_bench.py

# Long runs (10 minutes and more): the soak and a live-node fuzz.
soak: $(STAMP)
	$(PY) bench/soak_bench.py --minutes 10
	$(PY) bench/fuzz_node_bench.py --messages 3000

clean:
	rm -rf $(VENV) build install log $(OUT) .pytest_cache
