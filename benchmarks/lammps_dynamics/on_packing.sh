#!/usr/bin/env bash
# The seed scene's dynamics on a given packing, granum against LAMMPS, interleaved:
#
#   benchmarks/lammps_dynamics/on_packing.sh PACKING.csv [--steps S] [--repeats R]
#                                            [--build-dir DIR] [--work DIR] [--granum BIN]...
#                                            [--skin F]
#
# For each repeat: LAMMPS `pair granular` and `gran/hooke` (serial) run S steps of one pure-shear
# cycle (shear.in) on the packing, converted once with convert_packing; then granum's
# cyclic_pure_shear runs the same cycle on the same packing with --threads 1 and 2 (and every extra
# --granum binary with --threads 1, e.g. an older build). It prints each run's loop time (LAMMPS's
# "Loop time", granum's shear_wall_time_seconds) and the whole process's wall time, then the medians
# and their ratios. --skin F gives both codes the Verlet skin F × r_max (default: cyclic_pure_shear's
# default, 0.05). Unlike run.sh it prepares nothing: give it a relaxed packing (a 10 000-disk
# packing_initial.csv of cyclic_pure_shear, for instance).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
die() { echo "on_packing.sh: $*" >&2; exit 1; }
[[ $# -ge 1 ]] || die "usage: on_packing.sh PACKING.csv [--steps S] [--repeats R] [--build-dir DIR] [--work DIR] [--granum BIN]... [--skin F]"
packing="$(cd "$(dirname "$1")" && pwd)/$(basename "$1")"
shift
[[ -s "$packing" ]] || die "no packing file $packing"
steps=10000 repeats=3 build="$root/build" work="" extra=() skin=0.05
while [[ $# -gt 0 ]]; do
  case "$1" in
    --steps) steps="${2:?}"; shift 2 ;;
    --repeats) repeats="${2:?}"; shift 2 ;;
    --build-dir) build="${2:?}"; shift 2 ;;
    --work) work="${2:?}"; shift 2 ;;
    --granum) extra+=("$(realpath "${2:?}")"); shift 2 ;;
    --skin) skin="${2:?}"; shift 2 ;;
    *) die "unknown argument '$1'" ;;
  esac
done
[[ "$steps" =~ ^[0-9]+$ && $((steps % 2)) -eq 0 && "$steps" -ge 2 ]] || die "--steps must be an even integer >= 2"
source "$here/common.sh"
prepare_packing_run on_packing
granum_run() {  # label binary threads repeat
  local out="$work/$1_$4"
  timed "$out.wall" "$2" --input "$packing" --cycles 1 --steps-per-cycle "$steps" --samples-per-cycle 2 \
    --dt 1.3e-5 --threads "$3" --skin "$skin" --no-plots --quiet --output "$out"
  local loop
  loop="$(python3 -c "import json,sys; print(json.load(open(sys.argv[1]))['shear_wall_time_seconds'])" "$out/summary.json")"
  printf '%s\t%s\t%s\t%s\n' "$1" "$4" "$loop" "$(cat "$out.wall")" | tee -a "$results"
}
for rep in $(seq 1 "$repeats"); do
  for law in granular hooke; do
    log="$work/lammps_${law}_$rep.log"
    timed "$log.wall" "$lmp_bin" -in "$here/shear.in" -var data "$work/packing.data" -var steps "$steps" \
      -var law "$law" -var skin_fraction "$skin" -log "$log" -screen none -nocite
    printf '%s\t%s\t%s\t%s\n' "lammps-$law" "$rep" "$(awk '/^Loop time of/ {print $4}' "$log" | tail -1)" \
      "$(cat "$log.wall")" | tee -a "$results"
  done
  granum_run granum-t1 "$work/bin/cyclic_pure_shear" 1 "$rep"
  granum_run granum-t2 "$work/bin/cyclic_pure_shear" 2 "$rep"
  for k in "${!extra[@]}"; do granum_run "extra$k-t1" "${extra[$k]}" 1 "$rep"; done
done
python3 - "$results" <<'PY'
import statistics, sys
rows = {}
for line in open(sys.argv[1]):
    code, _, loop, wall = line.split("\t")
    rows.setdefault(code, []).append((float(loop), float(wall)))
med = {c: (statistics.median(l for l, _ in v), statistics.median(w for _, w in v)) for c, v in rows.items()}
print("median loop / whole-process seconds, and LAMMPS granular's over each:")
ref = med.get("lammps-granular")
for code, (loop, wall) in med.items():
    ratio = f"  {ref[0] / loop:.2f}x loop, {ref[1] / wall:.2f}x process" if ref else ""
    print(f"  {code:16s} {loop:8.3f} {wall:8.3f}{ratio}")
PY
echo "work directory: $work"
