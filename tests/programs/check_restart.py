#!/usr/bin/env python3
"""Exact restart of the cyclic_pure_shear program (standard library only).

A run stopped and resumed from its checkpoint must end bit-identical to the run that never
stopped: trace.csv, cycles.csv and packing_final.csv byte for byte. Checked for dynamics resumed
at the end of a shorter run (--cycles 1, then --cycles 2), mid-cycle after a strain reversal and
between samples, after SIGINT, for a static solver mid-protocol, and for frictional dynamics and
frictional quasi-static steps. A restart with a changed
flag is refused naming it; a truncated or corrupted checkpoint is refused with a message and
leaves the outputs alone. With 2000 disks (where the force loop runs on two threads), 1 and 2
threads give the same trace.csv.

usage: check_restart.py PROGRAM SCRATCH_DIR
"""
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from check_cyclic_pure_shear import check, failures, run  # noqa: E402

COMPARED = ("trace.csv", "cycles.csv", "packing_final.csv")


def read(path):
    with open(path, "rb") as f:
        return f.read()


def same_outputs(a, b, what):
    for name in COMPARED:
        pa, pb = os.path.join(a, name), os.path.join(b, name)
        equal = os.path.isfile(pa) and os.path.isfile(pb) and read(pa) == read(pb)
        check(equal, f"{what}: {name} byte for byte as the uninterrupted run")


def status(out):
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)["status"]


