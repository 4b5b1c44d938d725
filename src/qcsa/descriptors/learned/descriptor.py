"""The learned families as :class:`~qcsa.descriptors.Descriptor` s: inputs, batched extraction, weights, distances.

Every family takes ``weights``: a released checkpoint (loaded strictly, see
:mod:`qcsa.descriptors.learned.checkpoints`) or None, in which case the
pipeline trains the network on the training sequences (``training``, see
:mod:`qcsa.descriptors.learned.training`) and the extraction loads that
checkpoint with :meth:`LearnedDescriptor.load_weights`. Descriptors are
float32 (256,); scores are distances (lower is better), yaw is NaN.

* ``overlap_transformer``: range image (see
  :mod:`qcsa.descriptors.learned.overlap_transformer`), Euclidean distance;
  training loss ``triplet``. The projection's size and field of view are
  parameters: released 64 x 900 over +3 / -25 deg (KITTI's HDL-64); the
  embedded default keeps 64 x 900 over the simulated LiDAR's +-22.5 deg, so each
  of its 64 beams fills one row as the HDL-64's do.
* ``logg3d_net``: ``voxel_m`` voxels (released 0.10 m) with x, y, z and
  intensity (0: the embedded scans have none),
  :mod:`qcsa.descriptors.learned.logg3d_net`, cosine distance; training loss
  ``quadruplet``.
* ``minkloc3d_v2``: the released submap regime made from the scan (crop,
  ground cut, ``n_points`` points scaled into [-1, 1], ``quantization`` steps),
  :mod:`qcsa.descriptors.learned.minkloc3dv2`, cosine distance (the
  similarity its training loss ``truncated_smooth_ap`` ranks by).
"""

from __future__ import annotations

import time
from abc import abstractmethod
from collections import deque
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Literal

import numpy as np
from pydantic import AfterValidator, PositiveFloat, PositiveInt, validate_call

from qcsa.descriptors.base import Descriptor, as_points, check_stack
from qcsa.descriptors.learned.checkpoints import WeightsOrigin, load_strict
from qcsa.descriptors.learned.training_config import QuadrupletTraining, SmoothApTraining, TripletTraining

if TYPE_CHECKING:
    import torch
    from torch import nn

    from qcsa.descriptors.learned.sparse import SparseScan, SparseTensor

# torch and the network modules are imported where they are used: checking a config reads these classes'
# constructor signatures for every configured family, and a Snakemake start should not pay torch's ~2 s import.

#: Length of every learned descriptor.
DIMENSION = 256


def _existing_file(path: str) -> str:
    if not Path(path).is_file():
        raise ValueError(
            f"weights file {path!r} does not exist (relative paths start at the working directory, then the repository)"
        )
    return path


#: A checkpoint path that must exist (kept a string, so Snakemake params stay plain values).
WeightsPath = Annotated[str, AfterValidator(_existing_file)]


