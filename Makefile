# make demo   — set up a fresh machine, render the demo scenario, run and score the baseline tracker
# make test   — set up if needed (also Chromium for the browser test), run the whole test suite
# make mutants — mutation testing of the modules behind the numbers (docs/testing.md; not CI, ~25 min)
SHELL := /bin/bash
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
SYSTEM_PACKAGES := libegl1 libegl-mesa0 libgl1-mesa-dri libosmesa6
TEST_SYSTEM_PACKAGES := chromium

.PHONY: demo test bench system-deps test-system-deps venv clean mutants

# apt_install(packages, what, extra apt-get options): install the missing ones when root, else print the command
define apt_install
	@missing=""; for p in $(1); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  if [ "$$(id -u)" = 0 ]; then echo "installing$$missing"; apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq $(3) $$missing >/dev/null; \
	  else echo "$(2) missing:$$missing — run: sudo apt-get install $(3)$$missing"; fi; \
	fi
endef

system-deps:
	$(call apt_install,$(SYSTEM_PACKAGES),OpenGL platform packages,)

# Debian's chromium for the bench page's browser test (tests/tracker/test_bench_page.py, driven by
# Playwright from requirements.txt; skipped without it).  ~125 MB, ~45 s on a fresh machine.
test-system-deps:
	$(call apt_install,$(TEST_SYSTEM_PACKAGES),the browser test's Chromium,--no-install-recommends)

$(STAMP): pyproject.toml requirements.txt
	python3 -m venv $(VENV)
	$(PY) -m pip install -q --upgrade pip
	$(PY) -m pip install -q -r requirements.txt
	# pyrender 0.1.45 pins PyOpenGL==3.1.0 (breaks OSMesa and Python 3.12); trackeval and the
	# anchor trackers' trackers 2.6.1 require opencv-python (collides with opencv-python-headless):
	# all three without their pins (their other requirements are in requirements.txt).
	$(PY) -m pip install -q --no-deps pyrender==0.1.45 trackeval==1.3.0 trackers==2.6.1
	$(PY) -m pip install -q --no-deps -e .
	touch $(STAMP)

venv: system-deps $(STAMP)

demo: venv
	$(VENV)/bin/synth render scenarios/demo.yaml -o runs/demo --preview
	$(VENV)/bin/tracker run runs/demo --method kalman2d -o runs/demo/tracks/kalman2d
	$(VENV)/bin/tracker eval runs/demo runs/demo/tracks/kalman2d
	@echo "outputs: runs/demo (video.mp4, preview.mp4, ground_truth.jsonl, masks/, gt/gt.txt), runs/demo/tracks/kalman2d (tracks.jsonl, metrics.json)"

# the suite on TEST_WORKERS processes (pytest-xdist; a test file stays on one worker, so the scenario
# tests that share a method's run share its worker; renders are locked per cache entry)
TEST_WORKERS ?= 2
test: venv test-system-deps
	$(PY) -m pytest -q -n $(TEST_WORKERS) --dist loadfile

# One mutmut run per module (the scenario: its seeded draws only); `mutmut results`
# lists the survivors, `mutmut show NAME` shows one.  Working directory: mutants/.
MUTANT_GROUPS ?= synth.vehicle.* synth.lens.* synth.raycast.* synth.motion.* synth.camera.* \
	synth.run.boxes.* synth.run.mot.* synth.run.kitti.* synth.run.records.* tracker.eval.matching.* tracker.eval.scoring.* tracker.eval.evaluate.* \
	synth.groundtruth.* synth.scenario.draws.* synth.scenario.vehicles.x_read_vehicles__* \
	synth.scenario.vehicles.x_read_vehicle__* synth.scenario.vehicles.x_read_shape__* \
	synth.plates.x_random_plate_text__*
mutants: venv
	$(PY) -m pip install -q mutmut==3.10.0
	set -f; for g in $(MUTANT_GROUPS); do $(VENV)/bin/mutmut run "$$g" || exit 1; done
	$(VENV)/bin/mutmut results

bench: venv
	$(PY) -m synth.bench

clean:
	rm -rf runs report .cache .pytest_cache mutants
