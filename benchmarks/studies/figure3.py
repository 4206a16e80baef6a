#!/usr/bin/env python3
"""The seed's figure 3 (pressure at the start of each cycle) and figure 2 (the last loops) over a
sweep of one factor of cyclic_pure_shear.

A study varies one factor; every other setting is the base (the program's defaults unless given
here). Each (setting, seed, N) is one run of cyclic_pure_shear in its own directory under --work;
all runs of one (N, seed) start from the same packing, prepared once (packings/N<N>_s<seed>; a
preparation reading other than the default makes its own, packings/N<N>_s<seed>_<reading>), so
that a difference between settings is not a difference of packings. A run whose summary.json says
"completed" with the cycles asked for is not run again; one that stopped with a checkpoint is
resumed from it (--restart), any other is run from the start. Writes, for a study named NAME:

  OUTPUT/NAME.csv  one row per run: setting, seed, N, cycles, p0, p at cycles 10, 50, 100, 200
                   (empty where not reached), the limit (the mean over the last 10 cycle starts)
                   and limit/p0, the cycles to within 5 % of the limit (the first cycle from which
                   p stays within 5 % of it), the largest E_kin/E_pot after the first 1 % of the
                   first cycle, whether the run met the quasi-static criterion, steps per cycle,
                   CPU and wall seconds of the shear, status and directory
  OUTPUT/NAME.png  p/p0 and p at the start of each cycle against the cycle, one curve per setting
                   and seed, with the seed's figure-3 values (25 N/m at cycle 0; the limit 6.5 N/m,
                   0.26 p0, from about cycle 100); beside them the last cycle's p-gamma and
                   tau/p-gamma loops of each setting (first seed)

Factors (--factor) and the values --values takes (comma-separated):
  amplitude   the wall-law amplitude g                        e.g. 0.00025,0.001,0.002,0.005,0.01
  profile     one-sided, symmetric
  drive       readings of the drive and frames: default (affine drive, friction on the peculiar
              velocity, full dashpot), images-only, images-only-absolute (images-only drive,
              friction on the absolute velocity), absolute, peculiar, absolute-peculiar (affine
              drive; absolute friction and/or a dashpot on the peculiar velocity)
  seed        the preparation's random seed                   e.g. 1,2,3,4
  particles   N                                               e.g. 2000,10000,40000
  preparation how the packing is made (each its own packing of the same seed): default,
              fire (FIRE relaxation: a higher initial pressure), compression=I (the compression's
              inertial number, default 1e-3), threshold=X (the dynamics relaxation's E_kin/E_pot
              stop, default 1e-8)
  rate        the inertial number of the shear                e.g. 1e-3,3e-4,1e-4,quasi-static
              (quasi-static: the rate's limit, athermal quasi-static steps with FIRE, the
              program's --strain-steps-per-cycle; checkpointed every cycle)

The studies of docs/fidelity.md, one line each (run under nice; --jobs 2 runs two at a time):
  nice -n 19 python3 benchmarks/studies/figure3.py --factor amplitude \
      --values 0.00025,0.001,0.002,0.005,0.01 --particles 2000 --cycles 200
  nice -n 19 python3 benchmarks/studies/figure3.py --factor drive --name drive_g0.001 \
      --amplitude 0.001 --values default,images-only-absolute,absolute,peculiar --particles 2000 --cycles 200
  nice -n 19 python3 benchmarks/studies/figure3.py --factor drive --name drive_g0.01 \
      --amplitude 0.01 --values default,images-only-absolute,absolute,peculiar --particles 2000 --cycles 200
  nice -n 19 python3 benchmarks/studies/figure3.py --factor rate --name rate_g0.01_s3_c200 \
      --amplitude 0.01 --seeds 3 --values 0.003,0.001,0.0003,quasi-static --particles 2000 --cycles 200
  nice -n 19 python3 benchmarks/studies/figure3.py --factor preparation --name preparation_g0.01 \
      --amplitude 0.01 --seeds 3 --values default,fire,compression=0.0001 --particles 2000 --cycles 100
  nice -n 19 python3 benchmarks/studies/figure3.py --factor profile --name profile_g0.01 \
      --amplitude 0.01 --seeds 3 --values one-sided,symmetric --particles 2000 --cycles 100

usage: figure3.py --factor F --values V1,V2,... [--name NAME] [--amplitude G] [--profile P]
                  [--drive R] [--seeds 1,2] [--particles N] [--cycles C] [--inertial-number I]
                  [--program build/examples/cyclic_pure_shear] [--work study-out]
                  [--output study-out] [--jobs 1] [--checkpoint-every 1000000] [--dry-run]
                  [--smoke]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def ensure_plotting_python(script=None):
    """Re-runs `script` (this one by default) with an interpreter that has numpy and matplotlib,
    found the way the programs find theirs: $GRANUM_PYTHON, /usr/bin/python3, python3."""
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
        return
    except ImportError:
        pass
    if os.environ.get("GRANUM_FIGURE3_REEXEC"):
        sys.exit("figure3.py: no Python interpreter with numpy and matplotlib found (tried "
                 "$GRANUM_PYTHON, /usr/bin/python3, python3); install python3-matplotlib or set "
                 "GRANUM_PYTHON")
    for candidate in (os.environ.get("GRANUM_PYTHON"), "/usr/bin/python3", "python3"):
        if not candidate:
            continue
        probe = subprocess.run([candidate, "-c", "import matplotlib, numpy"],
                               capture_output=True)
        if probe.returncode == 0:
            env = dict(os.environ, GRANUM_FIGURE3_REEXEC="1")
            os.execvpe(candidate, [candidate, os.path.abspath(script or __file__), *sys.argv[1:]],
                       env)
    sys.exit("figure3.py: no Python interpreter with numpy and matplotlib found (tried "
             "$GRANUM_PYTHON, /usr/bin/python3, python3); install python3-matplotlib or set "
             "GRANUM_PYTHON")


# the drive and frame readings: program flags of each
READINGS = {
    "default": [],
    "images-only": ["--drive", "images-only"],
    "images-only-absolute": ["--drive", "images-only", "--friction-frame", "absolute"],
    "absolute": ["--friction-frame", "absolute"],
    "peculiar": ["--dashpot-velocity", "peculiar"],
    "absolute-peculiar": ["--friction-frame", "absolute", "--dashpot-velocity", "peculiar"],
}
FACTORS = ("amplitude", "profile", "drive", "seed", "particles", "preparation", "rate")
COLUMNS = ["setting", "seed", "N", "cycles", "p0", "p10", "p50", "p100", "p200", "p_limit",
           "limit_over_p0", "cycles_to_5pct", "max_ekin_over_epot", "quasi_static",
           "steps_per_cycle", "cpu_seconds", "wall_seconds", "cost_covers", "status", "run"]
SEED_P0, SEED_LIMIT, SEED_LIMIT_FROM = 25.0, 6.5, 100  # the seed's figure 3 [N/m], [cycle]
QUASI_STATIC = "quasi-static"  # the rate factor's value for the static solver's steps
STRAIN_STEPS_PER_CYCLE = 80  # the program's default, which the quasi-static runs keep
QUASI_STATIC_RATIO = 0.002  # the seed's criterion, E_kin/E_pot below it (the program's check)


class StudyError(Exception):
    pass


def number_text(x):
    return f"{x:g}"


def preparation_flags(preparation):
    """The program flags of a preparation reading (see --factor preparation)."""
    if preparation == "default":
        return []
    if preparation == "fire":
        return ["--relaxation", "fire"]
    key, _, number = preparation.partition("=")
    flag = {"compression": "--compression-inertial-number",
            "threshold": "--relaxation-threshold"}.get(key)
    try:
        if flag and float(number) > 0:
            return [flag, number]
    except ValueError:
        pass
    raise StudyError(f"unknown preparation '{preparation}' (known: default, fire, compression=I, "
                     "threshold=X with positive numbers)")


def run_settings(args, value):
    """(label, particles, (seed, preparation), name, flags) of one setting of the factor, for
    each seed."""
    base = {"amplitude": args.amplitude, "profile": args.profile, "drive": args.drive,
            "particles": args.particles, "rate": args.inertial_number,
            "preparation": "default"}
    seeds = args.seeds
    if args.factor == "seed":
        seeds = [int(value)]
    else:
        key = args.factor
        base[key] = value if key in ("profile", "drive", "preparation") or value == QUASI_STATIC else (
            int(value) if key == "particles" else float(value))
    if base["drive"] not in READINGS:
        raise StudyError(f"unknown drive reading '{base['drive']}' (known: {', '.join(READINGS)})")
    if base["profile"] not in ("one-sided", "symmetric"):
        raise StudyError(f"--profile must be one-sided or symmetric, not '{base['profile']}'")
    if base["rate"] == QUASI_STATIC:
        rate_flags, rate_name = ["--solver", "fire"], "_qs"
    else:
        rate_flags = ["--inertial-number", number_text(base["rate"])]
        rate_name = f"_I{number_text(base['rate'])}"
    flags = ["--amplitude", number_text(base["amplitude"]), "--profile", base["profile"],
             *rate_flags, *READINGS[base["drive"]]]
    name = f"g{number_text(base['amplitude'])}_{base['profile']}_{base['drive']}{rate_name}"
    preparation_flags(base["preparation"])  # refuses an unknown reading before anything runs
    return [(value, base["particles"], (seed, base["preparation"]), name, flags) for seed in seeds]


def complete(summary_path, cycles):
    try:
        with open(summary_path) as f:
            s = json.load(f)
    except (OSError, ValueError):
        return False
    return s.get("status") == "completed" and s.get("parameters", {}).get("cycles") == cycles


def packing_label(key):
    """The directory label of a packing key (seed, preparation): s<seed>[_<preparation>]."""
    seed, preparation = key
    return f"s{seed}" if preparation == "default" else f"s{seed}_{preparation}"


def longer_run(args, particles, key, name):
    """A completed run of the same setting with more cycles than asked, or None: its first
    cycles are those of the shorter run (the program's results do not depend on the run's
    length or its threads), so the study reads them instead of running again."""
    parent = os.path.join(args.work, f"N{particles}_{packing_label(key)}")
    prefix = f"{name}_c"
    try:
        names = os.listdir(parent)
    except OSError:
        return None
    for entry in sorted(names):
        tail = entry[len(prefix):]
        if entry.startswith(prefix) and tail.isdigit() and int(tail) > args.cycles and complete(
                os.path.join(parent, entry, "summary.json"), int(tail)):
            return os.path.join(parent, entry)
    return None


def prepare_packing(args, particles, key):
    """The packing of (N, seed, preparation): a run of one short ramp whose packing_initial.csv
    the runs read."""
    seed, preparation = key
    directory = os.path.join(args.work, "packings", f"N{particles}_{packing_label(key)}")
    packing = os.path.join(directory, "packing_initial.csv")
    if complete(os.path.join(directory, "summary.json"), 1):
        return packing
    command = [args.program, "--particles", str(particles), "--seed", str(seed), "--profile",
               "ramp", "--amplitude", "1e-6", "--steps-per-cycle", "20", "--samples-per-cycle",
               "20", *preparation_flags(preparation), "--threads", "1", "--quiet", "--no-plots",
               "--output", directory]
    if args.dry_run:
        print(" ".join(command))
        return packing
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0:
        raise StudyError(f"preparing N = {particles}, {packing_label(key)} failed: "
                         f"{result.stderr.strip()}")
    return packing


def run_directory(args, particles, key, name):
    return os.path.join(args.work, f"N{particles}_{packing_label(key)}", f"{name}_c{args.cycles}")


def claim(directory):
    """Takes the run's lock (DIR.lock, holding this process's id), waiting while another live
    study holds it, so that two studies sharing a run do not run it twice; a lock whose process
    is gone is taken over."""
    lock = directory + ".lock"
    os.makedirs(os.path.dirname(lock), exist_ok=True)
    while True:
        try:
            fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            os.write(fd, str(os.getpid()).encode())
            os.close(fd)
            return lock
        except FileExistsError:
            try:
                with open(lock) as f:
                    holder = int(f.read().strip() or 0)
                os.kill(holder, 0)
            except (OSError, ValueError):
                os.remove(lock)  # the holder is gone
                continue
            time.sleep(10)


def run_one(args, particles, key, name, flags, packing):
    """Runs (or resumes) one setting; returns its directory, or raises StudyError."""
    directory = run_directory(args, particles, key, name)
    seed = key[0]
    summary = os.path.join(directory, "summary.json")
    if complete(summary, args.cycles):
        return directory, "reused"
    longer = longer_run(args, particles, key, name)
    if longer:
        return longer, "reused"
    if args.dry_run:
        return run_locked(args, directory, flags, packing, seed)
    lock = claim(directory)
    try:
        if complete(summary, args.cycles):  # another study ran it meanwhile
            return directory, "reused"
        return run_locked(args, directory, flags, packing, seed)
    finally:
        os.remove(lock)


def run_locked(args, directory, flags, packing, seed):
    summary = os.path.join(directory, "summary.json")
    checkpoint = os.path.join(directory, "checkpoint.bin")
    command = [args.program, "--input", packing, "--seed", str(seed), "--cycles", str(args.cycles), *flags,
               "--threads", "1", "--quiet", "--no-plots", "--output", directory]
    if "--solver" in flags:  # statics count strain steps: a checkpoint every cycle
        command += ["--checkpoint-every", str(STRAIN_STEPS_PER_CYCLE)]
    elif args.checkpoint_every > 0:
        command += ["--checkpoint-every", str(args.checkpoint_every)]
    if os.path.isfile(checkpoint):
        command += ["--restart", checkpoint]
        how = "resumed"
    else:
        how = "ran"
    if args.dry_run:
        print(" ".join(command))
        return directory, "dry run"
    start = time.time()
    result = subprocess.run(command, capture_output=True, text=True)
    if result.returncode != 0 or not complete(summary, args.cycles):
        raise StudyError(f"{directory}: exit {result.returncode}: {result.stderr.strip()[-400:]}")
    print(f"{how} {directory} in {time.time() - start:.0f} s", flush=True)
    return directory, how


def started(directory):
    """Whether the run has a cycle start and a complete cycle to show."""
    try:
        with open(os.path.join(directory, "cycles.csv")) as f:
            return sum(1 for _ in f) >= 3
    except OSError:
        return False


def read_csv(path, most=None):
    """The columns of a CSV file (at most its first `most` rows)."""
    import numpy as np
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))[:most]
    if rows and any(v is None or v == "" for v in rows[-1].values()):
        rows.pop()  # the line a running program is writing
    if not rows:
        raise StudyError(f"{path}: no rows")
    return {key: np.array([float(r[key]) for r in rows]) for key in rows[0]}


def measures(directory, args, seed, particles):
    """The table row of a run (without the setting); a run without a complete summary.json
    (running, or stopped) is tabulated as far as its cycles.csv goes, with status "partial"."""
    try:
        with open(os.path.join(directory, "summary.json")) as f:
            s = json.load(f)
    except (OSError, ValueError):
        s = {}
    asked = s.get("parameters", {}).get("cycles")
    if not (isinstance(asked, int) and asked >= args.cycles and s.get("status") == "completed"):
        s = {"status": "partial", "parameters": {}}
    elif asked > args.cycles:
        s["status"] = f"completed (first {args.cycles} of {asked} cycles)"
    cycles = read_csv(os.path.join(directory, "cycles.csv"), args.cycles + 1)
    p = cycles["p"]
    last = len(p) - 1
    limit = float(p[max(1, last - 9):].mean())
    within = abs(p - limit) <= 0.05 * limit
    settle = last
    while settle > 0 and within[settle - 1]:
        settle -= 1
    params = s["parameters"]
    ratio = max_energy_ratio(directory, last)
    share = last / params.get("cycles", last)  # of a longer run's cost: its first cycles' share
    return {
        "seed": seed, "N": particles, "cycles": last,
        "p0": f"{p[0]:.6g}",
        **{f"p{c}": (f"{p[c]:.6g}" if c <= last else "") for c in (10, 50, 100, 200)},
        "p_limit": f"{limit:.6g}", "limit_over_p0": f"{limit / p[0]:.4f}",
        "cycles_to_5pct": settle,
        "max_ekin_over_epot": f"{ratio:.3g}",
        "quasi_static": int(ratio < QUASI_STATIC_RATIO),
        "steps_per_cycle": params.get("steps_per_cycle", ""),
        "cpu_seconds": f"{share * s.get('shear_cpu_time_seconds', float('nan')):.1f}",
        "wall_seconds": f"{share * s.get('shear_wall_time_seconds', float('nan')):.1f}",
        "cost_covers": cost_covers(s),
        "status": s.get("status"), "run": os.path.relpath(directory, ROOT),
    }


def cost_covers(summary):
    """What a summary's shear seconds cover: the whole run, or (a run resumed from a checkpoint
    written before the program recorded its earlier processes' seconds) only the last process."""
    if summary.get("status") == "partial":
        return ""
    piece = summary.get("this_process")
    if piece is None:
        return "whole run" if "shear_wall_time_seconds" in summary else ""
    if str(piece.get("shear_times", "")).startswith("the whole run"):
        return "whole run"
    return f"last process only (from step {piece.get('first_step')})"


