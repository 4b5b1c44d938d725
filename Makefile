# Two commands on a fresh machine:
#   make all    set up .venv (and libusb for Open3D) and run `snakemake -j2 all`
#   make test   set up .venv and run the test suite
VENV ?= .venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)

.PHONY: all test setup

all: setup
	$(VENV)/bin/snakemake -j2 all

test: setup
	$(VENV)/bin/pytest

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml tools/setup.sh
	bash tools/setup.sh "$(VENV)" "$(PYTHON)"
	touch $@
