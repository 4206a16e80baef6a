# Shared by the side-by-side scripts on a given packing (on_packing.sh, friction.sh): sourced after
# they have read their flags into $build, $packing and $work, and defined die().
#
# prepare_packing_run TAG: finds LAMMPS ($lmp_bin), checks granum's programs in $build, makes the
# work directory (/tmp/granum_TAG.XXXXXX unless --work), copies cyclic_pure_shear into it (a
# rebuild during the measurement does not change what is measured), converts the packing to
# $work/packing.data and starts an empty $results.
prepare_packing_run() {
  lmp_bin="${LAMMPS:-$(command -v lmp || command -v lmp_serial || true)}"
  [[ -x "$lmp_bin" ]] || die "LAMMPS not found (Debian: apt-get install lammps), or set LAMMPS=/path/to/lmp"
  local tool
  for tool in cyclic_pure_shear convert_packing; do
    [[ -x "$build/examples/$tool" ]] || die "$build/examples/$tool is not built"
  done
  [[ -z "$work" ]] && work="$(mktemp -d "/tmp/granum_$1.XXXXXX")"
  mkdir -p "$work/bin"
  cp "$build/examples/cyclic_pure_shear" "$work/bin/"
  "$build/examples/convert_packing" "$packing" "$work/packing.data" >/dev/null
  results="$work/results.tsv"
  : >"$results"
}

# timed OUT_FILE COMMAND...: runs the command and writes the whole process's wall seconds to OUT_FILE.
timed() {
  local out=$1 start end
  shift
  start=$(date +%s.%N)
  "$@"
  end=$(date +%s.%N)
  awk -v a="$start" -v b="$end" 'BEGIN {printf "%.3f\n", b - a}' >"$out"
}
