# Config validation and helpers shared by every stage file.

import os

from qcsa.config import validate_config
from qcsa.provenance import code_hash

# Validate the merged config (config.yaml + --configfile + --config) and write
# the typed values back: nested --config values arrive as strings.
_validated = validate_config(config)
config.clear()
config.update(_validated.model_dump())

DATASET = config["dataset"]
RESULTS = f"results/{DATASET}"
LOGS = f"logs/{DATASET}"
BENCHMARKS = f"{RESULTS}/benchmarks"
PAPER_TABLES = config["paper_tables_dir"]
SEQUENCES = config["sequences"]
TRAINING_SEQUENCES = config["training_sequences"]
SCRIPTS = os.path.join(workflow.basedir, "workflow", "scripts")


wildcard_constraints:
    seq="|".join(SEQUENCES + TRAINING_SEQUENCES),


def code(script):
    """Hash of the qcsa sources a script imports: a param, so code changes rerun its jobs."""
    return code_hash(os.path.join(SCRIPTS, script))


def sequence_dir(seq):
    return f"{RESULTS}/sequences/{seq}"
