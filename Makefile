# interaction_segmenter — every entry point a newcomer or CI needs.
#   make setup   build .venv (ROS 2 Jazzy wheels, interface package, this package)
#   make test    lint + the whole pytest suite (sets up first when needed)
#   make test-fast  the tests that start no process and join no DDS graph (the edit loop)
#   make demo    the main job on the shipped data
#   make bench   benchmarks (print their figures; not part of make test)

VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.setup-complete
SOURCES := requirements.txt constraints.txt setup.py setup.cfg package.xml \
           tools/setup_venv.sh tools/fix_wheel_cmake_paths.py \
           msg_defs/CMakeLists.txt msg_defs/package.xml $(wildcard msg_defs/msg/*.msg) \
           $(wildcard tools/venv_msgs/tf2_msgs/*.* tools/venv_msgs/tf2_msgs/msg/*.msg)
LINTED  := interaction_segmenter test tools setup.py $(wildcard launch/*.py)

.PHONY: setup test test-fast lint pytest demo bench soak bags constraints clean distclean

setup: $(STAMP)

$(STAMP): $(SOURCES)
	@bash tools/setup_venv.sh

lint: $(STAMP)
	$(VENV)/bin/ruff check $(LINTED)
	$(VENV)/bin/ruff format --check $(LINTED)
	$(VENV)/bin/lint-imports --no-cache
	$(VENV)/bin/mypy interaction_segmenter

pytest: $(STAMP)
	$(PY) -m pytest

test: lint pytest

# No DDS, no processes started by the test itself, nothing marked slow.
test-fast: $(STAMP)
	$(PY) -m pytest -m "not ros and not process and not slow"

demo: $(STAMP)
	$(PY) -m interaction_segmenter.commands.demo

# python-crfsuite and tslearn are only baselines of benchmarks (CRF training, DTW): not project
# dependencies.
bench: $(STAMP)
	$(PY) -m pip install --quiet python-crfsuite==0.9.12 tslearn==0.10.0
	$(PY) -m pytest test/bench -s -p no:cacheprovider -o addopts="--import-mode=importlib"

# The long run with injected faults (15 min; SOAK_MINUTES=2 for a short one): not in make test.
SOAK_MINUTES ?= 15
soak: $(STAMP)
	$(PY) test/bench/soak.py --minutes $(SOAK_MINUTES)

bags: $(STAMP)
	$(VENV)/bin/interaction-segmenter simulate --shipped-set --out bags

constraints: $(STAMP)
	@echo "# Full set of transitive versions CI tested (pip -c). Regenerate with: make constraints" > constraints.txt
	$(PY) -m pip freeze --exclude-editable | grep -E '^[A-Za-z0-9_.-]+==' >> constraints.txt

clean:
	rm -rf build .pytest_cache .mypy_cache .ruff_cache

distclean: clean
	rm -rf $(VENV) $(VENV).broken
