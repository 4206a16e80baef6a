#!/usr/bin/env python3
"""Overlay plots of a constitutive-model fit (written by fit_constitutive_model).

usage: plot_model.py fit_curve.csv OUTPUT_DIR

fit_curve.csv has one row per trace row of the fitted range:
row,cycle,gamma,p_data,tau_data,p_model,tau_model,A_model,S_model,compared

Writes
  fit_cycle.png              pressure and tau/p against gamma over one cycle, data (black) and
                             model (red), both averaged over the last (up to) 50 complete cycles
                             at each phase, as figure 2 of the seed paper;
  fit_pressure_per_cycle.png pressure at the start of each cycle (gamma = 0), data and model, as
                             figure 3.
"""
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from granum_units import stress_unit  # noqa: E402


def read(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise SystemExit(f"plot_model.py: {path} has no rows")
    cols = {k: [float(r[k]) for r in rows] for k in rows[0].keys()}
    cols["cycle"] = [int(c) for c in cols["cycle"]]
    return cols


def cycles_of(cols):
    """Row indices of each cycle, in order."""
    groups = {}
    for i, c in enumerate(cols["cycle"]):
        groups.setdefault(c, []).append(i)
    return [groups[c] for c in sorted(groups)]


def main():
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    cols = read(sys.argv[1])
    out = sys.argv[2]
    unit = stress_unit(os.path.dirname(os.path.abspath(sys.argv[1])))  # the run's, beside the fit
    groups = cycles_of(cols)
    samples = max(len(g) for g in groups)
    # A complete cycle: all its samples plus the first row of the next cycle to close the loop.
    complete = [k for k, g in enumerate(groups[:-1]) if len(g) == samples]
    last = complete[-50:] if complete else []

    fig, (ax_p, ax_s) = plt.subplots(1, 2, figsize=(10, 4))
    if last:
        def average(key, over):
            values = []
            for j in range(samples + 1):
                rows = [groups[k][j] if j < samples else groups[k + 1][0] for k in over]
                values.append(sum(cols[key][r] for r in rows) / len(rows))
            return values

        gamma = average("gamma", last)
        p_data, p_model = average("p_data", last), average("p_model", last)
        t_data, t_model = average("tau_data", last), average("tau_model", last)
        label = f"cycles {cols['cycle'][groups[last[0]][0]]}-{cols['cycle'][groups[last[-1]][0]]}"
        ax_p.plot(gamma, p_data, "k-", lw=1.5, label="particles")
        ax_p.plot(gamma, p_model, "r-", lw=1.2, label="model")
        ax_s.plot(gamma, [t / p for t, p in zip(t_data, p_data)], "k-", lw=1.5, label="particles")
        ax_s.plot(gamma, [t / p for t, p in zip(t_model, p_model)], "r-", lw=1.2, label="model")
        # Arrows along the first half-cycle show the direction of shear.
        for ax, y in ((ax_p, p_data), (ax_s, [t / p for t, p in zip(t_data, p_data)])):
            k = max(1, samples // 8)
            ax.annotate("", xy=(gamma[k + 1], y[k + 1]), xytext=(gamma[k], y[k]),
                        arrowprops=dict(arrowstyle="->", color="k"))
        ax_p.set_title(f"average over {len(last)} cycles ({label})")
    else:
        ax_p.plot(cols["gamma"], cols["p_data"], "k.", ms=2, label="particles")
        ax_p.plot(cols["gamma"], cols["p_model"], "r-", lw=1, label="model")
        ax_s.plot(cols["gamma"], [t / p for t, p in zip(cols["tau_data"], cols["p_data"])], "k.",
                  ms=2, label="particles")
        ax_s.plot(cols["gamma"], [t / p for t, p in zip(cols["tau_model"], cols["p_model"])],
                  "r-", lw=1, label="model")
    ax_p.set_xlabel(r"$\gamma = \varepsilon_{yy} - \varepsilon_{xx}$")
    ax_p.set_ylabel(rf"pressure $\sigma^h$ [{unit}]")
    ax_s.set_xlabel(r"$\gamma = \varepsilon_{yy} - \varepsilon_{xx}$")
    ax_s.set_ylabel(r"$\tau / \sigma^h$")
    ax_p.legend()
    ax_s.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fit_cycle.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    starts = [g[0] for g in groups]
    cycle = [cols["cycle"][i] for i in starts]
    ax.plot(cycle, [cols["p_data"][i] for i in starts], "o", ms=3, color="tab:blue",
            label="particles")
    ax.plot(cycle, [cols["p_model"][i] for i in starts], "k-", lw=1.5, label="model")
    ax.set_xlabel("cycle")
    ax.set_ylabel(rf"pressure at $\gamma = 0$ [{unit}]")
    ax.legend()
    fig.tight_layout()
    fig.savefig(os.path.join(out, "fit_pressure_per_cycle.png"), dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
