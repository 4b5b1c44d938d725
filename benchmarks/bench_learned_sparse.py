"""CPU cost of the two sparse-convolution networks (LoGG3D-Net, MinkLoc3Dv2) on simulated 64 x 1024 scans.

Casts ``--scans`` scans of the default library world (config/config.yaml
``simulation``), then with ``torch.set_num_threads(--threads)`` prints per
network and input setting: voxels per scan, inference ms/scan (process CPU
time and wall time, median over the scans, ``torch.inference_mode``, eval mode)
and training ms/scan (forward + backward of a batch of two scans, train mode).
Last, the sparse 3^3 convolution against ``torch.nn.functional.conv3d`` on the
same fully occupied grid (a reference measured in the same run), with the
kernel-map construction timed apart.

    .venv/bin/python benchmarks/bench_learned_sparse.py [--scans 6] [--logg3d-voxels 0.1 0.2]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
import yaml

from qcsa.config import SimulationConfig
from qcsa.descriptors.learned.logg3d_net import LoGG3DNet, logg3d_input
from qcsa.descriptors.learned.minkloc3dv2 import MinkLoc3Dv2, minkloc_input
from qcsa.descriptors.learned.sparse import SparseConv3d, SparseScan, collate
from qcsa.io.scans import points_from_range_image
from qcsa.sim.lidar import RaycastLidar
from qcsa.sim.world import build_library_world


def simulated_scans(count: int) -> list[np.ndarray]:
    """``count`` (n, 3) scans of the default world at graph nodes spread over the map, metres."""
    sim = SimulationConfig.model_validate(yaml.safe_load(open("config/config.yaml"))["simulation"])
    world = build_library_world(sim.world)
    lidar = RaycastLidar(*world.mesh(), sim.lidar)
    nodes = world.graph.nodes
    picks = np.linspace(0, len(nodes) - 1, count).astype(int)
    return [
        points_from_range_image(
            lidar.scan(np.array([nodes[k, 0], nodes[k, 1], 0.7 * k]), np.random.default_rng(k)),
            lidar.elevation, lidar.azimuth,
        )
        for k in picks
    ]


def clocks(fn) -> tuple[float, float]:
    """(CPU ms, wall ms) of one call."""
    cpu, wall = time.process_time(), time.perf_counter()
    fn()
    return 1e3 * (time.process_time() - cpu), 1e3 * (time.perf_counter() - wall)


def bench_network(name: str, model: torch.nn.Module, inputs: list[SparseScan]) -> None:
    """Print inference and training ms/scan of ``model`` on ``inputs``."""
    model.eval()
    with torch.inference_mode():
        model(collate(inputs[:1]))  # warm-up
        times = np.array([clocks(lambda s=s: model(collate([s]))) for s in inputs])
    model.train()
    pairs = [inputs[i:i + 2] for i in range(0, len(inputs) - 1, 2)]
    train = np.array([clocks(lambda p=p: model(collate(p)).sum().backward()) for p in pairs]) / 2
    model.zero_grad()
    voxels = np.mean([len(s.coords) for s in inputs])
    cpu, wall = np.median(times, axis=0)
    tcpu, twall = np.median(train, axis=0)
    print(f"{name:<34}{voxels:>9.0f}{cpu:>10.1f}{wall:>10.1f}{tcpu:>12.1f}{twall:>11.1f}")


def bench_conv(side: int, channels: int) -> None:
    """Sparse 3^3 convolution vs dense conv3d on a fully occupied side^3 grid."""
    r = torch.arange(side)
    coords = torch.stack(torch.meshgrid(r, r, r, indexing="ij"), dim=-1).reshape(-1, 3)
    feats = torch.randn(len(coords), channels)
    conv = SparseConv3d(channels, channels, 3)
    dense_in = feats.T.reshape(1, channels, side, side, side)
    weight = torch.randn(channels, channels, 3, 3, 3)
    with torch.inference_mode():
        x = collate([SparseScan(coords, feats)])
        conv(x)  # warm-up
        maps = np.median([clocks(lambda: collate([SparseScan(coords, feats)]).cache.neighbour_map(
            1, 3, "torchsparse"))[0] for _ in range(3)])
        sparse = np.median([clocks(lambda: conv(x))[0] for _ in range(5)])
        torch.nn.functional.conv3d(dense_in, weight, padding=1)
        dense = np.median([clocks(lambda: torch.nn.functional.conv3d(dense_in, weight, padding=1))[0]
                           for _ in range(5)])
    print(f"\nfull {side}^3 grid, {channels} -> {channels} channels, 3^3 kernel (CPU ms): kernel map {maps:.1f}, "
          f"sparse conv {sparse:.1f}, dense conv3d {dense:.1f}; sparse / dense = {sparse / dense:.2f} "
          f"({(sparse + maps) / dense:.2f} with the map)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scans", type=int, default=6, help="simulated scans (even)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads")
    parser.add_argument("--logg3d-voxels", type=float, nargs="+", default=[0.1, 0.2],
                        help="LoGG3D-Net voxel sizes, metres (released: 0.1)")
    parser.add_argument("--minkloc-points", type=int, default=4096, help="MinkLoc3Dv2 points (released: 4096)")
    parser.add_argument("--minkloc-quantization", type=float, default=0.01, help="released: 0.01")
    parser.add_argument("--minkloc-crop-m", type=float, default=30.0, help="MinkLoc3Dv2 crop radius, metres")
    parser.add_argument("--minkloc-ground-z-m", type=float, default=-0.6,
                        help="MinkLoc3Dv2 ground cut, sensor-frame z in metres (sensor 0.8 m above the floor)")
    parser.add_argument("--grid", type=int, default=32, help="side of the occupied grid of the conv comparison")
    parser.add_argument("--channels", type=int, default=32, help="channels of the conv comparison")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    scans = simulated_scans(args.scans)
    print(f"{len(scans)} simulated scans, {np.mean([len(s) for s in scans]):.0f} points each; "
          f"torch threads {torch.get_num_threads()}")
    print(f"{'network (input)':<34}{'voxels':>9}{'CPU ms':>10}{'wall ms':>10}"
          f"{'train CPU':>12}{'train wall':>11}   (per scan)")
    logg3d = LoGG3DNet()
    for voxel in args.logg3d_voxels:
        bench_network(f"LoGG3D-Net ({voxel:g} m voxels)", logg3d, [logg3d_input(p, voxel) for p in scans])
    minkloc = MinkLoc3Dv2()
    inputs = [minkloc_input(p, args.minkloc_points, args.minkloc_quantization, k, args.minkloc_crop_m,
                            args.minkloc_ground_z_m) for k, p in enumerate(scans)]
    bench_network(f"MinkLoc3Dv2 ({args.minkloc_points} pts, q {args.minkloc_quantization:g})", minkloc, inputs)
    bench_conv(args.grid, args.channels)


if __name__ == "__main__":
    main()
