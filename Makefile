# HeadForge. Two commands for a newcomer: `make demo` and `make test` (both set everything up).
SHELL := /bin/bash
.DELETE_ON_ERROR:
.SECONDARY:

PYTHON   ?= python3
VENV     := .venv
PY       := $(VENV)/bin/python
HF       := $(VENV)/bin/headforge
MAKEHUMAN ?= headmodel/data/makehuman
EXAMPLES := pipeline/data/examples
SUBJECT  ?= $(EXAMPLES)/example
OUT      ?= out/model
APT_PKGS := python3 python3-venv ca-certificates libgl1 libegl1 libegl-mesa0 libgl1-mesa-dri libusb-1.0-0 libosmesa6 chromium espeak-ng

export OMP_NUM_THREADS ?= 2

.PHONY: setup sysdeps demo test bench generic-head generic-adt example-subject model batch clean fuzz lock wheel node-tools viewer-bundle

GENERIC_ADT := headmodel/data/generic_head/generic_head.adt
LOCK := requirements.lock
# The face landmarks of the photo fit's feature start (fitting/photo/face_features.py), installed without
# its declared dependencies: they pull the non-headless OpenCV, which would shadow the headless one, and
# jax, which its face mesh does not use; what the face mesh needs (absl-py, flatbuffers, protobuf) is in
# pyproject.toml and the lock.
MEDIAPIPE := mediapipe==0.10.14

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

# The environment CI tested: every package at the version in requirements.lock (made by `make lock`),
# then the project itself, editable, with nothing more resolved.
$(VENV)/.stamp: pyproject.toml $(LOCK)
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -U pip
	$(PY) -m pip install -q -r $(LOCK)
	$(PY) -m pip install -q --no-deps $(MEDIAPIPE)
	$(PY) -m pip install -q --no-deps -e .
	@touch $@

# Re-resolve the newest versions pyproject.toml allows, in a scratch environment, and write them down.
# Upgrade: `make lock`, then `make test`, and commit requirements.lock if it passes.
lock:
	rm -rf build/lock-venv && $(PYTHON) -m venv build/lock-venv
	build/lock-venv/bin/python -m pip install -q -U pip
	build/lock-venv/bin/python -m pip install -q '.[dev]'
	{ echo "# pip constraints: the versions make test passed with (make lock regenerates; README: Upgrading)"; \
	  build/lock-venv/bin/python -m pip freeze --exclude headforge --exclude $(firstword $(subst ==, ,$(MEDIAPIPE))) \
	  | LC_ALL=C sort -f; } > $(LOCK).tmp
	mv $(LOCK).tmp $(LOCK)
	rm -rf build/lock-venv

# A wheel of the project with its package data (generic head, generic ADT, MakeHuman assets, example subject).
wheel: setup
	rm -rf build/wheel && $(PY) -m pip wheel -q --no-deps -w build/wheel .

test: setup node-tools
	$(VENV)/bin/lint-imports
	$(PY) -m pytest

# the web viewer's page script (pipeline/viewer/static/headforge-viewer.js, committed): three.js at a
# pinned version and the page's sources (pipeline/viewer/src) in one classic script, so file:// works
VIEWER_NPM := three@0.187.0 esbuild@0.28.2

# into .node/, for the tests: the Khronos glTF validator, and three + esbuild, with which a test rebuilds
# the viewer bundle and compares it with the committed one (node and npm from Debian when missing, as
# root; without them those tests skip and say why)
GLTF_VALIDATOR := gltf-validator@2.0.0-dev.3.10
node-tools:
	@if [ -d .node/node_modules/gltf-validator ] && [ -d .node/node_modules/three ] && [ -x .node/node_modules/.bin/esbuild ]; then exit 0; fi; \
	if ! command -v npm >/dev/null && [ "$$(id -u)" = 0 ]; then \
	  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends nodejs npm >/dev/null || true; fi; \
	if command -v npm >/dev/null; then npm install -s --no-audit --no-fund --prefix .node $(GLTF_VALIDATOR) $(VIEWER_NPM) \
	  || echo "warning: npm could not install $(GLTF_VALIDATOR) $(VIEWER_NPM); the validator and bundle tests will skip"; \
	else echo "warning: no node/npm: the glTF validator and viewer bundle tests will skip"; fi
viewer-bundle:
	npm install -s --no-audit --no-fund --prefix .node $(VIEWER_NPM)
	NODE_PATH=.node/node_modules .node/node_modules/.bin/esbuild pipeline/viewer/src/main.js --bundle \
	  --format=iife --minify --target=es2020 --legal-comments=eof --log-level=warning \
	  --outfile=pipeline/viewer/static/headforge-viewer.js
	cp .node/node_modules/three/LICENSE pipeline/viewer/static/THREE_LICENSE

# >= 10,000 mutated files per parser (tests/reliability/test_fuzz.py; counts printed and in
# out/fuzz_counts.json), then the other fuzz tests at the long profile
fuzz: setup
	HYPOTHESIS_PROFILE=long $(PY) -m pytest tests/reliability/test_fuzz.py
	HYPOTHESIS_PROFILE=long $(PY) -m pytest tests -k "fuzz and not test_reliability_fuzz"

bench: setup
	$(PY) bench/run.py

generic-head: setup
	$(PY) tools/build_generic_head.py --makehuman $(MAKEHUMAN) -o headmodel/data/generic_head --renders docs

# the generic head's own ADT (reads the generic head, so run it after generic-head; not a prerequisite of it).
# Not tracked (2.2 MB): made from the tracked generic head and MakeHuman data by `make setup` when missing
# or older than its builder (~10 s; deterministic, byte-identical on a rebuild, a test checks that), and
# shipped in the wheel.  `make generic-adt` remakes it after a change to the synthesizer.
$(GENERIC_ADT): $(VENV)/.stamp tools/build_generic_adt.py $(wildcard adt_synthesis/generic_adt/*.py)
	$(PY) tools/build_generic_adt.py --makehuman $(MAKEHUMAN) -o $@

generic-adt: sysdeps $(VENV)/.stamp
	$(PY) tools/build_generic_adt.py --makehuman $(MAKEHUMAN) -o $(GENERIC_ADT)

# The small synthetic subject `make demo` builds (docs/synth.md, "Example subject"): coarse scan,
# 1600x1200 JPEG photos, seven motions at full amplitude, 6-digit OBJ exports, no capture scans.
EXAMPLE_KEYS := open_jaw,raise_l_cornerlip,raise_r_cornerlip,close_t_l_eyelid,close_t_r_eyelid,expression:joy,viseme:aa
example-subject: setup
	$(HF) synth -n 1 --seed 1 --name example -o $(EXAMPLES) --scan-step-deg 1.5 \
	  --photo-format jpg --photo-size 1600x1200 --amplitudes 1.0 --keys $(EXAMPLE_KEYS) \
	  --no-capture-scans --export-formats obj --export-digits 6 --dense 4

demo: setup
	$(HF) demo -o out/demo

model: setup
	$(HF) build $(SUBJECT) -o $(OUT)

batch: setup
	$(HF) batch $(or $(ROOT),$(EXAMPLES)) -o $(or $(OUTROOT),out/batch)

clean:
	rm -rf out build
