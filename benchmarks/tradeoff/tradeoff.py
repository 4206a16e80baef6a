#!/usr/bin/env python3
"""Speed against accuracy on the seed scene: every knob of cyclic_pure_shear against a reference.

One packing is prepared once and every run starts from it (--input). Each run's error is measured
in two ways, because trajectories of a dense packing are chaotic and a long-run difference
measures decorrelation rather than accuracy:

  half-cycle errors  over the samples of the first half-cycle from the shared start, against the
                     reference run: rms(p - p_ref)/mean(p_ref), rms(tau - tau_ref)/mean(p_ref),
                     rms(E_kin/E_pot - ref) (absolute: the quasi-static reference has none)
  loop errors        the p-gamma and tau/p-gamma loops averaged over all cycles at equal phase,
                     rms(p - p_ref)/mean(p_ref) and rms(tau/p - ref), set against the same
                     differences between the reference run and the reference setting on
                     packings prepared with other seeds (the seed-to-seed scatter)

Writes OUTPUT/tradeoff.csv (one row per run) and OUTPUT/tradeoff.png (cost against error). The
runs, their outputs and the packings are kept under --work; --reuse takes the runs found there
instead of running them again (to redraw the figure or rewrite the table).

usage: tradeoff.py [--program build/examples/cyclic_pure_shear] [--particles 2000] [--cycles 4]
                   [--repeats 3]
                   [--seeds 3] [--work build/tradeoff] [--output docs/tradeoff] [--reuse] [--smoke]
"""
import argparse
import csv
import json
import math
import os
import platform
import resource
import subprocess
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
COLUMNS = ["knob", "setting", "wall_seconds", "cpu_seconds", "particle_steps_per_second",
           "error_p", "error_tau", "error_ekin_over_epot", "reference", "loop_error_p",
           "loop_error_p_shape", "loop_error_tau_over_p", "steps", "particles", "time_step",
           "repeats", "status", "run"]


def fail(message):
    sys.exit(f"tradeoff.py: {message}")


