#!/usr/bin/env python3
"""How the quasi-static protocol depends on its strain step: cyclic_pure_shear with a static
solver at several --strain-steps-per-cycle on the same packings, and what changes.

For each packing (seed) and step count S, one run of C cycles (`--solver fire` unless --solver
says otherwise), in WORK/N<N>_s<seed>/g<g>_<solver>_S<S>_c<C>; a finished run is reused, a stopped
one resumed from its checkpoint (written every cycle). Then, per run:
  events per cycle  runs of consecutive strain steps whose shear stress moves against the
                    elastic response (Δτ Δγ of the other sign than most steps') more steeply
                    than the median elastic slope |Δτ/Δγ|: the stress drops of plastic events
                    (a smooth, reversible softening, whose Δτ shrinks with Δγ, is not counted;
                    a drop resolved over several steps counts once), the usual count of
                    athermal quasi-static shear; a step can hold several events, so the count
                    is a lower bound that rises with S until one step holds at most one
  loops             p(γ) and τ/p(γ) averaged over the cycles from --from-cycle on, at the 80
                    phases every S has (S a multiple of 80)
and between runs: the RMS difference of the averaged loops of each S against the finest S, and
between the seeds at the same S (p's loops about their means: packings differ in pressure level) (the seed-to-seed scatter that a difference must exceed to mean
anything). Writes OUTPUT/NAME.csv (one row per run) and OUTPUT/NAME.png (the loops; events per
cycle against S).

  nice -n 19 python3 benchmarks/studies/strain_steps.py --particles 2000 --seeds 1,2 \\
      --steps 80,160,320,640 --cycles 10 --amplitude 0.001

usage: strain_steps.py [--particles 2000] [--seeds 1,2] [--steps 80,160,320,640] [--cycles 10]
                       [--from-cycle 2] [--amplitude 0.001] [--solver fire] [--name NAME]
                       [--program build/examples/cyclic_pure_shear] [--work study-out]
                       [--output study-out] [--report]
"""
import argparse
import csv
import json
import os
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import figure3  # noqa: E402  (its packing preparation, interpreter search and CSV reader)

ROOT = figure3.ROOT
PHASES = 80  # the phases every step count shares


def run_directory(args, seed, steps):
    return os.path.join(args.work, f"N{args.particles}_s{seed}",
                        f"g{figure3.number_text(args.amplitude)}_{args.solver}_S{steps}"
                        f"_c{args.cycles}")


def run(args, seed, steps, packing):
    directory = run_directory(args, seed, steps)
    summary = os.path.join(directory, "summary.json")
    if figure3.complete(summary, args.cycles) or args.report:
        return directory
    command = [args.program, "--input", packing, "--seed", str(seed), "--cycles",
               str(args.cycles), "--amplitude", figure3.number_text(args.amplitude), "--solver",
               args.solver, "--strain-steps-per-cycle", str(steps), "--checkpoint-every",
               str(steps), "--threads", "1", "--quiet", "--no-plots", "--output", directory]
    checkpoint = os.path.join(directory, "checkpoint.bin")
    if os.path.isfile(checkpoint):
        command += ["--restart", checkpoint]
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0 or not figure3.complete(summary, args.cycles):
        raise figure3.StudyError(f"{directory}: exit {result.returncode}: "
                                 f"{result.stderr.strip()[-400:]}")
    print(f"ran {directory}", flush=True)
    return directory


def analyse(directory, steps, first_cycle):
    """(events per cycle, mean loop p, mean loop tau/p, cycles, seconds per strain step)."""
    import numpy as np
    trace = figure3.read_csv(os.path.join(directory, "trace.csv"))
    cycles = (len(trace["step"]) - 1) // steps
    if cycles < 1:
        raise figure3.StudyError(f"{directory}: no complete cycle")
    gamma, tau = trace["gamma"][:cycles * steps + 1], trace["tau"][:cycles * steps + 1]
    dgamma, dtau = np.diff(gamma), np.diff(tau)
    # the elastic response's sign in the trace's convention (τ may fall as γ grows): most steps
    # are elastic, so the median of Δτ Δγ has it; a drop moves τ the other way
    moving = dgamma != 0
    elastic = np.sign(np.median((dtau * dgamma)[moving])) if np.any(moving) else 1.0
    elastic = elastic or 1.0
    slope = np.where(moving, dtau / np.where(moving, dgamma, 1.0), 0.0) * elastic
    # a drop steeper than the median elastic slope: an event's drop does not shrink with the
    # step, a smooth (reversible) softening's does
    stiff = np.median(slope[moving & (slope > 0)]) if np.any(moving & (slope > 0)) else 0.0
    drops = (moving & (slope < -stiff)).reshape(cycles, steps)
    # an event is a run of consecutive drop steps: one drop resolved over several finer steps
    # counts once
    starts = drops & ~np.concatenate([np.zeros((cycles, 1), bool), drops[:, :-1]], axis=1)
    events = starts.sum(axis=1)
    keep = range(min(first_cycle, cycles - 1), cycles)
    stride = steps // PHASES
    rows = [c * steps + k * stride for c in keep for k in range(PHASES)]
    loop_p = trace["p"][rows].reshape(len(keep), PHASES).mean(axis=0)
    loop_ratio = trace["tau_over_p"][rows].reshape(len(keep), PHASES).mean(axis=0)
    with open(os.path.join(directory, "summary.json")) as f:
        per_step = json.load(f).get("seconds_per_strain_step", float("nan"))
    return events, loop_p, loop_ratio, cycles, per_step


