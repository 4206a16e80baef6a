#!/usr/bin/env bash
# The seed scene with Coulomb friction on a given packing, granum against LAMMPS, interleaved:
#
#   benchmarks/lammps_dynamics/friction.sh PACKING.csv [--mu MU] [--steps S] [--repeats R]
#                                          [--contacts peculiar|full] [--build-dir DIR] [--work DIR]
#
# LAMMPS runs shear.in with law=friction (pair granular, hooke + tangential linear_history with
# k_t = 2/7 k_n, gamma_t = gamma_n, fix nve/sphere disc) and granum runs cyclic_pure_shear
# --friction MU (the same law, one thread), each S steps of one pure-shear cycle at Δt = 1.3e-5 s on
# the same packing. LAMMPS's fix deform remap x moves the positions but not the velocities, so its
# contacts see the peculiar relative velocity only: granum runs with --dashpot-velocity peculiar to
# match (--contacts full: granum's default, the affine field included). Prints, per code, the contact stress (sigma_xx, sigma_yy, compression positive)
# at the start and after S/2 steps (the cycle's peak strain), the loop time and the whole process's
# wall time, then the medians of the times and granum's speed ratio.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
die() { echo "friction.sh: $*" >&2; exit 1; }
[[ $# -ge 1 ]] || die "usage: friction.sh PACKING.csv [--mu MU] [--steps S] [--repeats R] [--build-dir DIR] [--work DIR]"
packing="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
shift
[[ -s "$packing" ]] || die "no packing file $packing"
mu=0.5 steps=10000 repeats=3 build="$root/build" work="" contacts=peculiar
while [[ $# -gt 0 ]]; do
  case "$1" in
    --mu) mu="${2:?}"; shift 2 ;;
    --steps) steps="${2:?}"; shift 2 ;;
    --repeats) repeats="${2:?}"; shift 2 ;;
    --contacts) contacts="${2:?}"; shift 2 ;;
    --build-dir) build="${2:?}"; shift 2 ;;
    --work) work="${2:?}"; shift 2 ;;
    *) die "unknown argument '$1'" ;;
  esac
done
[[ "$steps" =~ ^[0-9]+$ && $((steps % 4)) -eq 0 && "$steps" -ge 4 ]] || die "--steps must be a multiple of 4"
source "$here/common.sh"
prepare_packing_run friction
for rep in $(seq 1 "$repeats"); do
  log="$work/lammps_$rep.log"
  timed "$log.wall" "$lmp_bin" -in "$here/shear.in" -var data "$work/packing.data" -var steps "$steps" \
    -var law friction -var mu "$mu" -log "$log" -screen none -nocite
  wall=$(cat "$log.wall")
  # thermo rows every S/4 steps: step lx ly area pe ke pxx pyy
  python3 - "$log" "$steps" "$wall" "$rep" >>"$results" <<'PY'
import sys
log, steps, wall, rep = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
rows, loop, reading = {}, None, False
for line in open(log):
    f = line.split()
    if f[:2] == ["Step", "Lx"]:
        reading = True
        continue
    if reading and f and f[0].isdigit() and len(f) == 8:
        rows[int(f[0])] = (float(f[6]), float(f[7]))
        continue
    reading = False
    if line.startswith("Loop time of"):
        loop = f[3]
s0, s1 = rows[0], rows[steps // 2]
print(f"lammps\t{rep}\t{loop}\t{wall}\t{s0[0]}\t{s0[1]}\t{s1[0]}\t{s1[1]}")
PY
  out="$work/granum_$rep"
  timed "$out.wall" "$work/bin/cyclic_pure_shear" --input "$packing" --cycles 1 --steps-per-cycle "$steps" \
    --samples-per-cycle 4 --dt 1.3e-5 --friction "$mu" --dashpot-velocity "$contacts" --no-plots \
    --quiet --output "$out"
  wall=$(cat "$out.wall")
  python3 - "$out" "$steps" "$wall" "$rep" >>"$results" <<'PY'
import csv, json, sys
out, steps, wall, rep = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4]
rows = {int(r["step"]): r for r in csv.DictReader(open(out + "/trace.csv"))}
loop = json.load(open(out + "/summary.json"))["shear_wall_time_seconds"]
s0, s1 = rows[0], rows[steps // 2]
print(f"granum\t{rep}\t{loop}\t{wall}\t{s0['sigma_xx']}\t{s0['sigma_yy']}\t{s1['sigma_xx']}\t{s1['sigma_yy']}")
PY
  tail -2 "$results"
done
python3 - "$results" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    code, _, loop, wall, *stress = line.split("\t")
    rows.setdefault(code, []).append((float(loop), float(wall), [float(s) for s in stress]))
print("code    loop s  process s   sigma_xx, sigma_yy at the start [N/m]   at S/2 [N/m]")
for code, runs in rows.items():
    loop = statistics.median(r[0] for r in runs)
    wall = statistics.median(r[1] for r in runs)
    s = runs[0][2]
    print(f"{code:7s} {loop:7.3f} {wall:9.3f}   {s[0]:.10g}, {s[1]:.10g}   {s[2]:.6g}, {s[3]:.6g}")
if "lammps" in rows and "granum" in rows:
    l = [statistics.median(r[i] for r in rows["lammps"]) for i in (0, 1)]
    g = [statistics.median(r[i] for r in rows["granum"]) for i in (0, 1)]
    print(f"granum is {l[0] / g[0]:.2f}x LAMMPS (loop), {l[1] / g[1]:.2f}x (process)")
PY
echo "work directory: $work"
