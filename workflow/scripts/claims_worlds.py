"""The claims of the default run and of each study world (LaTeX + CSV), one row block per world."""

from qcsa.config import SweepsConfig
from qcsa.io.files import read_csv
from qcsa.report.claims_worlds import claims_worlds_caption, holds_counts, world_blocks, write_claims_worlds

from script_logging import log_to_rule_log

log = log_to_rule_log(snakemake)
params = snakemake.params
sweeps = {block: SweepsConfig.model_validate(section).model_dump() for block, section in params.sweeps.items()}


def claims(path):
    return read_csv(path, "claims CSV", keep_default_na=False)


blocks = {"default": (params.dataset, claims(snakemake.input.default))}
blocks.update({world: (f"world_{world}", claims(path)) for world, path in zip(params.worlds, snakemake.input.worlds)})
rows = world_blocks(blocks)
log.info("verdicts per world:\n%s", holds_counts(rows).to_string())
caption = claims_worlds_caption(params.descriptions, params.families, sweeps)
write_claims_worlds(rows, snakemake.output.tex, snakemake.output.csv, caption)
