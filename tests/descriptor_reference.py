"""The reference descriptors of tests/data/descriptor_reference.npz and the real scan they were computed on.

The file holds the output of the RING++ and NDT-Map-Code implementations before
their vectorised rewrite (commit aab3bdb), so the tests can check that the
rewrite describes scans as before: ``ranges_mm`` (uint16, every second beam and
column of scan 100 of the library simulation's lib04, millimetres) with its beam
``elevation`` and ``azimuth`` (radians); ``ring_features`` / ``ring_occupancy``
(RING++ / RING at 40 cells and 20 angles, else the default parameters) on that
scan and ``pillars(seed, 30, 100)`` for seeds 0 and 1; ``ring_no_voxel`` (the
same with ``voxel_m`` 0) on the two pillar scans; ``ndt`` (NDT-Map-Code, default
parameters) on the scan and the blobs of seeds 0 and 1.
"""

from functools import cache

import numpy as np

from qcsa.io.scans import MILLIMETRE, points_from_range_image
from tests.conftest import ROOT

PATH = ROOT / "tests" / "data" / "descriptor_reference.npz"


@cache
def reference_descriptors() -> dict[str, np.ndarray]:
    """The arrays of the reference file by name."""
    with np.load(PATH) as data:
        return {name: data[name] for name in data.files}


def reference_scan() -> np.ndarray:
    """float32 (n, 3) points of the stored range image, metres (as ``qcsa.io.scans`` reads a scan)."""
    data = reference_descriptors()
    ranges = data["ranges_mm"].astype(np.float32) * np.float32(MILLIMETRE)
    return points_from_range_image(ranges, data["elevation"], data["azimuth"])
