#!/usr/bin/env python3
"""The improved model fitted to one cyclic_pure_shear run of the figure-3 study, two ways, next to
the seed's Table 2 (docs/fidelity.md, "The improved model").

  limit   the loops of the last --last cycles (the seed's figure 2 averages the last 50), the
          initial state (sigma0, tau0, A0) of the range fitted, sigma_steady held at the run's
          limit (the mean pressure at the last 10 cycle starts): closed loops alone fix only the
          product sigma_steady s_max (S = 1 - tau sign/(sigma_steady s_max)) and beta_p sigma_steady
          (the drift term), so with both free the fit runs off to s_max -> 0, sigma_steady -> inf
  run     every cycle from the packing's isotropic start, as the seed fits figure 3: sigma0 = p0,
          tau0 = 0, A0 = 0 held, the material parameters free

Each fit goes to OUTPUT/NAME_limit and OUTPUT/NAME_run (fit.json, fit_cycle.png,
fit_pressure_per_cycle.png; fit_curve.csv is removed, it is the size of the trace). Prints one
markdown table row per fit. The fits of docs/fidelity.md:

  python3 benchmarks/studies/figure3_fit.py --run study-out/N2000_s2/g0.01_one-sided_default_I0.001_c200 --name g0.01_s2

usage: figure3_fit.py --run DIR --name NAME [--last 50] [--output docs/fidelity/fit]
                      [--program build/examples/fit_constitutive_model] [--report]
"""
import argparse
import csv
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SHOWN = ("G", "s_max", "A_max", "beta_A", "beta_p", "sigma_steady", "sigma0", "tau0", "A0")


def cycle_starts(run):
    with open(os.path.join(run, "cycles.csv"), newline="") as f:
        return [float(r["p"]) for r in csv.DictReader(f)]


def fit(program, run, output, flags, report=False):
    if report:  # the fit as it was written
        with open(os.path.join(output, "fit.json")) as f:
            return json.load(f), "(reported)"
    os.makedirs(output, exist_ok=True)
    command = [program, "--trace", os.path.join(run, "trace.csv"), "--output", output, *flags]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode not in (0, 3):  # 3: not converged, results written
        sys.exit(f"figure3_fit.py: {' '.join(command)}: exit {result.returncode}: "
                 f"{result.stderr.strip()[-400:]}")
    curve = os.path.join(output, "fit_curve.csv")
    if os.path.exists(curve):
        os.remove(curve)
    with open(os.path.join(output, "fit.json")) as f:
        return json.load(f), " ".join(command[1:])


def row(name, how, j, cycles):
    p, u = j["parameters"], j["uncertainties"]
    held, tied = set(j.get("held", [])), set(j.get("tied", {}))

    def cell(key):
        if key in held:
            return f"{p[key]:.4g} (held)"
        if u.get(key) is None:  # listed as unidentifiable: no uncertainty
            return f"{p[key]:.3g} (unidentifiable)"
        text = f"{p[key]:.4g} ± {u[key]:.2g}"
        return text + (" (tied)" if key in tied else "")

    r = j["residual"]
    first, last = j["cycles"]
    return (f"| {name} | {how}, cycles {first}–{min(last, cycles - 1)} | "
            + " | ".join(cell(k) for k in SHOWN)
            + f" | {r['rms_p']:.3g} / {r['rms_tau']:.3g} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--run", required=True, help="a cyclic_pure_shear output directory")
    parser.add_argument("--name", required=True)
    parser.add_argument("--last", type=int, default=50, help="cycles of the limit-cycle fit")
    parser.add_argument("--output", default=os.path.join(ROOT, "docs", "fidelity", "fit"))
    parser.add_argument("--program",
                        default=os.path.join(ROOT, "build", "examples", "fit_constitutive_model"))
    parser.add_argument("--report", action="store_true",
                        help="fit nothing: tabulate the fits already in OUTPUT")
    args = parser.parse_args()
    p = cycle_starts(args.run)
    cycles = len(p) - 1
    if cycles < args.last or args.last < 3:
        sys.exit(f"figure3_fit.py: {args.run} has {cycles} cycles; --last needs 3 to {cycles}")
    tail = p[max(1, len(p) - 10):]  # the last 10 cycle starts, as figure3.py takes the limit
    limit = sum(tail) / len(tail)
    limit_fit, limit_command = fit(
        args.program, args.run, os.path.join(args.output, f"{args.name}_limit"),
        ["--cycles", f"{cycles - args.last}:{cycles - 1}", "--sigma-steady", f"{limit:.6g}",
         "--fix", "sigma_steady"], args.report)
    run_fit, run_command = fit(
        args.program, args.run, os.path.join(args.output, f"{args.name}_run"),
        ["--sigma0", f"{p[0]:.6g}", "--tau0", "0", "--A0", "0", "--fix", "sigma0,tau0,A0"],
        args.report)
    print(f"# {limit_command}\n# {run_command}")
    print(row(args.name, "limit cycles", limit_fit, cycles))
    print(row(args.name, "whole run", run_fit, cycles))
    return 0


if __name__ == "__main__":
    sys.exit(main())
