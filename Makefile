# roadest-can: the two set-up commands are `make demo` and `make test`.
# Everything a fresh clone needs is installed from here (venv in .venv, Debian packages via apt).
SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed
# Debian packages the tests use: can-utils (candump/canplayer/cangen/cansend as real peers),
# qemu + busybox for the vcan VM (tools/roadest_vm), systemd for systemd-analyze (unit verification/security), gcc
# and the Python headers for the mypyc-compiled hot path.
APT_PACKAGES := can-utils qemu-system-x86 busybox-static systemd gcc python3-dev
CONTAINER_APT_PACKAGES := podman debootstrap
SYSTEMD_APT_PACKAGES := debootstrap

.PHONY: all venv venv-mf4 test-mf4 deps sysdeps demo test test-unit test-vcan lint fuzz bench paper test-container \
	test-systemd clean

all: test

$(STAMP): pyproject.toml setup.py
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip 'setuptools>=77'
	ROADEST_CAN_COMPILE=0 $(PY) -m pip install --quiet -e '.[sim,test,bench,fleet]'
	touch $@

# The hot path compiled with mypyc, in place (roadest_can/buildinfo.py lists the modules). Redone
# whenever a source changes: an extension older than its .py would run instead of the edit.
# ROADEST_CAN_COMPILE=0 make ... keeps everything interpreted (the extensions are removed).
COMPILE_MODE := $(or $(ROADEST_CAN_COMPILE),auto)
COMPILED := $(VENV)/.compiled-$(COMPILE_MODE)
SOURCES := $(shell find roadest_can -name '*.py') setup.py mypyc.ini
$(COMPILED): $(STAMP) $(SOURCES)
	rm -f $(VENV)/.compiled-*
	@if [ "$(COMPILE_MODE)" = 0 ]; then \
	  find roadest_can -name '*.so' -delete; rm -f roadest_can/_compiled_sources.json; \
	else \
	  echo "compiling the hot path with mypyc (about 30 s)"; \
	  find roadest_can -name '*.so' -delete; \
	  ROADEST_CAN_COMPILE=$(COMPILE_MODE) $(PY) setup.py --quiet build_ext --inplace \
	    > $(VENV)/compile.log 2>&1 || { cat $(VENV)/compile.log; exit 1; }; \
	fi
	touch $@

venv: $(STAMP) $(COMPILED)

# MF4 logs need python-can's mf4 extra (asammdf), which makes `import can` import asammdf and
# pandas (1.2 s more start-up for the daemon). So it lives in an overlay venv of its own: .venv's
# packages plus asammdf, used only by the MF4 tests (make test runs them there).
VENV_MF4 := .venv-mf4
MF4_STAMP := $(VENV_MF4)/.installed
$(MF4_STAMP): $(STAMP)
	test -x $(VENV_MF4)/bin/python || $(PYTHON) -m venv $(VENV_MF4)
	$(VENV_MF4)/bin/python -c 'import sysconfig, pathlib, sys; base = sys.argv[1]; \
	  pathlib.Path(sysconfig.get_paths()["purelib"], "_roadest_base_venv.pth").write_text( \
	  f"import site; site.addsitedir({base!r})\n")' \
	  "$$($(PY) -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')"
	$(VENV_MF4)/bin/python -m pip install --quiet 'python-can[mf4]>=4.3'
	touch $@

venv-mf4: $(MF4_STAMP)

# Installs the Debian packages if a command is missing (root, or sudo when available).
sysdeps:
	@missing=""; \
	command -v candump >/dev/null || missing="$$missing can-utils"; \
	command -v qemu-system-x86_64 >/dev/null || missing="$$missing qemu-system-x86"; \
	test -x /bin/busybox || missing="$$missing busybox-static"; \
	command -v systemd-analyze >/dev/null || missing="$$missing systemd"; \
	command -v cc >/dev/null || missing="$$missing gcc libc6-dev"; \
	$(PYTHON) -c 'import os, sysconfig, sys; sys.exit(not os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h")))' \
	  || missing="$$missing python3-dev"; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $$missing; \
	fi

deps: sysdeps venv

demo: venv
	$(VENV)/bin/roadest-can demo

# Every test: unit, in-process bus, and the vcan tests (natively or inside the project's VM).
# The container image test (root, podman) and the systemd guest's tests (root, debootstrap) are
# their own targets, run by CI after this one. The unit tests run on every core (pytest-xdist,
# one process each; the tests share no files or ports), the vcan tests after them in one session,
# since they share one VM boot.
TEST_WORKERS ?= auto
test: deps lint venv-mf4
	$(PY) -m pytest -q -n $(TEST_WORKERS) -m "not vcan and not podman and not systemd"
	$(VENV_MF4)/bin/python -m pytest -q -n $(TEST_WORKERS) $(MF4_TESTS)
	$(PY) -m pytest -q -m vcan

# The log-format and LocalCluster fleet tests again with asammdf installed: MF4 logs recognised and
# replayed by the fleet byte-identically to replay.
MF4_TESTS := tests/fleet/test_logformat.py tests/fleet/test_local_cluster.py
test-mf4: venv venv-mf4
	$(VENV_MF4)/bin/python -m pytest -q -n $(TEST_WORKERS) $(MF4_TESTS)

test-unit: venv
	$(PY) -m pytest -q -n $(TEST_WORKERS) -m "not vcan and not podman and not systemd"

test-vcan: deps
	$(PY) -m pytest -q -m vcan

# Fuzzing with hypothesis, 10,000 random inputs per target (make test runs a few hundred, fixed):
# the log readers (candump text and every format replay reads), the gate, the signal-map loader.
# A failure prints its input: keep it in tests/fuzz/corpus/ (tests/fuzz/corpus/README.md).
FUZZ_EXAMPLES ?= 10000
fuzz: venv
	ROADEST_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q tests/fuzz
	ROADEST_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) $(PY) -m pytest -q tests/protocol/test_gate_fuzz.py

lint: venv
	$(VENV)/bin/ruff check roadest_can tools tests benchmarks setup.py
	$(VENV)/bin/ruff format --check roadest_can tools tests benchmarks setup.py
	$(VENV)/bin/mypy  # strict (pyproject.toml [tool.mypy]): the package and tools/roadest_vm

bench: venv
	$(PY) benchmarks/run.py --out benchmarks/results.json --report docs/results/benchmarks.md

paper: venv
	$(VENV)/bin/roadest-can paper --out docs/results

# The container image, built with podman from a locally debootstrapped base (no registry here).
test-container: venv
	@command -v podman >/dev/null && command -v debootstrap >/dev/null || { \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $(CONTAINER_APT_PACKAGES); }
	$(PY) -m pytest -q -m podman tests/deploy

# The gateway under a real systemd (PID 1) in the project's VM, installed from its wheel, on vcan0
# (tests/systemd, docs/deploy.md). Root: the guest's root file system is made with debootstrap.
test-systemd: deps
	@command -v debootstrap >/dev/null || { \
	  SUDO=""; [ "$$(id -u)" = 0 ] || SUDO=sudo; \
	  $$SUDO apt-get update -qq && \
	  DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq --no-install-recommends $(SYSTEMD_APT_PACKAGES); }
	$(PY) -m pytest -q -m systemd tests/systemd

clean:
	rm -rf $(VENV) $(VENV_MF4) .pytest_cache .mypy_cache .ruff_cache build *.egg-info
	find roadest_can -name '*.so' -delete; rm -f roadest_can/_compiled_sources.json
