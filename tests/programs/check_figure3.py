#!/usr/bin/env python3
"""Smoke test of the figure-3 study tool (benchmarks/studies/figure3.py) at a tiny size.

Runs a two-setting drive study of 60 disks, 3 cycles, and checks the CSV (columns, one row per
run, p0 and the limit as the run's cycles.csv gives them), the PNG, and that a second invocation
reuses every finished run instead of running it again; given the fit tool and
fit_constitutive_model, fits the model to one of the runs both ways (figure3_fit.py) and checks
what each fit holds, ties and writes. Exits 77 (skipped) when no interpreter with numpy and
matplotlib is found.

usage: check_figure3.py PROGRAM FIGURE3_PY SCRATCH_DIR [FIGURE3_FIT_PY FIT_PROGRAM]
"""
import json
import csv
import os
import shutil
import subprocess
import sys

COLUMNS = ("setting,seed,N,cycles,p0,p10,p50,p100,p200,p_limit,limit_over_p0,cycles_to_5pct,"
           "max_ekin_over_epot,quasi_static,steps_per_cycle,cpu_seconds,wall_seconds,cost_covers,status,"
           "run")
failures = []


def check(condition, what):
    print(("ok    " if condition else "FAIL  ") + what)
    if not condition:
        failures.append(what)


def plotting_python():
    for candidate in (os.environ.get("GRANUM_PYTHON"), "/usr/bin/python3", "python3"):
        if candidate and subprocess.run([candidate, "-c", "import matplotlib, numpy"],
                                        capture_output=True).returncode == 0:
            return candidate
    return None


def check_fit(python, fit_tool, fit_program, row, tool, scratch):
    """figure3_fit.py on one smoke run: the limit-cycle fit over its last 3 cycles holds
    sigma_steady at the mean of the cycle starts after the first (its last ten); the whole-run
    fit holds the isotropic start (sigma0 = p0, tau0 = A0 = 0); both tie beta_A to
    2G/(sigma_steady s_max) (eq. 12) and write fit.json and the two overlay PNGs, not the curve."""
    run_dir = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
        os.path.abspath(tool)))), row["run"])
    with open(os.path.join(run_dir, "cycles.csv"), newline="") as f:
        p = [float(c["p"]) for c in csv.DictReader(f)]
    output = os.path.join(scratch, "fit")
    r = subprocess.run([python, fit_tool, "--run", run_dir, "--name", "smoke", "--last", "3",
                        "--output", output, "--program", fit_program],
                       capture_output=True, text=True)
    table = [line for line in r.stdout.splitlines() if line.startswith("| smoke |")]
    check(r.returncode == 0 and len(table) == 2,
          f"figure3_fit.py fits the run both ways, one table row each ({r.stderr.strip()[-300:]})")
    fits = {}
    for way in ("limit", "run"):
        directory = os.path.join(output, f"smoke_{way}")
        try:
            with open(os.path.join(directory, "fit.json")) as f:
                fits[way] = json.load(f)
        except (OSError, ValueError):
            fits[way] = {"parameters": {}, "held": [], "cycles": []}
        pngs = all(open(os.path.join(directory, n), "rb").read(8) == b"\x89PNG\r\n\x1a\n"
                   for n in ("fit_cycle.png", "fit_pressure_per_cycle.png")
                   if os.path.exists(os.path.join(directory, n)))
        check(pngs and os.path.exists(os.path.join(directory, "fit_cycle.png"))
              and not os.path.exists(os.path.join(directory, "fit_curve.csv")),
              f"{way} fit: fit.json and the overlay PNGs, without fit_curve.csv")
        q = fits[way]["parameters"]
        tie = 2 * q.get("G", 0) / (q.get("sigma_steady", 1) * q.get("s_max", 1)) if q else 0
        check(q and abs(q["beta_A"] - tie) <= 1e-9 * tie,
              f"{way} fit: beta_A = 2G/(sigma_steady s_max) = {tie:.6g} (eq. 12)")
    limit = sum(p[1:]) / len(p[1:])
    q, held = fits["limit"]["parameters"], fits["limit"]["held"]
    check(held == ["sigma_steady"] and abs(q.get("sigma_steady", 0) - limit) <= 1e-5 * limit
          and fits["limit"]["cycles"] == [0, 2],
          f"limit fit: cycles 0-2, sigma_steady held at the limit {limit:.6g}")
    q, held = fits["run"]["parameters"], fits["run"]["held"]
    check(sorted(held) == ["A0", "sigma0", "tau0"] and q.get("tau0") == 0 and q.get("A0") == 0
          and abs(q.get("sigma0", 0) - p[0]) <= 1e-5 * p[0],
          f"whole-run fit: the isotropic start held (sigma0 = p0 = {p[0]:.6g}, tau0 = A0 = 0)")