def max_energy_ratio(directory, cycles):
    """The largest E_kin/E_pot of the trace over the first `cycles` cycles, after the first 1 %
    of the first cycle (the program's quasi-static check)."""
    trace = read_csv(os.path.join(directory, "trace.csv"))
    k = int((trace["cycle"] == 0).sum())
    per_cycle = trace["step"][k] if len(trace["step"]) > k else float("inf")
    keep = (trace["step"] * 100 >= per_cycle) & (trace["step"] <= cycles * per_cycle)
    return float(trace["ekin_over_epot"][keep].max()) if keep.any() else float("nan")


def plot(path, factor, runs, cycles_asked):
    """runs: (setting, seed, directory) in order; each shown over its first cycles_asked cycles."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, grid = plt.subplots(2, 2, figsize=(13, 9))
    axes = grid.ravel()
    colors = {}
    longest = 1
    for setting, seed, directory in runs:
        color = colors.setdefault(setting, f"C{len(colors) % 10}")
        cycles = read_csv(os.path.join(directory, "cycles.csv"), cycles_asked + 1)
        longest = max(longest, int(cycles["cycle"][-1]))
        label = f"{factor} = {setting}, seed {seed}"
        axes[0].plot(cycles["cycle"], cycles["p"] / cycles["p"][0], "-", color=color, lw=1.2,
                     label=label)
        axes[1].plot(cycles["cycle"], cycles["p"], "-", color=color, lw=1.2, label=label)
    last_cycle = max(longest, SEED_LIMIT_FROM + 20)
    for ax, start, limit in ((axes[0], 1.0, SEED_LIMIT / SEED_P0), (axes[1], SEED_P0, SEED_LIMIT)):
        ax.plot([0], [start], "ks", ms=7, label="seed, figure 3: start")
        ax.plot([SEED_LIMIT_FROM, last_cycle], [limit, limit], "k--", lw=1.5,
                label="seed, figure 3: limit from cycle ~100")
        ax.set_xlabel("cycle")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel(r"$p/p_0$ at the start of the cycle")
    axes[0].set_ylim(0, 1.1)
    axes[1].set_ylabel(r"$p$ at the start of the cycle [N/m]")
    axes[1].set_ylim(bottom=0)
    axes[0].legend(fontsize=7)
    seen = set()
    for setting, seed, directory in runs:
        if setting in seen:
            continue
        seen.add(setting)
        trace = read_csv(os.path.join(directory, "trace.csv"))
        k = int((trace["cycle"] == 0).sum())  # samples per cycle
        trace = {key: v[:cycles_asked * k + 1] for key, v in trace.items()}
        full = (len(trace["step"]) - 1) // k  # the last complete cycle (a partial run's too)
        if full < 1:
            continue
        rows = slice((full - 1) * k, full * k + 1)
        axes[2].plot(trace["gamma"][rows], trace["p"][rows], color=colors[setting], lw=1.2,
                     label=f"{factor} = {setting}")
        axes[3].plot(trace["gamma"][rows], trace["tau_over_p"][rows], color=colors[setting],
                     lw=1.2)
    axes[2].set_ylabel(r"$p$ [N/m], last cycle")
    axes[3].set_ylabel(r"$\tau/p$, last cycle")
    for ax in axes[2:]:
        ax.set_xlabel(r"deviatoric strain $\gamma$")
        ax.grid(alpha=0.3)
    axes[2].legend(fontsize=7)
    fig.suptitle(f"cyclic pure shear: {factor}")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--factor", choices=FACTORS, required=True)
    parser.add_argument("--values", required=True, help="comma-separated settings of the factor")
    parser.add_argument("--name", help="the study's name: NAME.csv, NAME.png (default: the factor)")
    parser.add_argument("--amplitude", type=float, default=0.001)
    parser.add_argument("--profile", default="one-sided")
    parser.add_argument("--drive", default="default", help="a drive reading (see --factor drive)")
    parser.add_argument("--seeds", default="1", help="comma-separated preparation seeds")
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--cycles", type=int, default=100)
    parser.add_argument("--inertial-number", type=float, default=1e-3)
    parser.add_argument("--program", default=os.path.join(ROOT, "build/examples/cyclic_pure_shear"))
    parser.add_argument("--work", default=os.path.join(ROOT, "study-out"))
    parser.add_argument("--output", default=os.path.join(ROOT, "study-out"))
    parser.add_argument("--jobs", type=int, default=1, help="runs at a time (one thread each)")
    parser.add_argument("--checkpoint-every", type=int, default=1_000_000,
                        help="time steps between checkpoints (0: only when stopped by a signal), "
                             "so that a stopped study resumes")
    parser.add_argument("--dry-run", action="store_true", help="print the commands only")
    parser.add_argument("--report", action="store_true",
                        help="run nothing: tabulate and plot the runs as far as they have got")
    parser.add_argument("--smoke", action="store_true",
                        help="a tiny study (60 disks, 3 cycles) for the tests")
    args = parser.parse_args()
    ensure_plotting_python()
    if args.smoke:
        args.particles, args.cycles, args.checkpoint_every = 60, 3, 0
    try:
        args.seeds = [int(s) for s in args.seeds.split(",")]
        values = [v for v in args.values.split(",") if v]
        if not values:
            raise StudyError("--values is empty")
        if args.cycles < 1 or args.particles < 2 or args.jobs < 1:
            raise StudyError("--cycles, --particles and --jobs must be positive")
        if not os.access(args.program, os.X_OK):
            raise StudyError(f"{args.program}: not an executable (build cyclic_pure_shear, or "
                             "give --program)")
        name = args.name or args.factor
        plan = [r for v in values for r in run_settings(args, v)]
        packings = {}
        for _, particles, key, _, _ in plan:
            if (particles, key) not in packings and not args.report:
                packings[particles, key] = prepare_packing(args, particles, key)
        if args.report:
            found = [(r, longer_run(args, r[1], r[2], r[3]) or run_directory(args, r[1], r[2], r[3]))
                     for r in plan]
            plan = [r for r, d in found if started(d)]
            done = [(d, "reported") for _, d in found if started(d)]
            if not plan:
                raise StudyError("--report: no run of the study has a cycles.csv yet")
        else:
            with ThreadPoolExecutor(max_workers=args.jobs) as pool:
                futures = [pool.submit(run_one, args, particles, key, run_name, flags,
                                       packings[particles, key])
                           for _, particles, key, run_name, flags in plan]
                done = [f.result() for f in futures]
        if args.dry_run:
            return 0
        os.makedirs(args.output, exist_ok=True)
        table = os.path.join(args.output, f"{name}.csv")
        with open(table, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=COLUMNS)
            w.writeheader()
            for (setting, particles, key, _, _), (directory, _) in zip(plan, done):
                w.writerow({"setting": setting, **measures(directory, args, key[0], particles)})
        plot(os.path.join(args.output, f"{name}.png"), args.factor,
             [(setting, key[0], directory)
              for (setting, _, key, _, _), (directory, _) in zip(plan, done)], args.cycles)
        counts = {h: sum(1 for _, how in done if how == h)
                  for h in ("ran", "resumed", "reused", "reported")}
        what = (f"{counts['reported']} reported" if args.report else
                f"{counts['ran']} run, {counts['resumed']} resumed, {counts['reused']} reused")
        print(f"{name}: {what}; {table}, {os.path.join(args.output, name + '.png')}")
    except StudyError as e:
        print(f"figure3.py: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