class LearnedDescriptor(Descriptor):
    """A network from scan to a 256-D vector; built on first use, weights from a file or :meth:`initialise`."""

    #: Read by the config check: a family whose ``weights`` may be None needs training sequences.
    learned = True
    #: "euclidean" (L2) or "cosine" (1 - cosine similarity).
    metric: Literal["euclidean", "cosine"]

    def __init__(self, *, weights: str | None, batch_size: int, threads: int, training: Any):
        self.weights = weights
        self.batch_size = batch_size
        self.threads = threads
        self.training = training
        self._network: nn.Module | None = None
        self.origin: WeightsOrigin | None = None

    @abstractmethod
    def build_network(self) -> nn.Module:
        """A freshly initialised network (uses torch's global random state)."""

    @abstractmethod
    def prepare(self, points: np.ndarray) -> Any:
        """The network input of one (n, 3) sensor-frame scan in metres."""

    @abstractmethod
    def collate(self, items: list[Any]) -> Any:
        """One batch of prepared inputs, as the network takes it."""

    def initialise(self, seed: int) -> nn.Module:
        """A new network with seeded random weights (before training, or as an untrained baseline)."""
        import torch

        torch.manual_seed(seed)
        self._network = self.build_network()
        self.origin = WeightsOrigin(f"untrained (seed {seed})", None)
        return self._network

    def load_weights(self, path: str | Path) -> WeightsOrigin:
        """Load a checkpoint strictly into a new network; where its weights came from."""
        network = self.build_network()
        self.origin = load_strict(network, path)
        self._network = network.eval()
        return self.origin

    @property
    def network(self) -> nn.Module:
        """The network; loads ``weights`` on first use; RuntimeError if there is none to load."""
        if self._network is None:
            if self.weights is None:
                raise RuntimeError(
                    f"{type(self).__name__}: weights is null and no trained checkpoint was loaded "
                    "(call load_weights with the train_descriptor rule's checkpoint)"
                )
            self.load_weights(self.weights)
        return self._network

    def embed(self, items: list[Any]) -> torch.Tensor:
        """(B, 256) network outputs of prepared inputs, in the network's current mode (with autograd)."""
        return self.network(self.collate(items))

    def compute(self, points: np.ndarray) -> np.ndarray:
        """float32 (256,) descriptor of one scan."""
        return self.extract([points], self.threads)[0][0]

    def compute_all(self, scans: Iterable[np.ndarray]) -> tuple[np.ndarray, float]:
        """Stacked descriptors, batched, with the family's ``threads``; see :meth:`extract`."""
        return self.extract(scans, self.threads)

    def extract(self, scans: Iterable[np.ndarray], threads: int) -> tuple[np.ndarray, float]:
        """(N, 256) float32 descriptors of the scans in order, and the seconds spent preparing and in the network.

        The scans go in batches of ``batch_size``; each batch is prepared and
        described under ``torch.inference_mode`` on one torch thread, and
        ``threads`` batches run at a time in worker threads
        (:mod:`qcsa.descriptors.learned.threads`), so the arrays are
        bit-identical for every ``threads`` and under any load. The seconds are
        the workers' preparing and network time summed over the batches (the
        wall time is shorter when ``threads`` > 1 and the cores are free).
        """
        import torch

        from qcsa.descriptors.learned.threads import worker_pool

        network = self.network.eval()

        def describe(points: list[np.ndarray]) -> tuple[np.ndarray, float]:
            start = time.perf_counter()
            with torch.inference_mode():
                out = network(self.collate([self.prepare(p) for p in points])).float().numpy()
            return out, time.perf_counter() - start

        outputs, pending, batch = [], deque(), []
        with worker_pool(threads) as pool:
            for points in scans:
                batch.append(points)
                if len(batch) == self.batch_size:
                    pending.append(pool.submit(describe, batch))
                    batch = []
                if len(pending) > threads:  # bounds the scans held in memory
                    outputs.append(pending.popleft().result())
            if batch:
                pending.append(pool.submit(describe, batch))
            outputs.extend(future.result() for future in pending)
        if not outputs:
            raise ValueError(f"{type(self).__name__}: no scans to describe")
        return np.concatenate([out for out, _ in outputs]).astype(np.float32), sum(s for _, s in outputs)

    def distances(self, queries: np.ndarray, database: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Q, D) L2 or cosine distances (float32) and NaN yaw."""
        owner = type(self).__name__
        q = check_stack(queries, (DIMENSION,), owner).astype(np.float64)
        d = check_stack(database, (DIMENSION,), owner).astype(np.float64)
        if self.metric == "cosine":
            q = q / np.maximum(np.linalg.norm(q, axis=1, keepdims=True), np.finfo(np.float64).tiny)
            d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), np.finfo(np.float64).tiny)
            scores = 1.0 - q @ d.T
        else:
            squared = (q * q).sum(1)[:, None] + (d * d).sum(1)[None, :] - 2.0 * (q @ d.T)
            scores = np.sqrt(np.maximum(squared, 0.0))
        return scores.astype(np.float32), np.full(scores.shape, np.nan)


class OverlapTransformer(LearnedDescriptor):
    """OverlapTransformer on a range image of the scan; Euclidean distance."""

    label = "OT"

    metric = "euclidean"

    @validate_call
    def __init__(
        self,
        *,
        weights: WeightsPath | None,
        height: PositiveInt,
        width: PositiveInt,
        fov_up_deg: float,
        fov_down_deg: float,
        max_range_m: PositiveFloat,
        range_unit_m: PositiveFloat,
        batch_size: PositiveInt,
        threads: PositiveInt,
        training: TripletTraining,
    ):
        # The network checks ``height`` when it is built (extraction, training): a score job, which builds the
        # descriptor only for its distances, then never imports torch (about 2 s of its start).
        super().__init__(weights=weights, batch_size=batch_size, threads=threads, training=training)
        if not fov_down_deg < fov_up_deg:
            raise ValueError(f"fov_down_deg ({fov_down_deg}) must be below fov_up_deg ({fov_up_deg})")
        self.projection = dict(
            height=height, width=width, fov_up_deg=fov_up_deg, fov_down_deg=fov_down_deg,
            max_range_m=max_range_m, range_unit_m=range_unit_m,
        )  # fmt: skip

    def build_network(self) -> nn.Module:
        from qcsa.descriptors.learned.overlap_transformer import OverlapTransformerNet

        return OverlapTransformerNet(self.projection["height"])

    def prepare(self, points: np.ndarray) -> np.ndarray:
        from qcsa.descriptors.learned.overlap_transformer import range_image

        return range_image(as_points(points), **self.projection)

    def collate(self, items: list[np.ndarray]) -> torch.Tensor:
        import torch

        return torch.from_numpy(np.stack(items)).float().unsqueeze(1)


class LoGG3DNetDescriptor(LearnedDescriptor):
    """LoGG3D-Net on ``voxel_m`` voxels of the full scan; cosine distance."""

    label = "LoGG3D-Net"

    metric = "cosine"

    @validate_call
    def __init__(
        self,
        *,
        weights: WeightsPath | None,
        voxel_m: PositiveFloat,
        batch_size: PositiveInt,
        threads: PositiveInt,
        training: QuadrupletTraining,
    ):
        super().__init__(weights=weights, batch_size=batch_size, threads=threads, training=training)
        self.voxel_m = voxel_m

    def build_network(self) -> nn.Module:
        from qcsa.descriptors.learned.logg3d_net import LoGG3DNet

        return LoGG3DNet()

    def prepare(self, points: np.ndarray) -> SparseScan:
        from qcsa.descriptors.learned.logg3d_net import logg3d_input

        return logg3d_input(as_points(points), self.voxel_m)

    def collate(self, items: list[SparseScan]) -> SparseTensor:
        from qcsa.descriptors.learned.sparse import collate

        return collate(items)


class MinkLoc3Dv2Descriptor(LearnedDescriptor):
    """MinkLoc3Dv2 on a PointNetVLAD-style submap made from the scan; cosine distance."""

    label = "MinkLoc3Dv2"

    metric = "cosine"

    @validate_call
    def __init__(
        self,
        *,
        weights: WeightsPath | None,
        n_points: PositiveInt,
        quantization: PositiveFloat,
        sample_seed: int,
        crop_radius_m: PositiveFloat,
        ground_z_m: float,
        batch_size: PositiveInt,
        threads: PositiveInt,
        training: SmoothApTraining,
    ):
        super().__init__(weights=weights, batch_size=batch_size, threads=threads, training=training)
        self.submap = dict(
            n_points=n_points, quantization=quantization, seed=sample_seed,
            crop_radius_m=crop_radius_m, ground_z_m=ground_z_m,
        )  # fmt: skip

    def build_network(self) -> nn.Module:
        from qcsa.descriptors.learned.minkloc3dv2 import MinkLoc3Dv2

        return MinkLoc3Dv2()

    def prepare(self, points: np.ndarray) -> SparseScan:
        from qcsa.descriptors.learned.minkloc3dv2 import minkloc_input

        return minkloc_input(as_points(points), **self.submap)

    def collate(self, items: list[SparseScan]) -> SparseTensor:
        from qcsa.descriptors.learned.sparse import collate

        return collate(items)
