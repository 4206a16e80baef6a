#!/usr/bin/env bash
# Side-by-side AQS step, granum against LAMMPS min_style fire on the same packing.
#   benchmarks/lammps/run_comparison.sh [build dir] [particles] [ftol N]
# Runs build/benchmarks/granum_aqs_step (which writes the relaxed packing), then LAMMPS on it,
# and prints the wall time of the AQS step of each and the ratios.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="${1:-$here/../../build}"
particles="${2:-10000}"
ftol="${3:-1e-10}"
work="$(mktemp -d)"
lmp_bin="$(command -v lmp || command -v lmp_serial)"
"$build/benchmarks/granum_aqs_step" --particles "$particles" --lammps "$work" | tee "$work/granum.txt"
(cd "$work" && "$lmp_bin" -in "$here/aqs_step.in" -var data "$work/packing.data" -var ftol "$ftol" \
   -log "$work/log.lammps" -screen none)
# the second minimisation is the AQS step
lammps_time=$(grep -E "^Loop time" "$work/log.lammps" | tail -1 | awk '{print $4}')
lammps_iter=$(grep -E "Iterations, force evaluations" "$work/log.lammps" | tail -1 | awk '{print $(NF-1)}')
lammps_eval=$(grep -E "Iterations, force evaluations" "$work/log.lammps" | tail -1 | awk '{print $NF}')
lammps_stop=$(grep -E "Stopping criterion" "$work/log.lammps" | tail -1 | sed 's/.*= //')
lammps_fnorm=$(grep -A3 "Energy initial" "$work/log.lammps" | tail -2 | head -1 | awk '{print $NF}')
echo
echo "LAMMPS fire (2.0) AQS step: ${lammps_time} s, ${lammps_iter} iterations, ${lammps_eval} force evaluations, stop: ${lammps_stop}"
grep -A2 "Force two-norm initial, final" "$work/log.lammps" | tail -3 || true
echo
echo "ratios LAMMPS time / granum time per AQS step:"
awk -v t="$lammps_time" '/^(fire2|fire|cg|trust-region|lbfgs|gradient-descent) / {printf "  %-18s %8.3f s  %-14s x%.1f\n", $1, $3, $2, t/$3}' "$work/granum.txt"
echo "(work files in $work)"
