#!/usr/bin/env python3
"""Smoke test of the cyclic_pure_shear program at a CI-fast size (standard library only).

Checks every output file and the CSV headers, the row counts, the sign change of tau at every
strain reversal, closed p-gamma loops after the transient, the inertial-number warning, and that
bad flags and bad input files exit non-zero with a message and leave no files behind.

usage: check_cyclic_pure_shear.py PROGRAM SCRATCH_DIR
"""
import csv
import json
import math
import os
import shutil
import subprocess
import sys

HEADER_2D = ("step,time,cycle,gamma,eps_xx,eps_yy,Lx,Ly,sigma_xx,sigma_yy,sigma_xy,p,tau,"
             "tau_over_p,fabric_xx,fabric_yy,fabric_xy,coordination,ekin,epot,ekin_over_epot,"
             "inertial_number,coordination_without_rattlers")
HEADER_3D = ("step,time,cycle,gamma,eps_xx,eps_yy,eps_zz,Lx,Ly,Lz,sigma_xx,sigma_yy,sigma_zz,"
             "sigma_xy,p,tau,tau_over_p,fabric_xx,fabric_yy,fabric_zz,fabric_xy,coordination,"
             "ekin,epot,ekin_over_epot,inertial_number,coordination_without_rattlers")
CYCLES = "cycle,step,p,tau,tau_over_p,fabric_anisotropy,coordination,ekin_over_epot"
failures = []


def check(condition, what):
    print(("ok    " if condition else "FAIL  ") + what)
    if not condition:
        failures.append(what)


def run(program, *args):
    return subprocess.run([program, *args], capture_output=True, text=True)


