"""One torch thread per computation: what makes the learned families' arrays independent of the thread count.

Measured on this machine's CPU kernels (PyTorch 2.13, MKL, oneDNN; see
``tests/test_determinism.py``): the result of a matrix product
(``matmul`` of a kernel offset's gathered rows, e.g. (9, 81) @ (81, 163)), of
a 1x1 convolution (OverlapTransformer's ``convLast2``), of batch-norm
statistics and their backward, of a layer norm's backward, of a convolution's
weight gradient and of an indexed accumulation (``index_put_`` with
``accumulate``) depends on how many threads split the work, in the last bits;
training amplifies those bits into a different network. The same kernels on
one thread give the same bits run after run. So every forward and backward
pass runs on one torch thread, and parallelism, where there is any, comes from
running independent batches side by side (:func:`worker_pool`).
"""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager

import torch


@contextmanager
def one_torch_thread() -> Iterator[None]:
    """The calling thread's torch intra-op threads set to 1 for the block (restored afterwards)."""
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(previous)


def worker_pool(workers: int) -> ThreadPoolExecutor:
    """``workers`` worker threads, each computing with one torch thread."""
    return ThreadPoolExecutor(max_workers=workers, initializer=torch.set_num_threads, initargs=(1,))
