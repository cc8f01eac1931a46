#!/usr/bin/env python3
"""Free space that leaked through walls: the free cells of estimated maps, binned by their distance
to the nearest truly free cell of a map_server world (the estimate's frame is the world's).

A free cell within a few centimetres of true free space is a wall drawn a little thin or a pose a
little off; one metres away lies on the far side of a wall, where a reading's free cone passed
through it (a random echo longer than the room, a dropout's no-echo clearing).

    python3 scripts/free_space_leaks.py MAP.yaml [MAP.yaml ...] [--world WORLD.yaml]
    python3 scripts/free_space_leaks.py BATCH_DIR [--world WORLD.yaml]

A batch folder (`crawler-slam batch --out`) is read run by run and summed up per filter (the mean
over its runs, with the smallest and largest). The world defaults to the Intel building,
`../shared/worlds/intel.yaml`. Needs numpy, scipy, Pillow and PyYAML
(`pip install numpy scipy pillow pyyaml`).
"""
import argparse
import re
import statistics
from pathlib import Path

import numpy as np
import yaml
from PIL import Image
from scipy import ndimage

BINS_M = [(0.0, 0.1), (0.1, 0.3), (0.3, 1.0), (1.0, float("inf"))]


def load_free(yaml_path):
    """The free cells of a map_server map (row 0 at the bottom), its resolution and origin."""
    meta = yaml.safe_load(Path(yaml_path).read_text())
    pixels = np.array(Image.open(Path(yaml_path).parent / meta["image"]).convert("L"), dtype=float) / 255.0
    occupancy = pixels if meta.get("negate", 0) else 1.0 - pixels
    return (occupancy < meta["free_thresh"])[::-1], meta["resolution"], meta["origin"][:2]


def leaks_m2(map_path, true_free, true_resolution, true_origin, distance_m):
    """Square metres of the map's free cells per distance bin (`BINS_M`) from true free space."""
    free, resolution, origin = load_free(map_path)
    rows, cols = np.nonzero(free)
    x = origin[0] + (cols + 0.5) * resolution
    y = origin[1] + (rows + 0.5) * resolution
    ti = np.floor((x - true_origin[0]) / true_resolution).astype(int)
    tj = np.floor((y - true_origin[1]) / true_resolution).astype(int)
    inside = (ti >= 0) & (tj >= 0) & (ti < true_free.shape[1]) & (tj < true_free.shape[0])
    distance = np.full(len(cols), np.inf)
    distance[inside] = distance_m[tj[inside], ti[inside]]
    cell_m2 = resolution * resolution
    return [float(((distance >= lo) & (distance < hi)).sum() * cell_m2) for lo, hi in BINS_M]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("maps", nargs="+", help="map_server YAML files or one batch folder")
    parser.add_argument("--world", default="../shared/worlds/intel.yaml", help="the true world (map_server YAML)")
    args = parser.parse_args()
    true_free, true_resolution, true_origin = load_free(args.world)
    distance_m = ndimage.distance_transform_edt(~true_free) * true_resolution
    header = " | ".join(f"{lo:g}-{hi:g} m" for lo, hi in BINS_M)
    print(f"true free space {true_free.sum() * true_resolution**2:.1f} m2; free m2 by distance to it: {header}")
    batch = Path(args.maps[0])
    if len(args.maps) == 1 and batch.is_dir():
        per_filter = {}
        for map_path in sorted(batch.glob("runs/*/map-*.yaml")):
            index = int(re.match(r"map-(\d+)-", map_path.name).group(1))
            per_filter.setdefault(index, []).append(leaks_m2(map_path, true_free, true_resolution, true_origin, distance_m))
        for index, runs in sorted(per_filter.items()):
            cells = [f"{statistics.mean(c):.2f} [{min(c):.2f}, {max(c):.2f}]" for c in zip(*runs)]
            print(f"filter {index} ({len(runs)} runs): " + " | ".join(cells))
    else:
        for map_path in args.maps:
            cells = leaks_m2(map_path, true_free, true_resolution, true_origin, distance_m)
            print(f"{map_path}: " + " | ".join(f"{c:.2f}" for c in cells))


if __name__ == "__main__":
    main()
