#!/usr/bin/env python3
"""Makes docs/figures/wall-erasure.png: the best map after four laps of the loop world (2560 steps,
seed 1) with the seed's symmetric, unclamped log-odds evidence, next to crawler-slam's defaults.

Needs Pillow (`pip install pillow`) and a release build (`cargo build --release`). Run from the
repository root: `python3 scripts/wall_erasure_figure.py`.
"""
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from PIL import Image, ImageDraw

BIN = Path("target/release/crawler-slam")
SEED_LIKE = "likelihood-field:100,inverse_sonar.occupied_log_odds=0.4,grid.min_log_odds=-20,grid.max_log_odds=20"
DEFAULTS = "likelihood-field:100"


def main():
    out = Path(tempfile.mkdtemp())
    subprocess.run(
        [str(BIN), "sim", "--headless", "--world", "worlds/loop.toml", "--steps", "2560", "--seed", "1",
         "--filter", SEED_LIKE, "--filter", DEFAULTS, "--out", str(out), "--report", str(out / "r.json")],
        check=True,
    )
    report = json.loads((out / "r.json").read_text())
    panels = []
    for i, f in enumerate(report["filters"]):
        pgm = next(out.glob(f"map-{i}-*.pgm"))
        img = Image.open(pgm).convert("RGB")
        img = img.resize((img.width * 3, img.height * 3), Image.NEAREST)
        label = ("seed-like: +0.4/-0.4, no clamp" if i == 0 else "defaults: +0.9/-0.4, clamp [-2, 3.5]")
        label += f"   F1 {f['map_f1']:.2f}  recall {f['map_recall']:.2f}  ATE {f['ate_rmse_m']:.2f} m"
        canvas = Image.new("RGB", (img.width, img.height + 24), "white")
        canvas.paste(img, (0, 24))
        ImageDraw.Draw(canvas).text((6, 6), label, fill="black")
        panels.append(canvas)
    w = sum(p.width for p in panels) + 12
    fig = Image.new("RGB", (w, max(p.height for p in panels)), "white")
    x = 0
    for p in panels:
        fig.paste(p, (x, 0))
        x += p.width + 12
    dest = Path("docs/figures/wall-erasure.png")
    fig.save(dest)
    print(f"wrote {dest}")


if __name__ == "__main__":
    sys.exit(main())
