# pam-ftc: derivation, code generation and verification of the paper's controller.
# Every target bootstraps .venv from pyproject.toml on first use; nobody runs pip by hand.

PYTHON3 ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
PARAMS  ?= params/paper.toml

.PHONY: all verify regenerate simulate campaign bench check-generated firmware pil fuzz cppcheck test clean distclean help

all: verify regenerate simulate  ## the main job: verify the paper, regenerate the C, simulate Section 5

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(STAMP): pyproject.toml
	@$(PYTHON3) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "error: Python >= 3.11 is needed (found " + sys.version.split()[0] + ")")'
	@echo "bootstrapping $(VENV) from pyproject.toml (first run only)"
	$(PYTHON3) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

verify: $(STAMP)  ## derive and check every claim of the paper; write generated/derivation/
	$(PY) -m derivation --params $(PARAMS)

regenerate: $(STAMP)  ## generate the controller's C into generated/c and generated/c_f32
	$(PY) -m codegen --params $(PARAMS)

simulate: $(STAMP)  ## Section 5 reproduced: build/figures/, build/summary.json and summary.md
	$(PY) -m simulation --params $(PARAMS)

campaign: $(STAMP)  ## fault campaigns on Dask: [campaign] scenarios, both regressors -> build/campaign/
	$(PY) -m simulation.campaign --params $(PARAMS)

bench: $(STAMP)  ## benchmarks: step instructions (callgrind) and ns/call vs baselines, closed loop, tool times
	$(PY) -m bench --out build/bench.json

# Cortex-M4F cross build and processor-in-the-loop on QEMU (Debian: gcc-arm-none-eabi
# libnewlib-arm-none-eabi qemu-system-arm); the commands say how to install what is missing.
firmware: $(STAMP)  ## cross-build generated/c_f32 for the Cortex-M4F; size/stack report in build/firmware/
	$(PY) -m firmware build

pil: $(STAMP)  ## processor-in-the-loop on an emulated Cortex-M4: bit-exactness and instructions per step
	$(PY) -m firmware pil

fuzz: $(STAMP)  ## libFuzzer over pam_ftc_step, both builds, >= 10^6 executions each (clang, libclang-rt-14-dev)
	$(PY) fuzz/run.py

cppcheck: $(STAMP)  ## cppcheck --enable=all with the MISRA addon over generated/ (0 errors)
	$(PY) tools/cppcheck_report.py

check-generated: $(STAMP)  ## fail (with the diff) if generated/ differs from what the generators write
	$(PY) -m derivation --quiet --check --params $(PARAMS)
	$(PY) -m codegen --check --params $(PARAMS)

test: $(STAMP) check-generated  ## run the test suite (includes check-generated)
	$(PY) -m pytest -q

clean:  ## remove build outputs and caches (keeps .venv)
	rm -rf build .pytest_cache *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean  ## also remove the virtual environment
	rm -rf $(VENV)
