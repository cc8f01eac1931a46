#!/usr/bin/env python3
"""Runs the sweep behind docs/experiments.md and prints its tables as Markdown.

Run from the repository root after `cargo build --release`:
    python3 scripts/experiments.py OUT_DIR
It runs the batch command below (about two minutes on 2 cores) into OUT_DIR, then prints one
Markdown table per world from OUT_DIR/summary.json. The narrative in docs/experiments.md is written
by hand around these tables; copy the plots it shows from OUT_DIR into docs/figures/.
"""
import json
import subprocess
import sys
from pathlib import Path

FILTERS = [
    "likelihood-field:100",
    "likelihood-field:100,imu=off",
    "beam:100",
    "beam:100,rays=3,spread_deg=5",
    "beam:100,imu=off",
    "likelihood-field:10",
    "likelihood-field:1000",
]
COMMAND = ["target/release/crawler-slam", "batch", "--world", "worlds/loop.toml", "--steps", "900", "--seeds", "1..10"]


def main():
    out = Path(sys.argv[1])
    cmd = COMMAND + [a for f in FILTERS for a in ("--filter", f)] + ["--out", str(out), "--force"]
    print("$ " + " ".join(cmd), file=sys.stderr)
    subprocess.run(cmd, check=True)
    summary = json.loads((out / "summary.json").read_text())
    rows = summary["aggregate"]

    def cell(g, name, digits=3, scale=1.0):
        for n, s in g["metrics"]:
            if n == name:
                return f"{s['median'] * scale:.{digits}f} [{s['iqr'] * scale:.{digits}f}]"
        return "-"

    print("| filter | seeds | ATE m | final error m | heading RMSE deg | RPE10 m | map F1 | free space mapped | mean N_eff | ms/step | DR ATE m |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for g in rows:
        print(
            f"| `{g['filter']}` | {g['seeds']} | {cell(g, 'ate_rmse_m')} | {cell(g, 'final_error_m')} | "
            f"{cell(g, 'heading_rmse_rad', 1, 57.29578)} | {cell(g, 'rpe10_m')} | {cell(g, 'map_f1', 2)} | "
            f"{cell(g, 'free_space_mapped', 2)} | {cell(g, 'mean_n_eff', 0)} | {cell(g, 'ms_per_step', 2)} | {cell(g, 'dr_ate_rmse_m')} |"
        )


if __name__ == "__main__":
    sys.exit(main())
