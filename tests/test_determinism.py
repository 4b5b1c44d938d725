"""Bit-identical arrays for 1 and 2 threads: learned extraction, in-pipeline training, NDT-MC, score matrices."""

from contextlib import contextmanager

import numpy as np
import pytest
import torch
from threadpoolctl import threadpool_limits

from qcsa.descriptors.learned.training import train
from qcsa.descriptors.registry import build_descriptor
from qcsa.scores.compute import score_matrix
from tests.synthetic_scans import default_params, pillars

# Small batches, so that two threads describe batches side by side; the networks are the released ones.
LIGHT = {
    "overlap_transformer": {"batch_size": 2},
    "logg3d_net": {"batch_size": 2},
    "minkloc3d_v2": {"batch_size": 2, "n_points": 2048},
}
SCANS = [pillars(seed) for seed in range(5)]


def light(family: str, **training) -> object:
    params = default_params(family) | LIGHT[family]
    params["training"] = params["training"] | training
    return build_descriptor(family, params)


def intra_op_forward(descriptor, scans, threads: int) -> np.ndarray:
    """The former extraction: the whole batch in the calling thread with ``threads`` torch intra-op threads."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with torch.inference_mode():
            return descriptor.network.eval()(descriptor.collate([descriptor.prepare(p) for p in scans])).float().numpy()
    finally:
        torch.set_num_threads(previous)


@pytest.mark.parametrize("family", sorted(LIGHT))
def test_extraction_is_bit_identical_for_one_and_two_threads(family):
    descriptor = light(family)
    descriptor.initialise(3)
    threads = torch.get_num_threads()
    one, _ = descriptor.extract(SCANS, threads=1)
    two, _ = descriptor.extract(SCANS, threads=2)
    again, _ = descriptor.extract(SCANS, threads=2)
    assert torch.get_num_threads() == threads
    assert np.array_equal(one, two) and np.array_equal(two, again)
    # Each batch is the network's single-threaded forward, bit for bit ...
    batches = [intra_op_forward(descriptor, SCANS[i:i + 2], 1) for i in range(0, len(SCANS), 2)]
    assert np.array_equal(one, np.concatenate(batches))
    # ... and the former extraction with two intra-op threads up to float rounding (same network, same semantics).
    np.testing.assert_allclose(one[:2], intra_op_forward(descriptor, SCANS[:2], 2), rtol=0, atol=2e-5)


def test_extraction_computes_with_one_torch_thread_per_batch():
    descriptor = light("logg3d_net")
    seen = []
    network = descriptor.initialise(0)
    network.register_forward_pre_hook(lambda module, args: seen.append(torch.get_num_threads()))
    descriptor.extract(SCANS, threads=2)
    assert seen == [1, 1, 1]  # five scans in batches of 2, 2, 1


def place_pairs() -> tuple[list, np.ndarray]:
    """Four places 10 m apart, two keyframes 0.3 m apart at each (positives within 1 m, negatives beyond 5 m)."""
    scans, positions = [], []
    for place in range(4):
        for j in range(2):
            points = pillars(place) + np.array([0.3 * j, 0.0, 0.0])
            scans.append(lambda p=points: p)
            positions.append([10.0 * place + 0.3 * j, 0.0])
    return scans, np.array(positions)


@pytest.mark.parametrize("family", sorted(LIGHT))
def test_seeded_training_gives_bit_identical_weights_for_one_and_two_threads(family):
    scans, positions = place_pairs()
    budget = {"steps": 2} | ({"places": 3} if family == "minkloc3d_v2" else {"positives": 2, "negatives": 2})
    states, losses = [], []
    for threads in (1, 2):
        descriptor = light(family, **budget)
        losses.append(train(descriptor, scans, positions, threads=threads, progress=False).losses)
        states.append(descriptor.network.state_dict())
    assert losses[0] == losses[1]
    assert states[0].keys() == states[1].keys()
    assert all(torch.equal(states[0][key], states[1][key]) for key in states[0])
    untrained = light(family).initialise(default_params(family)["training"]["seed"]).state_dict()
    assert any(not torch.equal(value, states[0][key]) for key, value in untrained.items())  # the steps trained


@contextmanager
def torch_and_blas_threads(threads: int):
    """torch intra-op threads and numpy's BLAS threads set to ``threads`` for the block."""
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        with threadpool_limits(threads):
            yield
    finally:
        torch.set_num_threads(previous)


def test_ndt_map_code_is_bit_identical_for_one_and_two_threads():
    ndt = build_descriptor("ndt_map_code", default_params("ndt_map_code"))
    scans = SCANS + [pillars(seed) for seed in range(5, 40)]
    results = []
    for threads in (1, 2):
        with torch_and_blas_threads(threads):
            descriptors = np.stack([ndt.compute(points) for points in scans])
            results.append((descriptors, *score_matrix(ndt, descriptors, 3)))
    for one, two in zip(*results):
        assert np.array_equal(one, two, equal_nan=True)


def test_a_learned_score_matrix_is_bit_identical_for_one_and_two_threads():
    descriptor = light("logg3d_net")
    descriptors = np.random.default_rng(0).normal(size=(300, 256)).astype(np.float32)
    results = []
    for threads in (1, 2):
        with torch_and_blas_threads(threads):
            results.append(score_matrix(descriptor, descriptors, 10)[0])
    assert np.array_equal(results[0], results[1], equal_nan=True)


def test_jobs_run_numpy_baseline_kernels_and_torch_at_avx2():
    """Every pipeline job's environment (qcsa.cpu_kernels, set by common.smk) leaves NumPy no dispatched SIMD
    variant, so float64 exp/log/arctan2/power round as on any other x86-64 CPU; torch's kernels are held at AVX2."""
    import json
    import os
    import platform
    import subprocess
    import sys

    from qcsa.cpu_kernels import job_environment

    environment = job_environment()
    program = (
        "import json, numpy; from numpy._core._multiarray_umath import __cpu_features__ as f, __cpu_dispatch__ as d;"
        "print(json.dumps([name for name in d if f[name]]))"
    )
    active = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, check=True,
                            env={**os.environ, **environment})
    assert json.loads(active.stdout) == []
    if platform.machine() == "x86_64":
        assert environment["ATEN_CPU_CAPABILITY"] == "avx2" and environment["MKL_CBWR"] == "AVX2"
        program = "import torch; print(torch.backends.cpu.get_cpu_capability())"
        capability = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, check=True,
                                    env={**os.environ, **environment})
        assert capability.stdout.strip() == "AVX2"