def rms(a, b):
    import numpy as np
    return float(np.sqrt(np.mean((a - b) ** 2)))


def shape_rms(a, b):
    """RMS difference of two loops about their means: packings differ in their pressure level,
    so p loops are compared by shape."""
    return rms(a - a.mean(), b - b.mean())


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--seeds", default="1,2")
    parser.add_argument("--steps", default="80,160,320,640")
    parser.add_argument("--cycles", type=int, default=10)
    parser.add_argument("--from-cycle", type=int, default=2,
                        help="the loops are averaged over the cycles from this one on")
    parser.add_argument("--amplitude", type=float, default=0.001)
    parser.add_argument("--solver", default="fire")
    parser.add_argument("--name", default="strain_steps")
    parser.add_argument("--program", default=os.path.join(ROOT, "build/examples/cyclic_pure_shear"))
    parser.add_argument("--work", default=os.path.join(ROOT, "study-out"))
    parser.add_argument("--output", default=os.path.join(ROOT, "study-out"))
    parser.add_argument("--report", action="store_true", help="run nothing: analyse what exists")
    args = parser.parse_args()
    figure3.ensure_plotting_python(__file__)
    try:
        seeds = [int(s) for s in args.seeds.split(",") if s]
        steps = sorted(int(s) for s in args.steps.split(",") if s)
        if not seeds or not steps or any(s % PHASES for s in steps):
            raise figure3.StudyError(f"--seeds and --steps must be given, each step count a "
                                     f"multiple of {PHASES}")
        if args.cycles < 1 or not 0 <= args.from_cycle < args.cycles:
            raise figure3.StudyError("--cycles must be positive and --from-cycle below it")
        if not os.access(args.program, os.X_OK) and not args.report:
            raise figure3.StudyError(f"{args.program}: not an executable")
        args.dry_run = False
        results = {}
        for seed in seeds:
            packing = (None if args.report else
                       figure3.prepare_packing(args, args.particles, (seed, "default")))
            for s in steps:
                directory = run(args, seed, s, packing)
                results[seed, s] = (directory, *analyse(directory, s, args.from_cycle))
        finest = steps[-1]
        os.makedirs(args.output, exist_ok=True)
        table = os.path.join(args.output, f"{args.name}.csv")
        with open(table, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["seed", "strain_steps_per_cycle", "cycles", "events_per_cycle_mean",
                        "events_first_cycle", "rms_p_shape_vs_finest", "rms_tau_over_p_vs_finest",
                        "rms_p_shape_vs_other_seed", "rms_tau_over_p_vs_other_seed",
                        "seconds_per_strain_step", "run"])
            for (seed, s), (directory, events, lp, lr, cycles, per_step) in sorted(results.items()):
                _, _, fp, fr, _, _ = results[seed, finest]
                other = [q for q in seeds if q != seed]
                op = shape_rms(lp, results[other[0], s][2]) if other else float("nan")
                orr = rms(lr, results[other[0], s][3]) if other else float("nan")
                w.writerow([seed, s, cycles, f"{events.mean():.2f}", int(events[0]),
                            f"{shape_rms(lp, fp):.4g}", f"{rms(lr, fr):.4g}", f"{op:.4g}", f"{orr:.4g}",
                            f"{per_step:.4g}", os.path.relpath(directory, ROOT)])
        plot(os.path.join(args.output, f"{args.name}.png"), results, seeds, steps, args)
        print(f"{args.name}: {table}, {os.path.join(args.output, args.name + '.png')}")
    except figure3.StudyError as e:
        print(f"strain_steps.py: {e}", file=sys.stderr)
        return 1
    return 0


def plot(path, results, seeds, steps, args):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.5))
    phase = np.arange(PHASES) / PHASES
    for i, s in enumerate(steps):
        for j, seed in enumerate(seeds):
            _, events, lp, lr, _, _ = results[seed, s]
            style = ["-", "--", ":", "-."][j % 4]
            label = f"S = {s}, seed {seed}"
            axes[0].plot(phase, lp, style, color=f"C{i}", lw=1.2, label=label)
            axes[1].plot(phase, lr, style, color=f"C{i}", lw=1.2)
    for j, seed in enumerate(seeds):
        axes[2].plot(steps, [results[seed, s][1].mean() for s in steps], "o-", label=f"seed {seed}")
    axes[0].set_ylabel(f"p [N/m], mean loop from cycle {args.from_cycle}")
    axes[1].set_ylabel(r"$\tau/p$, mean loop")
    for ax in axes[:2]:
        ax.set_xlabel("phase of the cycle")
        ax.grid(alpha=0.3)
    axes[2].set_xscale("log", base=2)
    axes[2].set_xlabel("strain steps per cycle S")
    axes[2].set_ylabel("stress drops per cycle (mean)")
    axes[2].grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    axes[2].legend(fontsize=8)
    fig.suptitle(f"quasi-static protocol: {args.particles} disks, g = {args.amplitude}, "
                 f"{args.solver}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
