#!/usr/bin/env python3
"""p–γ and τ/p–γ of dynamics and statics (AQS) on the same packing and protocol.

Usage: plot_compare.py compare.csv compare.png
"""
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(source, target):
    rows = {"dynamics": [], "statics": []}
    with open(source) as f:
        for r in csv.DictReader(f):
            rows[r["method"]].append((float(r["gamma"]), float(r["p"]), float(r["tau_over_p"])))
    fig, (ax_p, ax_s) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
    styles = {"dynamics": dict(lw=1.2, color="tab:blue"),
              "statics": dict(ls="none", marker="o", ms=3, color="tab:red")}
    labels = {"dynamics": "dynamics (velocity Verlet)", "statics": "statics (AQS)"}
    for method, data in rows.items():
        if not data:
            continue
        g, p, s = zip(*data)
        ax_p.plot(g, p, label=labels[method], **styles[method])
        ax_s.plot(g, s, label=labels[method], **styles[method])
    ax_p.set_xlabel(r"$\gamma = \varepsilon_{yy} - \varepsilon_{xx}$")
    ax_p.set_ylabel(r"$p$ [N/m]")
    ax_s.set_xlabel(r"$\gamma$")
    ax_s.set_ylabel(r"$\tau / p$")
    for ax in (ax_p, ax_s):
        ax.ticklabel_format(axis="x", style="sci", scilimits=(-2, 2))
    ax_p.legend()
    fig.suptitle("one cycle of isochoric pure shear: dynamics against statics")
    fig.savefig(target, dpi=130)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