class Study:
    def __init__(self, args):
        self.args = args
        self.program = os.path.abspath(args.program)
        self.work = os.path.abspath(args.work)
        os.makedirs(self.work, exist_ok=True)
        self.cpu_total = self.wall_total = 0.0  # of every process of the study, reused or not

    def command(self, args, out):
        return ["nice", "-n", "19", self.program, *args, "--output", out, "--no-plots", "--quiet"]

    def execute(self, name, args):
        """Runs the program into WORK/name (or reuses it); its summary.json."""
        out = os.path.join(self.work, name)
        summary_path = os.path.join(out, "summary.json")
        if not (self.args.reuse and os.path.exists(summary_path)):
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            start = time.perf_counter()
            r = subprocess.run(self.command(args, out), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
            wall = time.perf_counter() - start
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            print(f"  {name}: {wall:.1f} s wall, {cpu:.1f} s CPU (process)", flush=True)
            if r.returncode != 0 and not os.path.exists(summary_path):
                fail(f"{name} failed ({r.returncode}): {r.stderr.strip()[-400:]}")
            with open(os.path.join(out, "process_time.json"), "w") as f:
                json.dump({"wall_seconds": wall, "cpu_seconds": cpu}, f)
        with open(os.path.join(out, "process_time.json")) as f:
            used = json.load(f)
        self.cpu_total += used["cpu_seconds"]
        self.wall_total += used["wall_seconds"]
        with open(summary_path) as f:
            return json.load(f)

    def prepare(self, seed):
        """A packing of the seed scene prepared with `seed` (and one default cycle)."""
        name = f"packing_seed{seed}"
        self.execute(name, ["--particles", str(self.args.particles), "--seed", str(seed),
                            "--cycles", "1", "--threads", "1"])
        return os.path.join(self.work, name, "packing_initial.csv")


def read_trace(run_dir):
    with open(os.path.join(run_dir, "trace.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    return {key: [float(r[key]) for r in rows] for key in rows[0]} if rows else {}


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


def mean(values):
    return sum(values) / len(values)


def half_cycle_errors(trace, ref, samples):
    """Errors over rows 0 … samples/2 (the first half-cycle) against the reference."""
    n = samples // 2 + 1
    if len(trace.get("p", [])) < n or len(ref["p"]) < n:
        return float("nan"), float("nan"), float("nan")
    scale = mean(ref["p"][:n])
    dp = [a - b for a, b in zip(trace["p"][:n], ref["p"][:n])]
    dt = [a - b for a, b in zip(trace["tau"][:n], ref["tau"][:n])]
    dr = [a - b for a, b in zip(trace["ekin_over_epot"][:n], ref["ekin_over_epot"][:n])]
    return rms(dp) / scale, rms(dt) / scale, rms(dr)


def loops(trace, samples):
    """p and tau/p averaged over the run's whole cycles at equal phase (one value per phase)."""
    cycles = (len(trace.get("p", [])) - 1) // samples
    if cycles < 1:
        return None
    fold = lambda key: [mean([trace[key][c * samples + k] for c in range(cycles)])
                        for k in range(samples)]
    return {"p": fold("p"), "tau_over_p": fold("tau_over_p")}


def loop_errors(a, b):
    """rms(p - p_ref)/mean(p_ref), the same of p/mean(p) (the loop's shape), rms(tau/p - ref)."""
    if a is None or b is None:
        return float("nan"), float("nan"), float("nan")
    ma, mb = mean(a["p"]), mean(b["p"])
    return (rms([x - y for x, y in zip(a["p"], b["p"])]) / mb,
            rms([x / ma - y / mb for x, y in zip(a["p"], b["p"])]),
            rms([x - y for x, y in zip(a["tau_over_p"], b["tau_over_p"])]))


def pareto(points):
    """Indices of the points (cost, error) that no other point beats in both."""
    best = []
    for i, (c, e) in enumerate(points):
        if not (math.isfinite(c) and math.isfinite(e)):
            continue
        if not any(j != i and c2 <= c and e2 <= e and (c2 < c or e2 < e)
                   for j, (c2, e2) in enumerate(points) if math.isfinite(c2) and math.isfinite(e2)):
            best.append(i)
    return best


def runs_of(args):
    """(knob, setting, run name, flags, reference run name); the references first."""
    tc = 50 * args.dt50  # the contact time of the lightest pair: the default Δt is t_c/50
    period = args.steps50 * args.dt50  # the default cycle (inertial number 1e-3)

    def step(d):
        """Δt ≈ t_c/d that divides the default cycle into a multiple of 80 steps."""
        steps = max(80, round(args.steps50 * d / 50 / 80) * 80)
        return ["--dt", repr(period / steps), "--steps-per-cycle", str(steps)]

    cyc = ["--cycles", str(args.cycles)]
    one = ["--threads", "1"]
    dyn_ref = "dt_200"
    aqs_ref = "aqs_fire"
    # AQS with FIRE at 1e-10, the tightest tolerance the solvers reach on this scene: at 1e-11
    # and below the residual stalls at 1-4e-11 (rounding) and every strain step runs to the
    # iteration limit (minutes each)
    runs = [("dt", "t_c/200", "dt_200", [*step(200), *cyc, *one], None),
            ("aqs", "fire 1e-10", aqs_ref,
             ["--solver", "fire", "--tolerance", "1e-10", *cyc, *one], None)]
    for d in (10, 20, 50, 100):
        runs.append(("dt", f"t_c/{d}", f"dt_{d}", [*step(d), *cyc, *one], dyn_ref))
    # the rate at Δt = t_c/50 (the default), against AQS on the same packing
    for i in ("1e-2", "3e-3", "1e-3", "3e-4", "1e-4"):
        runs.append(("inertial_number", i, f"rate_{i}",
                     ["--inertial-number", i, *cyc, *one], aqs_ref))
    if not args.smoke:
        for solver in ("fire", "cg", "trust-region"):
            for tol in ("1e-4", "1e-6", "1e-8", "1e-10"):
                runs.append((f"tolerance_{solver}", tol, f"tol_{solver}_{tol}",
                             ["--solver", solver, "--tolerance", tol, "--cycles", "1", *one],
                             aqs_ref))
    # the rest at the default Δt and rate, against the default run in double
    default = "rate_1e-3"
    runs.append(("precision", "float", "float", ["--precision", "float", *cyc, *one], default))
    for skin in ("0.05", "0.1", "0.5", "1"):
        runs.append(("skin", skin, f"skin_{skin}", ["--skin", skin, *cyc, *one], default))
    runs.append(("energy_tracking", "off", "untracked", ["--no-energy-tracking", *cyc, *one],
                 default))
    runs.append(("threads", "2", "threads_2", ["--threads", "2", *cyc], default))
    # joint settings, against the quasi-static answer
    for dt, prec, rate in ((10, "float", "1e-2"), (20, "float", "3e-3"), (20, "float", "1e-3"),
                           (50, "float", "3e-4"), (100, "double", "1e-4")):
        runs.append(("joint", f"t_c/{dt} {prec} I={rate}", f"joint_{dt}_{prec}_{rate}",
                     ["--dt", repr(tc / dt), "--precision", prec, "--inertial-number", rate,
                      *cyc, *one], aqs_ref))
    return runs


def machine():
    model = "unknown CPU"
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{model}, {os.cpu_count()} cores, {platform.system()} {platform.release()}"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--program", default=os.path.join(ROOT, "build/examples/cyclic_pure_shear"))
    parser.add_argument("--particles", type=int, default=2000)
    parser.add_argument("--cycles", type=int, default=4, help="cycles of the loop comparison")
    parser.add_argument("--seeds", type=int, default=3,
                        help="packings of other seeds for the reference's scatter")
    parser.add_argument("--work", default=os.path.join(ROOT, "build/tradeoff"))
    parser.add_argument("--output", default=os.path.join(ROOT, "docs/tradeoff"))
    parser.add_argument("--repeats", type=int, default=3,
                        help="runs of the speed-only knobs (precision, skin, energy tracking, the "
                             "default); the smallest time is reported")
    parser.add_argument("--reuse", action="store_true", help="take the runs found in --work")
    parser.add_argument("--smoke", action="store_true",
                        help="a seconds-long check of the driver (200 disks, 1 cycle, no tolerances)")
    args = parser.parse_args()
    if args.smoke:
        args.particles, args.cycles, args.seeds, args.repeats = 200, 1, 1, 1
    if not os.access(args.program, os.X_OK):
        fail(f"{args.program} is not an executable: build the target cyclic_pure_shear first")
    study = Study(args)

    print(f"preparing the shared packing of {args.particles} disks (seed 1) ...", flush=True)
    packing = study.prepare(1)
    with open(os.path.join(study.work, "packing_seed1", "summary.json")) as f:
        params = json.load(f)["parameters"]
    args.dt50, args.steps50 = params["time_step"], params["steps_per_cycle"]  # t_c/50, I = 1e-3
    samples = 80

    rows, traces, summaries = [], {}, {}
    for knob, setting, name, flags, ref in runs_of(args):
        summary = study.execute(name, ["--input", packing, *flags])
        trace = read_trace(os.path.join(study.work, name))
        traces[name], summaries[name] = trace, summary
        statics = summary["parameters"]["solver"] != "verlet"
        # the knobs that change the speed alone are run `repeats` times: the least disturbed
        # run (the smallest time) is the one reported
        times = [(summary["shear_wall_time_seconds"], summary["shear_cpu_time_seconds"])]
        if knob in ("precision", "skin", "energy_tracking") or name in ("rate_1e-3", "dt_50"):
            for k in range(2, args.repeats + 1):
                again = study.execute(f"{name}_r{k}", ["--input", packing, *flags])
                times.append((again["shear_wall_time_seconds"], again["shear_cpu_time_seconds"]))
        wall, cpu = min(t[0] for t in times), min(t[1] for t in times)
        row = {"knob": knob, "setting": setting, "run": name, "repeats": len(times),
               "wall_seconds": wall, "cpu_seconds": cpu,
               # per CPU second of the shear (all threads): on a shared machine the wall time
               # of a niced run measures the other processes as much as this one
               "particle_steps_per_second":
                   float("nan") if statics
                   else summary["steps"] * summary["parameters"]["particles"] / cpu,
               "steps": summary["steps"], "particles": summary["parameters"]["particles"],
               "status": summary["status"], "reference": ref or "(reference)",
               "time_step": float("nan") if statics else summary["parameters"]["time_step"]}
        if ref is None:
            row.update({"error_p": 0.0, "error_tau": 0.0, "error_ekin_over_epot": 0.0,
                        "loop_error_p": 0.0, "loop_error_p_shape": 0.0,
                        "loop_error_tau_over_p": 0.0})
        else:
            e = half_cycle_errors(trace, traces[ref], samples)
            l = loop_errors(loops(trace, samples), loops(traces[ref], samples))
            row.update({"error_p": e[0], "error_tau": e[1], "error_ekin_over_epot": e[2],
                        "loop_error_p": l[0], "loop_error_p_shape": l[1],
                        "loop_error_tau_over_p": l[2]})
        rows.append(row)

    # the seed-to-seed scatter of the reference setting (other packings, same flags)
    ref_flags = next(f for _, _, n, f, _ in runs_of(args) if n == "dt_200")
    for seed in range(2, 2 + args.seeds):
        print(f"preparing the packing of seed {seed} ...", flush=True)
        name = f"seed_{seed}"
        summary = study.execute(name, ["--input", study.prepare(seed), *ref_flags])
        trace = read_trace(os.path.join(study.work, name))
        l = loop_errors(loops(trace, samples), loops(traces["dt_200"], samples))
        rows.append({"knob": "seed", "setting": str(seed), "run": name,
                     "wall_seconds": summary["shear_wall_time_seconds"],
                     "cpu_seconds": summary.get("shear_cpu_time_seconds", float("nan")),
                     "particle_steps_per_second": summary["steps"] * summary["parameters"]["particles"]
                     / summary["shear_cpu_time_seconds"],
                     "steps": summary["steps"], "particles": summary["parameters"]["particles"],
                     "status": summary["status"], "reference": "dt_200 (another packing)",
                     "error_p": float("nan"), "error_tau": float("nan"),
                     "error_ekin_over_epot": float("nan"),
                     "loop_error_p": l[0], "loop_error_p_shape": l[1],
                     "loop_error_tau_over_p": l[2],
                     "time_step": summary["parameters"]["time_step"], "repeats": 1})

    # the skin changes the cost only: the stress of the shared start (forces of one
    # configuration, the list built with each skin) must equal the default's to rounding
    keys = ["sigma_xx", "sigma_yy", "sigma_xy"]
    base = traces["rate_1e-3"]
    scale = max(abs(base[k][0]) for k in keys)
    worst = max(abs(traces[n][k][0] - base[k][0]) / scale
                for n in traces if n.startswith("skin_") for k in keys)
    print(f"skin: the initial stress differs from the default skin's by {worst:.2e} "
          "(relative to its largest component)")
    if not worst < 1e-12:
        fail(f"the skin changed the forces on the shared start by {worst:.2e}, beyond rounding")

    os.makedirs(args.output, exist_ok=True)
    table = os.path.join(args.output, "tradeoff.csv")
    with open(table, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r[k], float) else r[k]) for k in COLUMNS})
    scatter = [r for r in rows if r["knob"] == "seed"]
    info = {"machine": machine(), "particles": args.particles, "cycles": args.cycles,
            "samples_per_cycle": samples, "dt_default_t_c_over_50": args.dt50,
            "initial_pressure": summaries["dt_200"]["initial_pressure"],
            "seed_scatter_loop_error_p": mean([r["loop_error_p"] for r in scatter]),
            "seed_scatter_loop_error_p_shape": mean([r["loop_error_p_shape"] for r in scatter]),
            "seed_scatter_loop_error_tau_over_p":
                mean([r["loop_error_tau_over_p"] for r in scatter]),
            "skin_initial_stress_difference": worst,
            "study_cpu_seconds": study.cpu_total, "study_wall_seconds": study.wall_total}
    with open(os.path.join(args.output, "tradeoff.json"), "w") as f:
        json.dump(info, f, indent=1)
        f.write("\n")
    print(f"wrote {table} ({len(rows)} runs); the study's processes took {study.cpu_total:.0f} s "
          f"of CPU in {study.wall_total:.0f} s")

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        print("tradeoff.png not made: this Python has no matplotlib (run the script with the "
              "interpreter the examples' plots use, e.g. /usr/bin/python3)")
        return
    plot(rows, info, os.path.join(args.output, "tradeoff.png"))


