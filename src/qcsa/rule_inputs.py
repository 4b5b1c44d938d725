"""A rule's expanded input list, keyed by the wildcard values it was expanded over.

Snakemake's ``expand(pattern, a=A, b=B)`` lists the paths in the order of
``itertools.product(A, B)``: the first axis outermost. :func:`keyed` undoes
that, so a script names the file it wants (``scores[descriptor, seq]``)
instead of computing its position.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any


def keyed(paths: Sequence[str], *axes: Sequence[Any]) -> dict[Any, str]:
    """{key: path} of an input list expanded over ``axes`` (first axis outermost, as ``expand``).

    Keys are tuples of one value per axis, or the value itself for one axis.
    The list must hold exactly one path per combination.
    """
    keys = list(itertools.product(*axes))
    if len(keys) != len(paths):
        raise ValueError(f"{len(paths)} input paths for {len(keys)} combinations of {[list(a) for a in axes]}")
    if len(axes) == 1:
        keys = [key for (key,) in keys]
    return dict(zip(keys, paths))
