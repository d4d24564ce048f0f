# Two commands: `make demo` runs the DLR joint graph then the UB Hand 3 graph, `make test`
# runs the test suite.
# Each sets up .venv (Python 3.11, pinned requirements, the five packages) on first use;
# after that the set-up is a no-op until requirements.txt or a package's metadata change.
PYTHON ?= python3.11
VENV := .venv
PACKAGES := ubhand_description node_support supervisor daq_bridge tendon_sim ubhand_control ubhand_bringup
STAMP := $(VENV)/.installed

.PHONY: setup setup-comedi demo demo-comedi test clean

setup: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/setup.cfg src/$(p)/package.xml)
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	$(VENV)/bin/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	touch $(STAMP)

# The DLR run last: the demo ends with the diagnosis of its own recording.
demo: $(STAMP)
	$(VENV)/bin/hand_demo
	$(VENV)/bin/dlr_demo

# The DLR graph on the comedi backend, through a comedilib stand-in compiled here (cc)
# whose board is the simulated plant: the binding code that drives a real Sensoray 626.
demo-comedi: $(STAMP)
	$(VENV)/bin/dlr_demo --board comedi-stub

# For a real board: comedilib from Debian (the comedi backend loads libcomedi.so.0).
setup-comedi: $(STAMP)
	apt-get install -y libcomedi0 || { echo "apt-get failed: run as root, after apt-get update" >&2; exit 1; }

test: $(STAMP)
	$(VENV)/bin/python -m pytest

clean:
	rm -rf $(VENV) runs/*/
