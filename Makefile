# Two commands: `make demo` runs the DLR joint graph, `make test` runs the test suite.
# Each sets up .venv (Python 3.11, pinned requirements, the five packages) on first use;
# after that the set-up is a no-op until requirements.txt or a package's metadata change.
PYTHON ?= python3.11
VENV := .venv
PACKAGES := ubhand_description supervisor daq_bridge tendon_sim ubhand_control
STAMP := $(VENV)/.installed

.PHONY: setup demo test clean

setup: $(STAMP)

$(STAMP): requirements.txt $(foreach p,$(PACKAGES),src/$(p)/setup.py src/$(p)/setup.cfg src/$(p)/package.xml)
	test -x $(VENV)/bin/python || $(PYTHON) -m venv $(VENV)
	$(VENV)/bin/python -m pip install --quiet -r requirements.txt
	$(VENV)/bin/python -m pip install --quiet --no-deps --no-build-isolation $(foreach p,$(PACKAGES),-e src/$(p))
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/dlr_demo

test: $(STAMP)
	$(VENV)/bin/python -m pytest

clean:
	rm -rf $(VENV) runs/*.mcap
