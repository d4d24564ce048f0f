# Two commands: `make demo` runs the UB Hand 3 graph, the DLR joint graph, then the DLR graph
# in realtime; `make test` runs the test suite.
# Each sets up .venv (Python 3.11, pinned requirements, the five packages) on first use;
# after that the set-up is a no-op until requirements.txt or a package's metadata change.
PYTHON ?= python3.11
VENV := .venv
PACKAGES := ubhand_description node_support supervisor daq_bridge ubhand_control tendon_sim ubhand_bringup
STAMP := $(VENV)/.installed

.PHONY: setup setup-comedi demo demo-comedi test clean

setup: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/setup.cfg src/$(p)/package.xml)
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	$(VENV)/bin/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	touch $(STAMP)

# Both graphs in lockstep (the DLR run ends with the diagnosis of its own recording), then
# 30 s of the DLR graph in realtime, the 1 ms chain as one loop, with its timing figures.
demo: $(STAMP)
	$(VENV)/bin/hand_demo
	$(VENV)/bin/dlr_demo
	$(VENV)/bin/python bench/soak.py --config config/dlr_joint.yaml --minutes 0.5

# The DLR graph on the comedi backend, through a comedilib stand-in compiled here (cc)
# whose board is the simulated plant: the binding code that drives a real Sensoray 626.
demo-comedi: $(STAMP)
	$(VENV)/bin/dlr_demo --board comedi-stub

# For a real board: comedilib from Debian (the comedi backend loads libcomedi.so.0).
setup-comedi: $(STAMP)
	apt-get install -y libcomedi0 || { echo "apt-get failed: run as root, after apt-get update" >&2; exit 1; }

# Two workers: most tests wait on a graph's processes or on DDS, and on two cores the suite
# takes about half as long (docs/benchmarks.md); each worker has a ROS domain of its own.
test: $(STAMP)
	$(VENV)/bin/python -m pytest -n 2

clean:
	rm -rf $(VENV) runs/*/