def main():
    program, tool, scratch = sys.argv[1:4]
    python = plotting_python()
    if python is None:
        print("skipped: no Python with numpy and matplotlib")
        return 77
    shutil.rmtree(scratch, ignore_errors=True)
    command = [python, tool, "--smoke", "--factor", "drive", "--values",
               "default,images-only-absolute", "--seeds", "3", "--program", program,
               "--work", scratch, "--output", scratch, "--name", "smoke"]
    r = subprocess.run(command, capture_output=True, text=True)
    check(r.returncode == 0 and "2 run, 0 resumed, 0 reused" in r.stdout,
          f"the study runs its two settings ({r.stdout.strip()[-120:]} {r.stderr.strip()[-300:]})")
    table = os.path.join(scratch, "smoke.csv")
    with open(table, newline="") as f:
        header = f.readline().strip()
        f.seek(0)
        rows = list(csv.DictReader(f))
    check(header == COLUMNS, "smoke.csv columns")
    check([r["setting"] for r in rows] == ["default", "images-only-absolute"]
          and all(r["seed"] == "3" and r["N"] == "60" and r["cycles"] == "3" for r in rows),
          "one row per setting, with the seed, N and cycles run")
    check(all(r["cost_covers"] == "whole run" and float(r["cpu_seconds"]) >= 0 for r in rows),
          "the cost columns cover each whole run")
    for row in rows:
        run_dir = os.path.join(os.path.dirname(os.path.dirname(os.path.dirname(
            os.path.abspath(tool)))), row["run"])
        with open(os.path.join(run_dir, "cycles.csv"), newline="") as f:
            p = [float(c["p"]) for c in csv.DictReader(f)]
        # cycles 1..3: all of them are among the last ten cycle starts
        limit = sum(p[1:]) / len(p[1:])
        check(len(p) == 4 and abs(float(row["p0"]) - p[0]) <= 1e-5 * p[0]
              and abs(float(row["p_limit"]) - limit) <= 1e-5 * limit
              and abs(float(row["limit_over_p0"]) - limit / p[0]) <= 1e-4
              and row["p10"] == "" and 0 <= int(row["cycles_to_5pct"]) <= 3,
              f"{row['setting']}: p0 {row['p0']}, limit {row['p_limit']} as cycles.csv gives them")
    with open(os.path.join(scratch, "smoke.png"), "rb") as f:
        check(f.read(8) == b"\x89PNG\r\n\x1a\n", "smoke.png is a PNG")
    # every run of the same packing reads it: the two start from one pressure
    check(len(rows) == 2 and rows[0]["p0"] == rows[1]["p0"], "both settings start from one packing")
    r = subprocess.run(command, capture_output=True, text=True)
    check(r.returncode == 0 and "0 run, 0 resumed, 2 reused" in r.stdout,
          f"a second invocation reuses the finished runs ({r.stdout.strip()[-80:]})")
    if len(sys.argv) >= 6:
        check_fit(python, sys.argv[4], sys.argv[5], rows[0], tool, scratch)
    # a preparation reading makes its own packing; the rate's quasi-static limit runs FIRE steps
    r = subprocess.run([python, tool, "--smoke", "--factor", "preparation", "--values", "fire",
                        "--seeds", "3", "--program", program, "--work", scratch, "--output",
                        scratch, "--name", "smoke_preparation"], capture_output=True, text=True)
    check(r.returncode == 0 and os.path.isfile(os.path.join(
              scratch, "packings", "N60_s3_fire", "packing_initial.csv")),
          f"--factor preparation prepares packings/N60_s3_fire ({r.stderr.strip()[-300:]})")
    with open(os.path.join(scratch, "smoke_preparation.csv"), newline="") as f:
        fire = list(csv.DictReader(f))
    check(len(fire) == 1 and fire[0]["setting"] == "fire" and fire[0]["p0"] != rows[0]["p0"]
          and "N60_s3_fire" in fire[0]["run"],
          "the FIRE-relaxed packing is another packing (another p0), run in its own directory")
    r = subprocess.run([python, tool, "--smoke", "--factor", "rate", "--values", "quasi-static",
                        "--seeds", "3", "--program", program, "--work", scratch, "--output",
                        scratch, "--name", "smoke_qs"], capture_output=True, text=True)
    with open(os.path.join(scratch, "smoke_qs.csv"), newline="") as f:
        qs = list(csv.DictReader(f))
    check(r.returncode == 0 and len(qs) == 1 and qs[0]["run"].endswith("_qs_c3")
          and qs[0]["quasi_static"] == "1"
          and abs(float(qs[0]["p0"]) - float(rows[0]["p0"])) <= 1e-3 * float(rows[0]["p0"]),
          f"--factor rate quasi-static runs FIRE steps from the same packing (p0 of its first "
          f"minimum {qs[0]['p0'] if qs else '-'} against {rows[0]['p0']}) "
          f"({r.stderr.strip()[-300:]})")
    r = subprocess.run([python, tool, "--smoke", "--factor", "preparation", "--values",
                        "compression=-1", "--program", program, "--work", scratch, "--output",
                        scratch], capture_output=True, text=True)
    check(r.returncode == 1 and "unknown preparation 'compression=-1'" in r.stderr,
          "a preparation reading with a bad number is refused by name")
    # the strain-step study beside it: one row per (seed, S), the finest S its own reference
    steps_tool = os.path.join(os.path.dirname(os.path.abspath(tool)), "strain_steps.py")
    r = subprocess.run([python, steps_tool, "--particles", "60", "--seeds", "3,4", "--steps",
                        "80,160", "--cycles", "2", "--from-cycle", "1", "--program", program,
                        "--work", scratch, "--output", scratch, "--name", "smoke_steps"],
                       capture_output=True, text=True)
    steps_rows = []
    if r.returncode == 0:
        with open(os.path.join(scratch, "smoke_steps.csv"), newline="") as f:
            steps_rows = list(csv.DictReader(f))
    check(sorted((q["seed"], int(q["strain_steps_per_cycle"])) for q in steps_rows)
          == [("3", 80), ("3", 160), ("4", 80), ("4", 160)],
          f"strain_steps.py: a row per seed and step count ({r.stderr.strip()[-300:]})")
    finest = [q for q in steps_rows if q["strain_steps_per_cycle"] == "160"]
    check(finest and all(float(q["rms_p_shape_vs_finest"]) == 0
                         and float(q["rms_tau_over_p_vs_finest"]) == 0 for q in finest)
          and os.path.isfile(os.path.join(scratch, "smoke_steps.png")),
          "strain_steps.py: the finest step count is its own reference (RMS 0); a PNG")
    r = subprocess.run([python, tool, "--smoke", "--factor", "drive", "--values", "sideways",
                        "--program", program, "--work", scratch, "--output", scratch],
                       capture_output=True, text=True)
    check(r.returncode == 1 and "unknown drive reading 'sideways'" in r.stderr,
          "an unknown reading is refused by name")
    print(f"{len(failures)} failed" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