def main():
    program, scratch = sys.argv[1], sys.argv[2]
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    path = lambda name: os.path.join(scratch, name)
    quiet = ("--quiet", "--no-plots")
    # 200 disks, 2 cycles of 4000 steps, 20 samples per cycle (one every 200 steps); the
    # one-sided profile reverses the strain at mid-cycle (step 2000)
    base = ("--particles", "200", "--amplitude", "0.005", "--steps-per-cycle", "4000",
            "--samples-per-cycle", "20", "--seed", "7")

    whole = path("whole")
    r = run(program, *base, "--cycles", "2", "--output", whole, "--threads", "1", *quiet)
    check(r.returncode == 0, f"uninterrupted run exits 0 ({r.stderr.strip()[-200:]})")

    # 1. a one-cycle run checkpointed at its end, extended to two cycles (and on two threads)
    ext = path("extended")
    r = run(program, *base, "--cycles", "1", "--output", ext, "--checkpoint-every", "4000",
            "--threads", "1", *quiet)
    check(r.returncode == 0 and os.path.isfile(os.path.join(ext, "checkpoint.bin")),
          f"--cycles 1 --checkpoint-every 4000 writes checkpoint.bin ({r.stderr.strip()[-200:]})")
    r = run(program, *base, "--cycles", "2", "--output", ext, "--restart",
            os.path.join(ext, "checkpoint.bin"), "--threads", "2", *quiet)
    check(r.returncode == 0, f"--restart --cycles 2 exits 0 ({r.stderr.strip()[-200:]})")
    same_outputs(whole, ext, "extended from the end of cycle 1")
    with open(os.path.join(ext, "summary.json")) as f:
        resumed = json.load(f)
    piece = resumed.get("this_process", {})
    check(piece.get("first_step") == 4000 and piece.get("steps") == 4000
          and resumed.get("steps") == 8000
          and str(piece.get("shear_times", "")).startswith("the whole run")
          and resumed["shear_wall_time_seconds"] > piece.get("shear_wall_time_seconds", 1e300) > 0
          and resumed["shear_cpu_time_seconds"] >= piece.get("shear_cpu_time_seconds", 1e300),
          "the resumed run's summary: the whole run's shear seconds (the first process's from "
          f"the checkpoint) and this process's steps and seconds ({piece})")

    # 2. checkpointed at step 2900: after the reversal and between samples; the run went on to
    # step 4000, and the restart cuts its outputs back to step 2900
    mid = path("mid")
    r = run(program, *base, "--cycles", "1", "--output", mid, "--checkpoint-every", "2900",
            "--threads", "1", *quiet)
    check(r.returncode == 0, f"run checkpointed at step 2900 exits 0 ({r.stderr.strip()[-200:]})")
    saved = read(os.path.join(mid, "checkpoint.bin"))
    r = run(program, *base, "--cycles", "2", "--output", mid, "--checkpoint-every", "2900",
            "--restart", os.path.join(mid, "checkpoint.bin"), "--threads", "1", *quiet)
    check(r.returncode == 0, f"restart from step 2900 exits 0 ({r.stderr.strip()[-200:]})")
    same_outputs(whole, mid, "resumed mid-cycle after the reversal")
    check(read(os.path.join(mid, "checkpoint.bin")) != saved,
          "the resumed run writes its own checkpoints (step 5800)")

    # 3. refusals: a changed flag, a truncated and a corrupted checkpoint; the outputs stay
    ckpt = path("step2900.bin")
    with open(ckpt, "wb") as f:
        f.write(saved)
    trace_before = read(os.path.join(mid, "trace.csv"))
    for flags, named in ((["--particles", "201"], "--particles"),
                         (["--amplitude", "0.004"], "--amplitude"),
                         (["--seed", "8"], "--seed")):
        changed = list(base)
        if flags[0] in changed:
            changed[changed.index(flags[0]) + 1] = flags[1]
        else:
            changed += flags
        r = run(program, *changed, "--cycles", "2", "--output", mid, "--restart", ckpt, *quiet)
        check(r.returncode == 64 and named in r.stderr,
              f"restart with {' '.join(flags)} refused naming {named} (exit {r.returncode}: "
              f"{r.stderr.strip()[-160:]})")
    for what, data in (("truncated", saved[:len(saved) // 2]),
                       ("with a flipped byte", saved[:999] + bytes([saved[999] ^ 0x10]) +
                        saved[1000:])):
        bad = path("bad.bin")
        with open(bad, "wb") as f:
            f.write(data)
        r = run(program, *base, "--cycles", "2", "--output", mid, "--restart", bad, *quiet)
        check(r.returncode != 0 and "bad.bin" in r.stderr and "Traceback" not in r.stderr,
              f"a checkpoint {what} is refused with a message (exit {r.returncode}: "
              f"{r.stderr.strip()[-160:]})")
    cycles_csv = os.path.join(mid, "cycles.csv")
    os.rename(cycles_csv, cycles_csv + ".away")
    r = run(program, *base, "--cycles", "2", "--output", mid, "--restart", ckpt, *quiet)
    check(r.returncode != 0 and "cycles.csv" in r.stderr,
          f"a restart with an output missing is refused naming it ({r.stderr.strip()[-160:]})")
    os.rename(cycles_csv + ".away", cycles_csv)
    check(read(os.path.join(mid, "trace.csv")) == trace_before,
          "a refused restart leaves trace.csv as it was")

    # 4. SIGINT: a checkpoint at the next step, status "interrupted", then resumed
    sig = path("sigint")
    p = subprocess.Popen([program, *base, "--cycles", "2", "--output", sig, "--threads", "1",
                          *quiet], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    trace = os.path.join(sig, "trace.csv")
    deadline = time.time() + 60
    while p.poll() is None and time.time() < deadline:
        if os.path.isfile(trace) and read(trace).count(b"\n") >= 6:
            p.send_signal(signal.SIGINT)
            break
        time.sleep(0.002)
    _, err = p.communicate(timeout=120)
    if os.path.isfile(os.path.join(sig, "checkpoint.bin")):
        check(p.returncode == 0 and status(sig) == "interrupted" and "interrupted" in err,
              f"SIGINT stops the run cleanly with status interrupted ({err.strip()[-200:]})")
        r = run(program, *base, "--cycles", "2", "--output", sig, "--restart",
                os.path.join(sig, "checkpoint.bin"), "--threads", "2", *quiet)
        check(r.returncode == 0 and status(sig) == "completed",
              f"restart after SIGINT completes ({r.stderr.strip()[-200:]})")
        same_outputs(whole, sig, "resumed after SIGINT")
    else:
        print("skip  SIGINT: the run ended before the signal arrived")

    def resumed(args, checkpoint_every, name, what):
        """Two cycles at once, and one cycle checkpointed at checkpoint_every then resumed to two:
        the same outputs byte for byte."""
        whole_dir, part = path(name + "_whole"), path(name + "_part")
        r = run(program, *args, "--cycles", "2", "--output", whole_dir, *quiet)
        check(r.returncode == 0, f"{what}: the uninterrupted run exits 0 ({r.stderr.strip()[-200:]})")
        r = run(program, *args, "--cycles", "1", "--checkpoint-every", checkpoint_every,
                "--output", part, *quiet)
        check(r.returncode == 0, f"{what}: checkpointed at {checkpoint_every} ({r.stderr.strip()[-200:]})")
        r = run(program, *args, "--cycles", "2", "--output", part, "--restart",
                os.path.join(part, "checkpoint.bin"), *quiet)
        check(r.returncode == 0, f"{what}: the restart exits 0 ({r.stderr.strip()[-200:]})")
        same_outputs(whole_dir, part, f"{what} resumed at {checkpoint_every}")

    # 5. a static solver, checkpointed at strain step 13 of 20 (after the reversal at 10)
    statics = ("--particles", "150", "--amplitude", "0.005", "--solver", "fire",
               "--strain-steps-per-cycle", "20", "--seed", "3")
    resumed(statics, "13", "static", "--solver fire")

    # 6. friction (μ = 0.5): the dynamics checkpointed at step 2900 (after the reversal), and
    # FIRE 2.0's quasi-static steps at strain step 13 of 20
    resumed(base + ("--friction", "0.5"), "2900", "friction", "--friction 0.5")
    resumed(("--particles", "150", "--amplitude", "0.005", "--solver", "fire2", "--friction", "0.5",
             "--strain-steps-per-cycle", "20", "--seed", "3"), "13", "friction_static",
            "--friction 0.5 --solver fire2")

    # 7. 2000 disks (a jittered 50 x 40 lattice of overlapping disks of radius 5 to 6 mm, a file
    # rather than a prepared packing, to keep the test fast): the force loop on two threads
    # gives the same bits as on one
    rng = random.Random(11)
    packing = path("lattice.csv")
    with open(packing, "w") as f:
        f.write("# box 0.55 0.44\nid,x,y,radius\n")
        for k in range(2000):
            i, j = k % 50, k // 50
            f.write(f"{k},{(i + 0.5 + rng.uniform(-0.05, 0.05)) * 0.011!r},"
                    f"{(j + 0.5 + rng.uniform(-0.05, 0.05)) * 0.011!r},{rng.uniform(5e-3, 6e-3)!r}\n")
    traces = []
    for threads in ("1", "2"):
        out = path("big" + threads)
        r = run(program, "--input", packing, "--cycles", "1", "--steps-per-cycle", "200",
                "--samples-per-cycle", "10", "--amplitude", "0.005", "--output", out,
                "--threads", threads, *quiet)
        check(r.returncode == 0, f"{threads}-thread run exits 0 ({r.stderr.strip()[-200:]})")
        traces.append(read(os.path.join(out, "trace.csv")) if r.returncode == 0 else b"")
    check(traces[0] and traces[0] == traces[1] and traces[0].count(b"\n") == 12,
          "2000 disks: trace.csv identical on 1 and 2 threads")

    if failures:
        print(f"{len(failures)} checks failed")
        return 1
    print("all checks passed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
