# Two commands on a fresh machine:
#   make all    set up .venv (and libusb for Open3D) and run `snakemake -j2 all`
#   make test   set up .venv and run the test suite
#   make lint   set up .venv and check the code (ruff) and the rule files' format (snakefmt), as CI does
#   make report after `make all`: the HTML report results/<dataset>/report.html (figures and table CSVs)
VENV ?= .venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)

.PHONY: all test lint report setup

all: setup
	$(VENV)/bin/snakemake -j2 all

test: setup
	$(VENV)/bin/pytest

# The dataset name comes from the merged config (DATASET=... for another one, with SNAKEMAKE_ARGS=--configfile ...).
DATASET ?= $(shell sed -n 's/^dataset: *//p' config/config.yaml)

report: setup
	$(VENV)/bin/snakemake $(SNAKEMAKE_ARGS) --report results/$(DATASET)/report.html all

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/snakefmt --check Snakefile workflow/rules/

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml tools/setup.sh
	bash tools/setup.sh "$(VENV)" "$(PYTHON)"
	touch $@
