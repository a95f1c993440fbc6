# silo_dolfinx: `make demo` and `make test` bootstrap everything they need.
#
# The dolfinx wheel needs Python >= 3.12. PYTHON=... picks the interpreter; otherwise the first
# of python3.14/3.13/3.12/python3 that actually runs and is >= 3.12, then pyenv's versions.

SHELL := /bin/bash
VENV := .venv
VPY := $(VENV)/bin/python
MPIEXEC := $(VENV)/bin/mpiexec
NP ?= 2
# pytest workers of the serial half (each a one-rank process): one per core.
JOBS ?= 2
# One thread per MPI rank: 2 ranks on 2 cores.
export OMP_NUM_THREADS := 1
export OPENBLAS_NUM_THREADS := 1
export MPLBACKEND := Agg

CHECK_PY := import sys; sys.exit(0 if sys.version_info >= (3, 12) else 1)
ifdef PYTHON
BOOT_PYTHON := $(shell "$(PYTHON)" -c '$(CHECK_PY)' >/dev/null 2>&1 && command -v "$(PYTHON)")
BOOT_ERROR := PYTHON=$(PYTHON) does not run or is older than 3.12
else
BOOT_PYTHON := $(shell for p in python3.14 python3.13 python3.12 python3 \
	$${PYENV_ROOT:-$$HOME/.pyenv}/versions/3.1[2-9]*/bin/python3; do \
	  if "$$p" -c '$(CHECK_PY)' >/dev/null 2>&1; then command -v "$$p"; break; fi; done)
BOOT_ERROR := no Python >= 3.12 found (tried python3.14, python3.13, python3.12, python3 and pyenv versions); set PYTHON=/path/to/python3.12
endif

.PHONY: all venv demo test test-serial test-mpi lint clean

all: test

$(VENV)/.installed: pyproject.toml
	@test -n "$(BOOT_PYTHON)" || { echo "error: $(BOOT_ERROR)" >&2; exit 1; }
	@echo "Using $(BOOT_PYTHON) ($$($(BOOT_PYTHON) --version))"
	test -x $(VPY) || $(BOOT_PYTHON) -m venv $(VENV)
	$(VPY) -m pip install --quiet -e ".[fenicsx,test]"
	@touch $@

venv: $(VENV)/.installed

demo: venv
	$(MPIEXEC) -n $(NP) $(VPY) scripts/silo.py --out results/silo

test: test-serial test-mpi

test-serial: venv
	timeout 900 $(VPY) -m pytest -q -n $(JOBS) tests

test-mpi: venv
	timeout 900 $(MPIEXEC) -n $(NP) $(VPY) -m pytest -q tests

lint: venv
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .

clean:
	rm -rf $(VENV) results
