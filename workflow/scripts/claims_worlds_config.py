"""Write the merged configuration of one study world (YAML), the --configfile of its nested run."""

from pathlib import Path

import yaml

from qcsa.config import validate_config

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
world = snakemake.params.config
validate_config(world)
Path(snakemake.output[0]).parent.mkdir(parents=True, exist_ok=True)
Path(snakemake.output[0]).write_text(yaml.safe_dump(world, sort_keys=False))
log.info("world %s: dataset %s, families %s", snakemake.wildcards.world, world["dataset"], list(world["descriptors"]))
