#!/usr/bin/env python3
"""Convert a granum packing file (packing_initial.csv) to a LAMMPS data file.

    packing_to_lammps.py PACKING.csv DATA.lmp [--density RHO]

Input format (granum's io::write_packing, 2D): a first line "# box Lx Ly", a header line with
at least x,y,radius and optionally id and vx,vy, then one particle per line, positions in [0, L).

Output: a LAMMPS data file for "dimension 2" and "atom_style sphere": one atom type, the box
[0, Lx) x [0, Ly) x [-0.01, 0.01), an Atoms section "id type diameter density x y z" and, when the
packing has velocities, a Velocities section "id vx vy vz wx wy wz". The density column is the
2D density rho [kg/m^2] but LAMMPS reads it as a 3D density (mass = rho 4/3 pi r^3), so the input
script must reset the masses with "set group all density/disc RHO" (mass = rho pi r^2).

Standard library only; works with any python3.
"""
import sys


def fail(message):
    sys.stderr.write("packing_to_lammps.py: " + message + "\n")
    sys.exit(1)


def read_packing(path):
    try:
        with open(path) as f:
            lines = [line.strip() for line in f]
    except OSError as e:
        fail("cannot read %s: %s" % (path, e))
    if not lines or not lines[0].startswith("#"):
        fail("%s:1: expected '# box Lx Ly'" % path)
    box = lines[0].lstrip("#").split()
    if len(box) != 3 or box[0] != "box":
        fail("%s:1: expected '# box Lx Ly' (2D), got '%s'" % (path, lines[0]))
    try:
        lx, ly = float(box[1]), float(box[2])
    except ValueError:
        fail("%s:1: box lengths are not numbers: '%s'" % (path, lines[0]))
    if not (lx > 0 and ly > 0):
        fail("%s:1: box lengths must be positive" % path)
    if len(lines) < 2:
        fail("%s: no header line" % path)
    header = [h.strip() for h in lines[1].split(",")]
    col = {name: k for k, name in enumerate(header)}
    for need in ("x", "y", "radius"):
        if need not in col:
            fail("%s:2: header has no '%s' column (header: %s)" % (path, need, lines[1]))
    has_v = "vx" in col and "vy" in col
    particles = []
    for n, line in enumerate(lines[2:], start=3):
        if not line:
            continue
        fields = line.split(",")
        if len(fields) != len(header):
            fail("%s:%d: %d fields, the header has %d" % (path, n, len(fields), len(header)))
        try:
            x, y, r = float(fields[col["x"]]), float(fields[col["y"]]), float(fields[col["radius"]])
            vx, vy = (float(fields[col["vx"]]), float(fields[col["vy"]])) if has_v else (0.0, 0.0)
        except ValueError:
            fail("%s:%d: not a number in '%s'" % (path, n, line))
        if not r > 0:
            fail("%s:%d: radius %g is not positive" % (path, n, r))
        if not (0 <= x < lx and 0 <= y < ly):
            fail("%s:%d: particle (%g, %g) outside the box [0, %g) x [0, %g)" % (path, n, x, y, lx, ly))
        particles.append((x, y, r, vx, vy))
    if not particles:
        fail("%s: no particles" % path)
    return lx, ly, particles, has_v


def main(argv):
    args = list(argv[1:])
    density = 20.0
    if "--density" in args:
        k = args.index("--density")
        try:
            density = float(args[k + 1])
        except (IndexError, ValueError):
            fail("--density needs a number")
        del args[k:k + 2]
    if len(args) != 2:
        fail("usage: packing_to_lammps.py PACKING.csv DATA.lmp [--density RHO]")
    src, dst = args
    lx, ly, particles, has_v = read_packing(src)
    out = ["LAMMPS data file from granum packing %s (2D disks)" % src, "",
           "%d atoms" % len(particles), "1 atom types", "",
           "0 %.17g xlo xhi" % lx, "0 %.17g ylo yhi" % ly, "-0.01 0.01 zlo zhi", "",
           "Atoms # sphere", ""]
    for i, (x, y, r, _, _) in enumerate(particles, start=1):
        out.append("%d 1 %.17g %.17g %.17g %.17g 0" % (i, 2 * r, density, x, y))
    if has_v:
        out += ["", "Velocities", ""]
        for i, (_, _, _, vx, vy) in enumerate(particles, start=1):
            out.append("%d %.17g %.17g 0 0 0 0" % (i, vx, vy))
    try:
        with open(dst, "w") as f:
            f.write("\n".join(out) + "\n")
    except OSError as e:
        fail("cannot write %s: %s" % (dst, e))
    sys.stdout.write("%s: %d disks, box %.6g x %.6g m%s\n"
                     % (dst, len(particles), lx, ly, ", with velocities" if has_v else ""))


if __name__ == "__main__":
    main(sys.argv)
