#!/usr/bin/env bash
# One AQS step (isochoric, λ = 1 + 1e-5) from a packing relaxed by LAMMPS: LAMMPS's FIRE 2.0
# minimisation alone against granum's whole process (cyclic_pure_shear, each solver), interleaved.
#
#   benchmarks/lammps/on_lammps_packing.sh PACKING.csv [--repeats 3] [--ftol 1e-10]
#       [--tolerance 1e-10] [--solvers "fire trust-region fire-newton"] [--work DIR]
#       [--program build/examples/cyclic_pure_shear]
#
# 1. convert_packing PACKING.csv → start.data; LAMMPS relaxes it (aqs_step.in's first minimize,
#    |F|₂ ≤ ftol) and writes relaxed.data (write_data), which convert_packing turns into
#    relaxed.csv: the packing both codes start from.
# 2. R rounds of: LAMMPS aqs_step.in on relaxed.data (its first minimize has nothing left to do;
#    the second, after change_box x scale 1.00001 / y volume remap, is the step: its Loop time);
#    then for each solver `cyclic_pure_shear --input relaxed.csv --profile ramp --amplitude 1e-5
#    --cycles 1 --strain-steps-per-cycle 1 --tolerance T --threads 1 --no-plots --quiet`, the whole
#    process timed by the shell.
# Prints every run, the medians, their ratios, and both codes' final residuals: LAMMPS stops on
# the global two-norm |F|₂ ≤ ftol [N], granum on max_i |F_i| ≤ T · mean contact force.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
packing="" repeats=3 ftol=1e-10 tolerance=1e-10 solvers="fire trust-region fire-newton"
work="" program="$here/../../build/examples/cyclic_pure_shear"
while [ $# -gt 0 ]; do
  case "$1" in
    --repeats) repeats="$2"; shift 2 ;;
    --ftol) ftol="$2"; shift 2 ;;
    --tolerance) tolerance="$2"; shift 2 ;;
    --solvers) solvers="$2"; shift 2 ;;
    --work) work="$2"; shift 2 ;;
    --program) program="$2"; shift 2 ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    -*) echo "on_lammps_packing.sh: unknown option $1" >&2; exit 2 ;;
    *) packing="$1"; shift ;;
  esac
done
[ -n "$packing" ] && [ -f "$packing" ] || { echo "on_lammps_packing.sh: give a packing CSV" >&2; exit 2; }
lmp_bin="$(command -v lmp || command -v lmp_serial || true)"
[ -n "$lmp_bin" ] || { echo "on_lammps_packing.sh: no LAMMPS (lmp) on PATH" >&2; exit 2; }
convert="$(dirname "$program")/convert_packing"
for tool in "$program" "$convert"; do
  [ -x "$tool" ] || { echo "on_lammps_packing.sh: $tool is not built" >&2; exit 2; }
done
work="${work:-$(mktemp -d /tmp/granum_aqs_lammps.XXXXXX)}"
mkdir -p "$work"
cp "$program" "$work/cyclic_pure_shear"  # a rebuild meanwhile does not change what is measured

"$convert" "$packing" "$work/start.data" > /dev/null
sed 's|^change_box|write_data      relaxed.data\nchange_box|' "$here/aqs_step.in" > "$work/relax.in"
(cd "$work" && "$lmp_bin" -in relax.in -var data start.data -var ftol "$ftol" -log relax.log \
   -screen none)
"$convert" "$work/relaxed.data" "$work/relaxed.csv" > /dev/null

median() { sort -g | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}'; }
for r in $(seq 1 "$repeats"); do
  (cd "$work" && "$lmp_bin" -in "$here/aqs_step.in" -var data relaxed.data -var ftol "$ftol" \
     -log "lammps_$r.log" -screen none)
  t=$(grep -E "^Loop time" "$work/lammps_$r.log" | tail -1 | awk '{print $4}')
  echo "round $r: LAMMPS FIRE 2.0 minimisation $t s"
  echo "$t" >> "$work/lammps.times"
  for s in $solvers; do
    out="$work/granum_${s}_$r"
    start=$(date +%s.%N)
    "$work/cyclic_pure_shear" --input "$work/relaxed.csv" --profile ramp --amplitude 1e-5 \
      --cycles 1 --strain-steps-per-cycle 1 --tolerance "$tolerance" --threads 1 --no-plots \
      --quiet --solver "$s" --output "$out" > /dev/null
    t=$(awk -v a="$(date +%s.%N)" -v b="$start" 'BEGIN {print a - b}')
    printf "round %d: granum %-14s whole process %.3f s (%s)\n" "$r" "$s" "$t" \
      "$(tail -1 "$out/solver_steps.csv" | awk -F, '{print $3 ", " $4 " iterations, " $6 " HVPs, residual " $7}')"
    echo "$t" >> "$work/granum_$s.times"
  done
done
lammps=$(median < "$work/lammps.times")
echo
echo "medians of $repeats: LAMMPS FIRE 2.0 minimisation $lammps s"
for s in $solvers; do
  g=$(median < "$work/granum_$s.times")
  printf "  granum %-14s %.3f s whole process: LAMMPS / granum = %.1f\n" "$s" "$g" \
    "$(awk -v a="$lammps" -v b="$g" 'BEGIN {print a / b}')"
done
echo "LAMMPS's final residuals (two-norm, max component [N]):"
grep -A0 "Force two-norm initial, final" "$work/lammps_1.log" | tail -1
grep -A0 "Force max component initial, final" "$work/lammps_1.log" | tail -1
echo "granum's: max_i |F_i| / mean contact force in solver_steps.csv (residual column), tolerance $tolerance"
echo "(work files in $work)"
