# pam-ftc: derivation, code generation and verification of the paper's controller.
# Every target bootstraps .venv from pyproject.toml on first use; nobody runs pip by hand.

PYTHON3 ?= python3
VENV    := .venv
PY      := $(VENV)/bin/python
STAMP   := $(VENV)/.installed
# The params file of every target. params/paper.toml (the paper's Section 5) is the committed reference and
# writes generated/ (and build/); any other file writes under build/<its stem>/ and never touches generated/.
PARAMS  ?= params/paper.toml
REFERENCE := params/paper.toml
# STRICT=1: every tool exits 3 (nothing written) when the params file draws plausibility warnings.
STRICT  ?=
ARGS    := --params $(PARAMS)$(if $(STRICT), --strict)

.PHONY: all verify regenerate simulate campaign bench check-generated firmware pil fuzz cppcheck prove test system-deps clean distclean help

all: verify regenerate simulate  ## the main job: verify the paper, regenerate the C, simulate the params file's scenario (PARAMS=F: build/<stem>/)

help:  ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/'

$(STAMP): pyproject.toml
	@$(PYTHON3) -c 'import sys; sys.exit(0 if sys.version_info >= (3, 11) else "error: Python >= 3.11 is needed (found " + sys.version.split()[0] + ")")'
	@echo "bootstrapping $(VENV) from pyproject.toml (first run only)"
	$(PYTHON3) -m venv $(VENV)
	$(PY) -m pip install --quiet --disable-pip-version-check -e '.[test]'
	@touch $@

verify: $(STAMP)  ## derive and check every claim of the paper; write generated/derivation/ (PARAMS=F: build/<stem>/derivation/)
	$(PY) -m derivation $(ARGS)

regenerate: $(STAMP)  ## generate the controller's C into generated/c and generated/c_f32 (PARAMS=F: build/<stem>/c*)
	$(PY) -m codegen $(ARGS)

simulate: $(STAMP)  ## the scenario in closed loop: build/figures/, build/summary.json, summary.md (PARAMS=F: build/<stem>/)
	$(PY) -m simulation $(ARGS)

campaign: $(STAMP)  ## fault campaigns on Dask: [campaign] scenarios, both regressors -> build/campaign/ (PARAMS=F: build/<stem>/campaign/)
	$(PY) -m simulation.campaign $(ARGS)

bench: $(STAMP)  ## benchmarks: step instructions (callgrind) and ns/call vs baselines, closed loop, tool times -> build/bench.json
	$(PY) -m bench $(ARGS)

# Cortex-M4F cross build and processor-in-the-loop on QEMU (Debian: gcc-arm-none-eabi
# libnewlib-arm-none-eabi qemu-system-arm); the commands say how to install what is missing.
firmware: $(STAMP)  ## cross-build both precisions for the Cortex-M4F and Cortex-M3: the target matrix (sizes, stack, task stack, instructions per step) in build/firmware/report.json, printed as a table (PARAMS=F: build/<stem>/firmware/)
	$(PY) -m firmware build $(ARGS)

pil: $(STAMP)  ## processor-in-the-loop on an emulated Cortex-M4: bit-exactness, instructions per step, and the default-flags (FMA) build's measured difference
	$(PY) -m firmware pil $(ARGS)

fuzz: $(STAMP)  ## libFuzzer over pam_ftc_step, both builds, >= 10^6 executions each (clang, libclang-rt-14-dev)
	$(PY) fuzz/run.py $(ARGS)

cppcheck: $(STAMP)  ## cppcheck --enable=all with the MISRA addon over the generated C (0 errors)
	$(PY) tools/cppcheck_report.py $(ARGS)

prove: $(STAMP)  ## Frama-C Eva + WP over both builds, every input: no run-time errors and the ACSL contract; prints N/N properties proven (exit 0 only if all)
	$(PY) -m prove $(ARGS)

check-generated: $(STAMP)  ## fail (with the diff) if generated/ differs from what the generators write
	$(PY) -m derivation --quiet --check --params $(REFERENCE)
	$(PY) -m codegen --check --params $(REFERENCE)

system-deps:  ## install the Debian tools make test needs, when missing (apt-get, as root)
	@bash tools/system-deps.sh

test: system-deps $(STAMP) check-generated  ## install what is missing, then run the test suite (includes check-generated)
	$(PY) -m pytest -q -n 2 --dist loadfile  # two workers (CI has 2 cores); a test file stays on one worker

clean:  ## remove build outputs and caches (keeps .venv)
	rm -rf build .pytest_cache *.egg-info
	find . -path ./$(VENV) -prune -o -name __pycache__ -type d -prune -exec rm -rf {} +

distclean: clean  ## also remove the virtual environment
	rm -rf $(VENV)
