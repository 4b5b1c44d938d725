"""Send a script's stderr (tracebacks, warnings, progress bars, logging) to its rule's log."""

import logging
import sys


def log_to_rule_log(snakemake) -> logging.Logger:
    """Redirect stderr to ``snakemake.log[0]`` and return a logger named after the rule."""
    sys.stderr = open(snakemake.log[0], "w", buffering=1)
    logging.basicConfig(
        stream=sys.stderr, level=logging.INFO, format="%(asctime)s %(levelname)s %(name)s: %(message)s"
    )
    wildcards = ",".join(f"{k}={v}" for k, v in snakemake.wildcards.items())
    return logging.getLogger(f"{snakemake.rule}[{wildcards}]" if wildcards else snakemake.rule)
