#!/usr/bin/env python3
"""Plots of a cyclic_pure_shear run, as the seed's figures 2 and 3.

  cycle_loops.png         p and tau/p against gamma over the last cycle(s); with several cycles,
                          the average over the last ones at equal phase; arrows show the direction
  pressure_per_cycle.png  p at the start of each cycle against the cycle number

usage: plot_cyclic_pure_shear.py RUN_DIR [--last N]
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from granum_units import stress_unit  # noqa: E402


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        sys.exit(f"{path}: no rows")
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def arrows(ax, x, y, color):
    n = len(x)
    for k in np.linspace(0, n - 2, 6).astype(int)[1:]:
        ax.annotate("", xy=(x[k + 1], y[k + 1]), xytext=(x[k], y[k]),
                    arrowprops=dict(arrowstyle="->", color=color, lw=1.5))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("run_dir")
    parser.add_argument("--last", type=int, default=0,
                        help="cycles averaged for the loops (default: the last quarter, at most 10)")
    args = parser.parse_args()
    trace = read_csv(os.path.join(args.run_dir, "trace.csv"))
    cycles = read_csv(os.path.join(args.run_dir, "cycles.csv"))
    unit = stress_unit(args.run_dir)

    total_cycles = int(round(cycles["cycle"][-1]))
    samples = len(trace["step"]) - 1
    per_cycle = samples // max(total_cycles, 1)
    last = args.last or max(1, min(10, total_cycles // 4))
    last = min(last, total_cycles)
    first_row = (total_cycles - last) * per_cycle
    gamma = trace["gamma"][first_row:first_row + last * per_cycle + 1]
    p = trace["p"][first_row:first_row + last * per_cycle + 1]
    ratio = trace["tau_over_p"][first_row:first_row + last * per_cycle + 1]
    if last > 1:  # average at equal phase, closing the loop with the final row
        def fold(values):
            body = values[:-1].reshape(last, per_cycle).mean(axis=0)
            return np.append(body, body[0])
        gamma, p, ratio = fold(gamma), fold(p), fold(ratio)

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(10, 4.2))
    ax1.plot(gamma, p, color="tab:blue")
    arrows(ax1, gamma, p, "tab:blue")
    ax1.set_xlabel(r"deviatoric strain $\gamma$")
    ax1.set_ylabel(rf"pressure $p$ [{unit}]")
    ax2.plot(gamma, ratio, color="tab:red")
    arrows(ax2, gamma, ratio, "tab:red")
    ax2.set_xlabel(r"deviatoric strain $\gamma$")
    ax2.set_ylabel(r"$\tau/p$")
    label = f"last cycle" if last == 1 else f"average of the last {last} cycles"
    fig.suptitle(f"Cyclic pure shear: {label} (of {total_cycles})")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(args.run_dir, "cycle_loops.png"), dpi=120)

    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(cycles["cycle"], cycles["p"], "o-", ms=3)
    ax.set_xlabel("cycle")
    ax.set_ylabel(rf"pressure at the start of the cycle $p$ [{unit}]")
    ax.set_title("Pressure at $\\gamma = 0$ per cycle")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(args.run_dir, "pressure_per_cycle.png"), dpi=120)


if __name__ == "__main__":
    main()
