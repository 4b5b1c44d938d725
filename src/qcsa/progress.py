"""Progress bars of the pipeline's long loops: live on a terminal, throttled in job logs.

A Snakemake job's stderr is its rule log (workflow/scripts/script_logging.py), a file: a bar redrawn ten
times a second would fill it with carriage-return updates. Off a terminal a bar redraws at most every
:data:`LOG_INTERVAL_S` seconds (and at its end).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable

from tqdm import tqdm

#: Seconds between two redraws of a bar whose stderr is not a terminal.
LOG_INTERVAL_S = 30.0


def progress_bar(iterable: Iterable | None = None, **options) -> tqdm:
    """A tqdm bar on the current ``sys.stderr`` (``options`` as for tqdm: total, desc, unit, disable, ...);
    when stderr is not a terminal, redrawn at most every :data:`LOG_INTERVAL_S` seconds."""
    if not sys.stderr.isatty():
        # maxinterval too: tqdm's monitor thread otherwise forces a redraw every 10 s.
        options.update(mininterval=LOG_INTERVAL_S, maxinterval=LOG_INTERVAL_S)
    return tqdm(iterable, **options)
