# Two commands on a fresh machine:
#   make all    set up .venv (and libusb for Open3D) and run `snakemake -j2 all`
#   make test   set up .venv and run the test suite
#   make lint   set up .venv and check the code (ruff) and the rule files' format (snakefmt), as CI does
#   make report after `make all`: the HTML report results/<dataset>/report.html (figures and table CSVs)
#   make slurm  `snakemake --profile profiles/slurm all` once the SLURM plugin is installed (docs/cluster.md)
VENV ?= .venv
PYTHON ?= $(shell command -v python3.11 || command -v python3)

.PHONY: all test lint report slurm setup

all: setup
	$(VENV)/bin/snakemake -j2 all

test: setup
	$(VENV)/bin/pytest

# The dataset name comes from the config SNAKEMAKE_ARGS merges (tools/config_dataset.py); DATASET=... overrides it.
DATASET ?= $(shell $(VENV)/bin/python tools/config_dataset.py $(SNAKEMAKE_ARGS))

report: setup
	@test -f results/$(DATASET)/tables/dataset.csv || { echo "make report: results/$(DATASET)/ holds no finished \
	run; run 'make all' (or snakemake -j2 $(SNAKEMAKE_ARGS) -- all) first" >&2; exit 1; }
	$(VENV)/bin/snakemake $(SNAKEMAKE_ARGS) --report results/$(DATASET)/report.html all

# Without the plugin Snakemake prints its whole usage and "invalid choice: 'slurm'"; say what to install instead.
slurm: setup
	@$(VENV)/bin/python -c "import snakemake_executor_plugin_slurm" 2>/dev/null || { echo "make slurm: the SLURM \
	executor plugin is not installed; run $(VENV)/bin/pip install -e '.[slurm]' (docs/cluster.md)" >&2; exit 1; }
	$(VENV)/bin/snakemake --profile profiles/slurm $(SNAKEMAKE_ARGS) -- all

lint: setup
	$(VENV)/bin/ruff check .
	$(VENV)/bin/snakefmt --check Snakefile workflow/rules/

setup: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml tools/setup.sh envs/map_closures.txt envs/map_closures_random_device.c
	bash tools/setup.sh "$(VENV)" "$(PYTHON)"
	touch $@