def plot(rows, info, path):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    floor = 1e-16  # runs identical to their reference (error 0) are drawn here
    half = "error of p over the first half-cycle (rms / mean p of the reference)"
    loop = "error of the cycle-averaged tau/p loop (rms of the difference)"
    panels = [("dynamics: against Δt = t_c/200, or the default run",
               lambda r: r["reference"] in ("dt_200", "rate_1e-3"), "error_p", half),
              ("against the quasi-static answer (AQS, FIRE, 1e-10)",
               lambda r: r["reference"] == "aqs_fire", "error_p", half),
              ("tau/p loops against the quasi-static answer",
               lambda r: r["reference"] == "aqs_fire" and r["knob"] in ("inertial_number", "joint"),
               "loop_error_tau_over_p", loop)]
    markers = "osD^v<>pPX*h"
    knobs = [k for k in dict.fromkeys(r["knob"] for r in rows) if k not in ("seed",)]
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.6))
    for ax, (title, chosen, key, xlabel) in zip(axes, panels):
        sel = [r for r in rows if chosen(r)]
        pts = [(r["cpu_seconds"], max(r[key], floor)) for r in sel]
        for knob in knobs:
            mine = [(c, e, r) for (c, e), r in zip(pts, sel) if r["knob"] == knob]
            if not mine:
                continue
            m = markers[knobs.index(knob) % len(markers)]
            ax.scatter([e for _, e, _ in mine], [c for c, _, _ in mine], marker=m, s=40,
                       label=knob)
            for c, e, r in mine:
                ax.annotate(r["setting"], (e, c), fontsize=6, xytext=(3, 3),
                            textcoords="offset points")
        best = pareto(pts)
        ax.scatter([pts[i][1] for i in best], [pts[i][0] for i in best], s=160,
                   facecolors="none", edgecolors="k", linewidths=1.2,
                   label="no run cheaper and more accurate")
        if key == "loop_error_tau_over_p":
            ax.axvline(info["seed_scatter_loop_error_tau_over_p"], color="gray", ls="--", lw=1,
                       label="seed-to-seed scatter of the reference's loop")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel(xlabel)
        ax.set_ylabel("CPU seconds of the shear")
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"Cost against error, {info['particles']} disks, {info['cycles']} cycles "
                 f"(error 0 drawn at {floor:g})", fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
