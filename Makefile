# HeadForge. Two commands for a newcomer: `make demo` and `make test` (both set everything up).
SHELL := /bin/bash
.DELETE_ON_ERROR:
.SECONDARY:

PYTHON   ?= python3
VENV     := .venv
PY       := $(VENV)/bin/python
HF       := $(VENV)/bin/headforge
MAKEHUMAN ?= ../shared/assets/makehuman
SUBJECT  ?= data/examples/example
OUT      ?= out/model
APT_PKGS := python3 python3-venv ca-certificates libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri libusb-1.0-0 libosmesa6 espeak-ng

export OMP_NUM_THREADS ?= 2

.PHONY: setup sysdeps demo test bench generic-head generic-adt example-subject model batch clean fuzz

GENERIC_ADT := data/generic_head/generic_head.adt

setup: sysdeps $(VENV)/.stamp $(GENERIC_ADT)

# apt packages: installed only when missing, and only as root (otherwise we say what is missing).
sysdeps:
	@missing=$$(for p in $(APT_PKGS); do dpkg-query -W -f='$${Status}\n' $$p 2>/dev/null | grep -q "ok installed" || echo $$p; done); \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then \
	    echo "installing system packages: $$missing"; \
	    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $$missing >/dev/null; \
	  else echo "warning: missing system packages (run as root to install): $$missing"; fi; \
	fi

$(VENV)/.stamp: pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -e '.[dev]'
	@touch $@

test: setup
	$(PY) -m pytest

fuzz: setup
	HYPOTHESIS_PROFILE=long $(PY) -m pytest tests -k fuzz

bench: setup
	$(PY) bench/run.py

generic-head: setup
	$(PY) tools/build_generic_head.py --makehuman $(MAKEHUMAN) -o data/generic_head --renders docs

# the generic head's own ADT (reads data/generic_head, so run it after generic-head; not a prerequisite of it).
# It is generated, not tracked (2.2 MB; deterministic, byte-identical on a rebuild, ~5 s): setup makes it
# when it is missing, `make generic-adt` remakes it after a change to tools/generic_adt or the synthesizer.
BUILD_GENERIC_ADT = $(PY) tools/build_generic_adt.py --makehuman $(MAKEHUMAN) -o $(GENERIC_ADT)

$(GENERIC_ADT): | $(VENV)/.stamp
	$(BUILD_GENERIC_ADT)

generic-adt: sysdeps $(VENV)/.stamp
	$(BUILD_GENERIC_ADT)

# The small synthetic subject `make demo` builds (docs/synth.md, "Example subject"): coarse scan,
# 1600x1200 JPEG photos, seven motions at full amplitude, 6-digit OBJ exports, no capture scans.
EXAMPLE_KEYS := open_jaw,raise_l_cornerlip,raise_r_cornerlip,close_t_l_eyelid,close_t_r_eyelid,expression:joy,viseme:aa
example-subject: setup
	$(HF) synth -n 1 --seed 1 --name example -o data/examples --scan-step-deg 1.5 \
	  --photo-format jpg --photo-size 1600x1200 --amplitudes 1.0 --keys $(EXAMPLE_KEYS) \
	  --no-capture-scans --export-formats obj --export-digits 6 --dense 4

demo: setup
	$(HF) demo -o out/demo

model: setup
	$(HF) build $(SUBJECT) -o $(OUT)

batch: setup
	$(HF) batch $(or $(ROOT),data/examples) -o $(or $(OUTROOT),out/batch)

clean:
	rm -rf out build