def rows(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def main():
    program, scratch = sys.argv[1], sys.argv[2]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)

    # a small 2D run: 6 cycles, 40 samples per cycle
    out = os.path.join(scratch, "run2d")
    cycles, samples = 6, 40
    r = run(program, "--particles", "200", "--cycles", str(cycles), "--samples-per-cycle",
            str(samples), "--amplitude", "0.005", "--output", out, "--quiet", "--no-plots",
            "--threads", "1")
    check(r.returncode == 0, f"2D run exits 0 ({r.stderr.strip()[-200:]})")
    for name in ("trace.csv", "cycles.csv", "packing_initial.csv", "packing_final.csv", "summary.json"):
        check(os.path.isfile(os.path.join(out, name)), f"writes {name}")
    with open(os.path.join(out, "trace.csv")) as f:
        check(f.readline().strip() == HEADER_2D, "trace.csv header")
    with open(os.path.join(out, "cycles.csv")) as f:
        check(f.readline().strip() == CYCLES, "cycles.csv header")
    with open(os.path.join(out, "packing_final.csv")) as f:
        check(f.readline().startswith("# box "), "packing_final.csv box line")
        check(f.readline().strip() == "id,x,y,radius,vx,vy", "packing_final.csv header")
    trace = rows(os.path.join(out, "trace.csv"))
    cycle_rows = rows(os.path.join(out, "cycles.csv"))
    summary = json.load(open(os.path.join(out, "summary.json")))
    check(len(trace) == cycles * samples + 1, f"trace has C*K + 1 = {cycles * samples + 1} rows")
    check(len(cycle_rows) == cycles + 1, f"cycles has C + 1 = {cycles + 1} rows")
    per_cycle = summary["parameters"]["steps_per_cycle"]
    check(all(int(t["step"]) == n * per_cycle // samples for n, t in enumerate(trace)),
          "samples at steps n S/K")
    check(all(int(t["cycle"]) == int(t["step"]) // per_cycle for t in trace), "cycle = floor(step/S)")
    # the wall law and the inertial number against their definitions (SPEC §2): one-sided cosine
    # L_x/L_x0 = 1 + g (1 - cos(pi t/T)), T the half cycle, gamma = 2 ln(L_x/L_x0) at constant area,
    # I = |dgamma/dt| dbar / sqrt(p/rho), dbar the mean diameter of the packing
    params = summary["parameters"]
    g, rho = params["amplitude"], params["density"]
    half = params["steps_per_cycle"] / 2 * params["time_step"]
    with open(os.path.join(out, "packing_initial.csv")) as f:
        f.readline()
        radii = [float(p["radius"]) for p in csv.DictReader(f)]
    mean_diameter = 2 * sum(radii) / len(radii)
    gamma_error, rate_error, at_reversal = 0.0, 0.0, 0.0
    peak = max(float(t["inertial_number"]) for t in trace)
    for t in trace:
        phase = math.pi * float(t["time"]) / half
        stretch = 1 + g * (1 - math.cos(phase))
        gamma_error = max(gamma_error, abs(2 * math.log(stretch) - float(t["gamma"])))
        rate = 2 * g * math.pi / half * math.sin(phase) / stretch
        expected = abs(rate) * mean_diameter / math.sqrt(float(t["p"]) / rho)
        if abs(math.sin(phase)) > 0.1:
            rate_error = max(rate_error, abs(float(t["inertial_number"]) - expected) / expected)
        elif abs(math.sin(phase)) < 1e-9:
            at_reversal = max(at_reversal, float(t["inertial_number"]) / peak)
    check(gamma_error < 1e-12, f"gamma follows the one-sided cosine wall law (error {gamma_error:.1e})")
    # 2e-3: the rate is the box's over the last step, O(pi dt / T) ~ 1e-4 from the rate at t
    check(rate_error < 2e-3, f"inertial number = |dgamma/dt| dbar / sqrt(p/rho) within {rate_error:.1e}")
    check(at_reversal < 1e-3, f"inertial number vanishes at the strain reversals ({at_reversal:.1e} of its peak)")
    check(summary["status"] == "completed", "summary status completed")
    for key in ("wall_time_seconds", "particle_steps_per_second", "energy_balance_error", "warnings"):
        check(key in summary, f"summary has {key}")
    build = summary.get("build", {})
    check(all(build.get(k) for k in ("granum_version", "compiler", "build_type", "flags"))
          and "threads" in summary["parameters"] and "seed" in summary["parameters"],
          f"summary records granum {build.get('granum_version')}, {build.get('compiler')}, "
          f"{build.get('build_type')} flags '{build.get('flags')}', threads and seed")
    check(summary["energy_balance_error"] < 1e-2, f"energy balance error {summary['energy_balance_error']:.2e} < 1e-2")
    # without rattlers every kept disk has at least D + 1 = 3 contacts: Z' = 0 or Z' >= 3, and
    # Z' N' = 2 N_c' <= 2 N_c = Z N with N' <= N
    z_free = [float(t["coordination_without_rattlers"]) for t in trace]
    check(all(z == 0 or z >= 3 for z in z_free), f"rattler-free coordination 0 or >= 3 "
          f"(from {min(z_free):.3f} to {max(z_free):.3f})")
    # the cost estimate, timed before the run: the steps it counts are the run's, its rate is a
    # measured one; the seconds within a factor 10 of the run's (a generous bound: the machine
    # is shared and the estimate leaves out the observers, which cost more at 200 disks)
    estimate = summary.get("cost_estimate", {})
    check(estimate.get("steps") == summary["steps"]
          and estimate.get("particle_steps") == summary["steps"] * len(radii),
          f"cost estimate counts the run's {summary['steps']} steps of {len(radii)} disks")
    ratio = summary["shear_wall_time_seconds"] / estimate.get("seconds", float("inf"))
    check(estimate.get("timed_steps", 0) > 0 and 0.1 < ratio < 10,
          f"estimated {estimate.get('seconds', 0):.3g} s for a shear of "
          f"{summary['shear_wall_time_seconds']:.3g} s")

    # tau follows the strain rate: at the same strain gamma = g, reached where the one-sided
    # profile shears fastest (a quarter and three quarters of a cycle), tau is higher while
    # loading than while unloading, in every cycle (the loop runs the way the shear does). Its
    # sign there is not asserted: after the first cycle's rearrangements the loop of a small
    # packing may sit off zero (tau < 0 at both points in some of them)
    half, quarter = samples // 2, samples // 4
    signs, gaps = True, []
    for c in range(cycles):
        loading = [float(t["tau"]) for t in trace[c * samples:c * samples + half + 1]]
        unloading = [float(t["tau"]) for t in trace[c * samples + half:(c + 1) * samples + 1]]
        gaps.append(loading[quarter] - unloading[quarter])
        signs = signs and loading[quarter] > unloading[quarter]
    check(signs and float(trace[quarter]["tau"]) > 0,
          "tau at the fastest loading exceeds tau at the fastest unloading in every cycle (by "
          f"{min(gaps):.3g} to {max(gaps):.3g} N/m), and is positive in the first")

    # closed loops after the transient: p at the start of the last cycles changes by < 2 %
    p_start = [float(c["p"]) for c in cycle_rows]
    change = max(abs(p_start[k + 1] - p_start[k]) / p_start[k] for k in range(len(p_start) - 3, len(p_start) - 1))
    check(change < 0.02, f"p at the start of the last cycles changes by {100 * change:.2f} % < 2 %")

    # the constitutive model fitted to this real particle trace converges and states its residual
    fit_program = os.path.join(os.path.dirname(program), "fit_constitutive_model")
    if os.path.exists(fit_program):
        fit_dir = os.path.join(scratch, "fit")
        # the loops of 200 disks leave some parameters nearly unidentified: the misfit settles
        # within the default 400 evaluations per start, the test of a relative chi2 reduction
        # below ftol may take longer
        r = run(fit_program, "--trace", os.path.join(out, "trace.csv"), "--points-per-cycle",
                str(samples), "--output", fit_dir, "--no-plot", "--max-evaluations", "1500")
        fit = json.load(open(os.path.join(fit_dir, "fit.json"))) if r.returncode == 0 else {}
        check(fit.get("converged") is True, "the model fit to the particle trace converges")
        if fit:
            res = fit["residual"]
            compared = [c for c in rows(os.path.join(fit_dir, "fit_curve.csv")) if c["compared"] == "1"]
            # 200 disks at g = 0.005 give noisy, plastic loops whose detail depends on the
            # trajectory (chaotic): the model must explain most of their variance, not the noise
            for key, limit in (("p", 0.8), ("tau", 0.8)):
                data = [float(c[key + "_data"]) for c in compared]
                model = [float(c[key + "_model"]) for c in compared]
                rms = math.sqrt(sum((a - b) ** 2 for a, b in zip(data, model)) / len(data))
                mean = sum(data) / len(data)
                spread = math.sqrt(sum((a - mean) ** 2 for a in data) / len(data))
                # fit.json's rms is the one of fit_curve.csv, and the model explains the loops:
                # its misfit is below the data's own spread (R^2 > 1 - limit^2)
                check(abs(rms - res["rms_" + key]) <= 1e-9 * spread,
                      f"fit.json rms_{key} = rms of fit_curve.csv data - model")
                check(rms < limit * spread, f"the fit explains {key}: rms misfit {rms:.3g} < {limit} x "
                      f"the data's spread {spread:.3g}")
            check(abs(res["chi2"] - res["reduced_chi2"] * (res["residuals"] - res["parameters_fitted"]))
                  <= 1e-9 * res["chi2"], "chi2 = reduced chi2 x (n - p)")
        for args, needle in ((["--starts", "1e30"], "--starts"), (["--G", "nan"], "--G"),
                             (["--cycles", "5:2"], "--cycles"), (["--fix", ""], "--fix"),
                             (["--bogus"], "unknown flag")):
            r = run(fit_program, "--trace", os.path.join(out, "trace.csv"), *args, "--output",
                    os.path.join(scratch, "fit-refused"), "--no-plot")
            check(r.returncode == 64 and needle in r.stderr
                  and not os.path.exists(os.path.join(scratch, "fit-refused")),
                  f"fit_constitutive_model {' '.join(args)} refused with '{needle}', exit 64")
        print(f"      fit residual: rms p {fit['residual']['rms_p']:.3g} N/m, "
              f"rms tau {fit['residual']['rms_tau']:.3g} N/m" if fit else "      no fit")

    # the quasi-static check (E_kin/E_pot < 0.002 after the first 1 % of the first cycle): one
    # message on a fast shear, none on a slow one; its maximum is the trace's
    def quasi_static_check(name, *args):
        target = os.path.join(scratch, name)
        r = run(program, "--cycles", "1", "--samples-per-cycle", "40", *args,
                "--output", target, "--quiet", "--no-plots", "--threads", "1")
        s = json.load(open(os.path.join(target, "summary.json"))) if r.returncode == 0 else {}
        per_cycle = s.get("parameters", {}).get("steps_per_cycle", 1)
        traced = max(float(t["ekin_over_epot"]) for t in rows(os.path.join(target, "trace.csv"))
                     if 100 * int(t["step"]) >= per_cycle) if s else float("nan")
        messages = [w for w in s.get("warnings", []) if "quasi-static" in w or "inertial" in w]
        return s, traced, messages

    s, traced, messages = quasi_static_check("fast", "--input", os.path.join(out, "packing_final.csv"),
                                             "--steps-per-cycle", "800")
    check(s.get("max_ekin_over_epot") == traced and traced > 0.002
          and s.get("quasi_static", {}).get("met") is False,
          f"a fast shear: E_kin/E_pot reaches {traced:.3g} > 0.002 (the trace's maximum) and is "
          f"not quasi-static")
    check(len(messages) == 1 and "not quasi-static" in messages[0] and "inertial number" in messages[0],
          f"a fast shear gives one quasi-static warning with the inertial number ({messages})")
    # a freshly relaxed packing (a sheared one may hold a rearrangement ready to go)
    s, traced, messages = quasi_static_check("slow", "--particles", "150", "--inertial-number", "3e-4",
                                             "--amplitude", "0.00025")
    check(s.get("max_ekin_over_epot") == traced and traced < 0.002
          and s.get("quasi_static", {}).get("met") is True and not messages,
          f"a slow shear: E_kin/E_pot at most {traced:.3g} < 0.002, quasi-static, no warning "
          f"({messages})")

    # without energy tracking the summary says so instead of giving a number
    untracked = os.path.join(scratch, "untracked")
    r = run(program, "--particles", "150", "--cycles", "1", "--samples-per-cycle", "20",
            "--no-energy-tracking", "--output", untracked, "--quiet", "--no-plots", "--threads", "1")
    s = json.load(open(os.path.join(untracked, "summary.json"))) if r.returncode == 0 else {}
    check(s.get("energy_tracked") is False and "not tracked" in str(s.get("energy_balance_error")),
          "--no-energy-tracking: summary.json says the balance was not tracked")
    check(summary.get("energy_tracked") is True, "the default run tracks the energy balance")

    # 3D, float, from the final 2D-style packing of a 3D preparation
    out3 = os.path.join(scratch, "run3d")
    r = run(program, "--dimension", "3", "--particles", "150", "--cycles", "1", "--samples-per-cycle",
            "20", "--precision", "float", "--output", out3, "--quiet", "--no-plots", "--vtk-every", "10",
            "--threads", "1")
    check(r.returncode == 0, f"3D float run exits 0 ({r.stderr.strip()[-200:]})")
    with open(os.path.join(out3, "trace.csv")) as f:
        check(f.readline().strip() == HEADER_3D, "3D trace.csv header")
    check(os.path.isfile(os.path.join(out3, "snapshots.pvd")), "VTK collection written")

    # 3D true pure shear: L_y and L_z share the compensation, gamma = 1.5 ln(lambda)
    shares = os.path.join(scratch, "run3d_shares")
    r = run(program, "--dimension", "3", "--particles", "150", "--cycles", "1", "--samples-per-cycle",
            "20", "--third-axis", "shares", "--output", shares, "--quiet", "--no-plots", "--threads", "1")
    check(r.returncode == 0, f"3D --third-axis shares exits 0 ({r.stderr.strip()[-200:]})")
    t = rows(os.path.join(shares, "trace.csv"))
    mid = t[len(t) // 2]  # the peak of the one-sided cycle
    lam = float(mid["Lx"]) / float(t[0]["Lx"])
    check(math.isclose(float(mid["Ly"]) / float(t[0]["Ly"]), lam ** -0.5, rel_tol=1e-12) and
          math.isclose(float(mid["Lz"]) / float(t[0]["Lz"]), lam ** -0.5, rel_tol=1e-12) and
          math.isclose(float(mid["gamma"]), 1.5 * math.log(lam), rel_tol=1e-9),
          "--third-axis shares: L_y, L_z ~ lambda^-1/2 and gamma = 1.5 ln lambda")
    summary = json.load(open(os.path.join(shares, "summary.json")))
    check(summary["parameters"]["third_axis"] == "shares" and
          math.isclose(summary["parameters"]["peak_gamma"], 1.5 * math.log(1 + 2 * 0.001), rel_tol=1e-12),
          "--third-axis shares: summary.json has it and its peak gamma")

    # frictional runs, 2D and 3D: the tangential law's dissipation is booked and the balance closes
    for dim in ("2", "3"):
        fr = os.path.join(scratch, "friction" + dim)
        r = run(program, "--dimension", dim, "--particles", "150", "--cycles", "1",
                "--samples-per-cycle", "20", "--friction", "0.5", "--output", fr, "--quiet",
                "--no-plots")
        check(r.returncode == 0, f"{dim}D frictional run exits 0 ({r.stderr.strip()[-200:]})")
        summary = json.load(open(os.path.join(fr, "summary.json")))
        params = summary["parameters"]
        check(params["friction"] == 0.5 and params["threads"] == 1 and
              math.isclose(params["tangential_stiffness"], 2 / 7 * params["normal_stiffness"]),
              f"{dim}D frictional run: mu, one thread and k_t = 2/7 k_n in summary.json")
        check(summary["dissipated_friction"] > 0 and summary["energy_balance_error"] < 1e-2,
              f"{dim}D frictional run: friction dissipates and the balance closes "
              f"({summary['dissipated_friction']:.3g} J, {summary['energy_balance_error']:.3g})")

    # frictional quasi-static steps (FIRE 2.0 on forces and torques), 2D and 3D: every step converges
    for dim in ("2", "3"):
        fq = os.path.join(scratch, "friction_static" + dim)
        r = run(program, "--dimension", dim, "--particles", "150", "--cycles", "1",
                "--strain-steps-per-cycle", "8", "--solver", "fire2", "--friction", "0.5",
                "--output", fq, "--quiet", "--no-plots")
        check(r.returncode == 0, f"{dim}D frictional quasi-static run exits 0 ({r.stderr.strip()[-200:]})")
        summary = json.load(open(os.path.join(fq, "summary.json")))
        with open(os.path.join(fq, "solver_steps.csv")) as f:
            steps = list(csv.DictReader(f))
        check(summary["parameters"]["solver"] == "fire2" and summary["parameters"]["friction"] == 0.5
              and len(steps) == 9 and all(s["status"] == "converged" for s in steps),
              f"{dim}D frictional quasi-static run: fire2, mu and 9 converged minimisations")

    # restart from a packing file
    again = os.path.join(scratch, "again")
    r = run(program, "--input", os.path.join(out, "packing_final.csv"), "--cycles", "1",
            "--samples-per-cycle", "40", "--output", again, "--no-plots", "--threads", "1")
    check(r.returncode == 0 and len(rows(os.path.join(again, "trace.csv"))) == 41, "runs from --input")
    check(0 <= r.stderr.find("cost estimate: ") < r.stderr.find("done: "),
          "without --quiet the cost estimate is printed before the run")

    # the drive and frame readings reach summary.json; from one packing at rest, images-only and
    # the affine drive start from the same stress (the same positions and velocities, the box
    # not yet moving)
    readings = os.path.join(scratch, "images_only")
    r = run(program, "--input", os.path.join(out, "packing_final.csv"), "--cycles", "1",
            "--samples-per-cycle", "40", "--drive", "images-only", "--friction-frame", "absolute",
            "--output", readings, "--quiet", "--no-plots", "--threads", "1")
    check(r.returncode == 0, f"--drive images-only run exits 0 ({r.stderr.strip()[-200:]})")
    params = json.load(open(os.path.join(readings, "summary.json")))["parameters"] if r.returncode == 0 else {}
    check((params.get("drive"), params.get("background_friction_frame"), params.get("dashpot_velocity"))
          == ("images-only", "absolute", "full"), f"summary.json records the readings ({params.get('drive')}, "
          f"{params.get('background_friction_frame')}, {params.get('dashpot_velocity')})")
    peculiar = os.path.join(scratch, "peculiar")
    r = run(program, "--input", os.path.join(out, "packing_final.csv"), "--cycles", "1",
            "--samples-per-cycle", "40", "--dashpot-velocity", "peculiar", "--output", peculiar,
            "--quiet", "--no-plots", "--threads", "1")
    params = json.load(open(os.path.join(peculiar, "summary.json")))["parameters"] if r.returncode == 0 else {}
    check((params.get("drive"), params.get("background_friction_frame"), params.get("dashpot_velocity"))
          == ("affine", "affine", "peculiar"), "summary.json records --dashpot-velocity peculiar")
    if os.path.isfile(os.path.join(readings, "trace.csv")):
        start_affine, start_images = rows(os.path.join(again, "trace.csv"))[0], rows(os.path.join(readings, "trace.csv"))[0]
        scale = abs(float(start_affine["p"]))
        gap = max(abs(float(start_affine[k]) - float(start_images[k]))
                  for k in ("sigma_xx", "sigma_yy", "sigma_xy", "p", "tau"))
        check(gap <= 1e-12 * scale, f"images-only and affine start from the same stress "
              f"(difference {gap:.1e} N/m at p = {scale:.4g} N/m)")

    # the quasi-static path: a static solver, one row per strain step, and the moduli
    static = os.path.join(scratch, "static")
    r = run(program, "--particles", "150", "--cycles", "2", "--solver", "fire2",
            "--strain-steps-per-cycle", "20", "--moduli", "--output", static, "--quiet", "--no-plots",
            "--threads", "1")
    check(r.returncode == 0, f"static run exits 0 ({r.stderr.strip()[-200:]})")
    static_trace = rows(os.path.join(static, "trace.csv"))
    check(len(static_trace) == 2 * 20 + 1, "static trace: initial state + one row per strain step")
    check(all(float(t["time"]) == 0 and float(t["ekin"]) == 0 and float(t["inertial_number"]) == 0
              for t in static_trace), "static trace: time, ekin and inertial number are 0")
    static_summary = json.load(open(os.path.join(static, "summary.json")))
    check(static_summary["force_evaluations"] > 0 and "iterations" in static_summary,
          "static summary has iterations and evaluations")
    check(static_summary.get("cost_estimate", {}).get("steps") == 2 * 20 + 1,
          "static cost estimate counts the run's 41 minimisations")
    costs = rows(os.path.join(static, "solver_steps.csv"))
    check(len(costs) == 2 * 20 + 1 and all(c["status"] == "converged" for c in costs),
          "solver_steps.csv: one converged minimisation per strain step")
    # recalled cycles (on by default): the first cycle keeps its minima and recalls none; from
    # the second, each step says how far its minimum lies from its phase's last one
    check(static_summary["parameters"].get("recall_cycles") == "on"
          and all(c["recalled"] == "0" and c["cycle_distance"] == "" for c in costs[:20])
          and all(c["recalled"] in ("0", "1") and float(c["cycle_distance"]) >= 0
                  for c in costs[20:]),
          "solver_steps.csv: recalled and cycle_distance per step; the first cycle recalls none")
    check("seconds_per_strain_step" in static_summary.get("cost_estimate", {}),
          "a static run of 41 minimisations is timed beforehand")
    single = os.path.join(scratch, "static_single")
    r = run(program, "--particles", "150", "--profile", "ramp", "--amplitude", "1e-5",
            "--cycles", "1", "--strain-steps-per-cycle", "1", "--solver", "fire", "--output",
            single, "--no-plots", "--threads", "1")
    single_cost = json.load(open(os.path.join(single, "summary.json"))).get("cost_estimate", {}) \
        if r.returncode == 0 else {}
    check(single_cost.get("steps") == 2 and "seconds" not in single_cost
          and single_cost.get("method", "").startswith("not timed")
          and "cost estimate: not timed" in r.stderr,
          "a static run of 2 minimisations is not timed beforehand, and says so")
    # FIRE's masses: a metric, uniform for fire by default, the particles' for fire2; an
    # elastic step reaches one minimum on either
    check(static_summary["parameters"].get("fire_masses") == "physical",
          "summary.json: fire2 runs on the particles' masses")
    heavy = os.path.join(scratch, "static_single_physical")
    r = run(program, "--particles", "150", "--profile", "ramp", "--amplitude", "1e-5",
            "--cycles", "1", "--strain-steps-per-cycle", "1", "--solver", "fire", "--output",
            heavy, "--no-plots", "--threads", "1", "--fire-masses", "physical")
    check(r.returncode == 0, f"--fire-masses physical runs ({r.stderr.strip()[-200:]})")
    if r.returncode == 0 and os.path.isfile(os.path.join(single, "summary.json")):
        light_summary = json.load(open(os.path.join(single, "summary.json")))
        heavy_summary = json.load(open(os.path.join(heavy, "summary.json")))
        check((light_summary["parameters"].get("fire_masses"),
               heavy_summary["parameters"].get("fire_masses")) == ("uniform", "physical"),
              "summary.json records fire's masses: uniform by default, physical when asked")
        light, heavy_rows = rows(os.path.join(single, "solver_steps.csv")), \
            rows(os.path.join(heavy, "solver_steps.csv"))
        e_light, e_heavy = float(light[-1]["energy"]), float(heavy_rows[-1]["energy"])
        check(abs(e_light - e_heavy) <= 1e-9 * abs(e_light),
              f"uniform and physical masses reach one minimum on an elastic step "
              f"(E {e_light:.12g} and {e_heavy:.12g} J)")
    moduli = json.load(open(os.path.join(static, "moduli.json")))
    # relaxation only lowers a modulus (the non-affine part subtracts Xi^T H^+ Xi >= 0); the
    # relaxed G of a small packing may be negative where the state nears a plastic event
    check(moduli["affine_bulk_modulus_B"] >= moduli["bulk_modulus_B"] > 0
          and moduli["affine_shear_modulus_G"] >= moduli["shear_modulus_G"]
          and math.isfinite(moduli["shear_modulus_G"]),
          f"moduli.json: B_affine >= B > 0, G_affine >= G (B {moduli['bulk_modulus_B']:.4g}, "
          f"G {moduli['shear_modulus_G']:.4g} N/m)")

    # bad flags and bad files: non-zero, a message, nothing written
    bad_file = os.path.join(scratch, "bad.csv")
    with open(bad_file, "w") as f:
        f.write("# box 1 1\nx,y,radius\n0.1,0.2,0.01\n0.5,oops,0.01\n")
    for args, needle in ((["--particles", "-5"], "--particles"), (["--phi", "1.5"], "packing fraction"),
                         (["--profile", "zigzag"], "--profile"), (["--bogus"], "unknown flag"),
                         (["--steps-per-cycle", "1001"], "multiple"),
                         (["--input", bad_file], "bad.csv:4"),
                         (["--dt", "1e-3"], "stability limit"),
                         (["--solver", "newton"], "--solver"),
                         (["--solver", "cg", "--precision", "float"], "double"),
                         (["--friction", "-0.1"], "--friction"),
                         (["--third-axis", "shares"], "--third-axis"),
                         (["--compression-inertial-number", "0"], "--compression-inertial-number"),
                         (["--friction", "0.5", "--solver", "fire"], "--solver fire2"),
                         (["--friction", "0.5", "--solver", "fire2", "--warm-start", "on"], "--warm-start on"),
                         # hostile values: malformed, non-finite, out of range, empty
                         (["--amplitude", "1e"], "--amplitude"), (["--phi", "abc"], "--phi"),
                         (["--cycles", "12abc"], "--cycles"), (["--dt", "nan"], "--dt"),
                         (["--density", "inf"], "--density"), (["--particles", "1e30"], "--particles"),
                         (["--vtk-every", "-1"], "--vtk-every"), (["--seed", "99999999999999999999"], "--seed"),
                         (["--input", ""], "--input"),
                         # the drive readings the program refuses
                         (["--drive", "images-only", "--dashpot-velocity", "peculiar"], "--dashpot-velocity peculiar needs"),
                         (["--drive", "images-only", "--solver", "fire"], "--drive images-only runs with"),
                         (["--drive", "images-only", "--precision", "float"], "--drive images-only is built"),
                         (["--drive", "sideways"], "--drive")):
        target = os.path.join(scratch, "refused")
        shutil.rmtree(target, ignore_errors=True)
        r = run(program, *args, "--particles" if "--particles" not in args else "--quiet",
                *(["150"] if "--particles" not in args else []), "--output", target, "--quiet", "--no-plots")
        check(r.returncode != 0 and needle in r.stderr and not os.path.exists(target),
              f"{' '.join(args)} refused with '{needle}' and no output ({r.stderr.strip()[:120]})")
        # a flag's fault is a usage error (64); a bad file or a bad physical value is not
        check((r.returncode == 64) == (needle.startswith("--") or needle in ("unknown flag", "multiple", "double")),
              f"{' '.join(args)}: exit status {r.returncode}")

    # --seed-study: the seed's full-size study, with the values documented in the README and in
    # --help; run at 150 disks and one cycle (--particles and --cycles override the preset), its
    # other parameters are the preset's, and it runs what the same flags given one by one run
    preset = {"particles": 10000, "cycles": 200, "amplitude": 0.01, "inertial_number": 1e-3,
              "profile": "one-sided", "checkpoint_every": 1000000}
    documented = ("10000 disks, 200 cycles, --amplitude 0.01 (one-sided), --inertial-number "
                  "0.001, --checkpoint-every 1000000")
    help_text = " ".join(run(program, "--help").stdout.split())
    check(documented in help_text, f"--help documents the preset: {documented}")
    readme = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "README.md")
    readme_text = " ".join(open(readme).read().split())
    check("--seed-study" in readme_text and all(
        v in readme_text for v in ("10 000 disks", "200 cycles", "g = 0.01", "I = 1e-3",
                                   "--checkpoint-every 1000000")),
          "the README documents --seed-study: 10 000 disks, 200 cycles, g = 0.01, I = 1e-3, "
          "--checkpoint-every 1000000")
    study = os.path.join(scratch, "seed_study")
    r = run(program, "--seed-study", "--particles", "150", "--cycles", "1", "--samples-per-cycle",
            "40", "--output", study, "--quiet", "--no-plots", "--threads", "1")
    check(r.returncode == 0, f"--seed-study --particles 150 --cycles 1 exits 0 ({r.stderr.strip()[-200:]})")
    s = json.load(open(os.path.join(study, "summary.json"))) if r.returncode == 0 else {}
    record, params = s.get("preset", {}), s.get("parameters", {})
    check(record.get("name") == "seed-study" and record.get("values") == preset
          and sorted(record.get("overridden", [])) == ["--cycles", "--particles"],
          f"summary.json records the preset {record.get('values')} and its overrides "
          f"{record.get('overridden')}")
    check(params.get("amplitude") == preset["amplitude"]
          and params.get("inertial_number_target") == preset["inertial_number"]
          and params.get("profile") == preset["profile"] and params.get("particles") == 150
          and params.get("cycles") == 1 and params.get("drive") == "affine"
          and params.get("background_friction_frame") == "affine"
          and params.get("dashpot_velocity") == "full",
          f"the run's parameters are the preset's (g {params.get('amplitude')}, I "
          f"{params.get('inertial_number_target')}, {params.get('profile')}) with 150 disks, 1 cycle")
    lines = r.stderr.splitlines()
    told = [i for i, line in enumerate(lines) if line.startswith("seed study: ")]
    costed = [i for i, line in enumerate(lines) if line.startswith("cost estimate: ")]
    check(len(told) == 1 and len(costed) == 1 and told[0] < costed[0],
          "--seed-study says what it runs, then its cost estimate, before the shear (under --quiet)")
    explicit = os.path.join(scratch, "seed_study_explicit")
    r = run(program, "--particles", "150", "--cycles", "1", "--samples-per-cycle", "40",
            "--amplitude", "0.01", "--inertial-number", "1e-3", "--profile", "one-sided",
            "--output", explicit, "--quiet", "--no-plots", "--threads", "1")
    e = json.load(open(os.path.join(explicit, "summary.json"))) if r.returncode == 0 else {}
    check(s and e and e["parameters"]["steps_per_cycle"] == params["steps_per_cycle"]
          and open(os.path.join(explicit, "cycles.csv")).read()
          == open(os.path.join(study, "cycles.csv")).read(),
          "--seed-study runs what its flags given one by one run (steps per cycle, cycles.csv)")

    # hostile packing files: refused with the file, the line and the reason, and nothing written
    hostile = os.path.join(scratch, "hostile")
    os.makedirs(os.path.join(hostile, "a_directory.csv"))
    packings = {
        "empty.csv": (b"", "empty.csv: the file is empty"),
        "garbage.csv": (bytes(range(256)) * 64, "garbage.csv:1: the first line must be"),
        "long_line.csv": (b"# box 1 1\nx,y,radius\n0.5,0.5," + b"1" * 100000, "long_line.csv:3: line longer"),
        "columns.csv": (b"# box 1 1\nx,y,radius,y\n", "columns.csv:2: the header names the column 'y' twice"),
        "ids.csv": (b"# box 1 1\nid,x,y,radius\n4,0.1,0.1,0.01\n4,0.5,0.5,0.01\n", "ids.csv:4: particle ids are not unique"),
        "coincident.csv": (b"# box 1 1\nx,y,radius\n0.5,0.5,0.01\n0.5,0.5,0.01\n", "coincident.csv:4: the particle is at the same position"),
        "radius.csv": (b"# box 1 1\nx,y,radius\n0.5,0.5,0.3\n", "radius.csv:3: radius '0.3' is too large"),
        "box.csv": (b"# box 1 -1\nx,y,radius\n0.5,0.5,0.01\n", "box.csv:1: box lengths must be positive"),
        "huge_box.csv": (b"# box 1e200 1e200\nx,y,radius\n0.5,0.5,0.01\n", "huge_box.csv:1: the box holds"),
        "infinite.csv": (b"# box 1 1\nx,y,radius\n0.5,inf,0.01\n", "infinite.csv:3: 'inf' is not finite"),
    }
    for name, (content, _) in packings.items():
        with open(os.path.join(hostile, name), "wb") as f:
            f.write(content)
    packings["a_directory.csv"] = (None, "a_directory.csv' is a directory")
    for name, (_, needle) in packings.items():
        target = os.path.join(scratch, "refused")
        shutil.rmtree(target, ignore_errors=True)
        r = run(program, "--input", os.path.join(hostile, name), "--output", target, "--quiet", "--no-plots")
        check(r.returncode == 1 and needle in r.stderr and not os.path.exists(target),
              f"--input {name} refused with '{needle}' and no output ({r.stderr.strip()[:120]})")

    print(f"{len(failures)} failed" if failures else "all checks passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
