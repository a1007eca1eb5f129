#!/usr/bin/env python3
"""Where a run's powder lies along x when it is measured: mass by region of the domain.

    python3 docs/sweeps/bed_regions.py [--bin SPREADSCOPE] CASE_DIR... > regions.csv

Each CASE_DIR is a `run` output directory (a sweep's cases/<case>/seed_<k>/; one without a
`final.state`, a case that shares another's run, is left out and said on stderr): its
`final.state` is written out with `spreadscope export-vtk`, and every body (a PA12 sphere, or
a whole fibre by the mean of its elements) is put in a region of x by its centre of mass, as
ρ_d counts them (SPEC §7):

    behind      x < 0            behind the pile's start (the roller starts behind it; powder
                                 gets here only by moving backwards, against the travel)
    start       0 ≤ x < x0       the bed area's start margin
    bed         x0 ≤ x < x1      the bed area S
    end         x1 ≤ x           the end margin and the ground beyond the bed's end

(x0, x1 = the bed's ends ∓ `domain.bed_margin_mm`, from the case's scene.toml.) For each
region: the mass (µg) and the mass of bodies moving faster than 1 mm/s. Two checks are
printed with each row, and the script stops on either failing: ρ_d recomputed from these
bodies (the bed area, z in [0, gap]) against summary.json's `packing_density` (relative
difference ≤ 1e-9), and the regions' total plus `removed_mass_mg` and the jammed bodies'
`removed_jammed.mass_mg` against the generated mass (relative difference ≤ 1e-9: no powder
unaccounted for). Plane substrate only (z_ref = 0).

Beside them, from the run's `ux_field.csv` (u_x in the lab frame, binned in the roller's
frame over the pass): the sample-weighted mean u_x in the layer (z ≤ gap) just behind the
lowest line (x' in [-0.25, 0) mm) and just ahead of it (x' in [0, 0.25) mm), in mm/s. A
negative u_x behind the roller is powder moving backwards, against the travel.
"""
import argparse
import csv
import json
import math
import os
import re
import struct
import subprocess
import sys
import tempfile
import tomllib

TYPES = {"Float64": ("d", 8), "Int32": ("i", 4), "UInt8": ("B", 1), "Int64": ("q", 8)}
MOVING_M_S = 1e-3
REGIONS = ("behind", "start", "bed", "end")


def read_vtp(path):
    """The point arrays of a VTK XML PolyData file with raw appended data (export-vtk's)."""
    data = open(path, "rb").read()
    mark = data.index(b'<AppendedData encoding="raw">')
    base = data.index(b"_", mark) + 1
    head = data[:mark].decode("latin-1")
    out = {}
    pattern = r'<DataArray type="(\w+)" Name="(\w+)" NumberOfComponents="(\d+)" format="appended" offset="(\d+)"'
    for kind, name, comps, offset in re.findall(pattern, head):
        if name in out:
            continue  # the cell arrays after the points share names (connectivity, offsets)
        code, size = TYPES[kind]
        start = base + int(offset)
        nbytes = struct.unpack_from("<Q", data, start)[0]
        values = struct.unpack_from("<%d%s" % (nbytes // size, code), data, start + 8)
        comps = int(comps)
        out[name] = values if comps == 1 else [values[i : i + comps] for i in range(0, len(values), comps)]
    return out


def regions(case, exe):
    scene = tomllib.load(open(os.path.join(case, "scene.toml"), "rb"))
    summary = json.load(open(os.path.join(case, "summary.json")))
    if scene.get("substrate", {}).get("kind", "plane") != "plane":
        sys.exit(f"{case}: not a plane substrate (this script takes z_ref = 0)")
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run(
            [exe, "export-vtk", "--state", os.path.join(case, "final.state"), "--out", tmp],
            check=True,
            capture_output=True,
        )
        p = read_vtp(os.path.join(tmp, "vtk", "particles_00000.vtp"))
    mats = scene["materials"]
    density = (mats["pa12"]["density_kg_m3"], mats["cf"]["density_kg_m3"])
    spacing = scene["powder"]["fibre_spacing_um"] * 1e-6
    bodies = {}
    for pos, r, species, body, speed in zip(p["Points"], p["radius"], p["species"], p["body_id"], p["speed"]):
        b = bodies.setdefault(body, [0.0, 0.0, 0.0, 0, 0.0, 0.0, r, species])
        b[0] += pos[0]
        b[2] += pos[2]
        b[3] += 1
        b[4] = max(b[4], speed)
    length = scene["domain"]["length_mm"] * 1e-3
    margin = scene["domain"]["bed_margin_mm"] * 1e-3
    width = scene["domain"]["width_mm"] * 1e-3
    gap = scene["roller"]["gap_um"] * 1e-6
    x0, x1 = margin, length - margin
    mass = {k: 0.0 for k in REGIONS}
    moving = {k: 0.0 for k in REGIONS}
    layer = 0.0
    for sx, _, sz, n, vmax, _, r, species in bodies.values():
        x, z = sx / n, sz / n
        # A fibre is the union of its n spheres: each neighbour pair closer than 2r shares a lens.
        d = spacing if species == 1 else 2.0 * r
        lens = math.pi * (4.0 * r + d) * (2.0 * r - d) ** 2 / 12.0 if d < 2.0 * r else 0.0
        m = density[species] * (n * 4.0 / 3.0 * math.pi * r**3 - (n - 1) * lens)
        k = "behind" if x < 0.0 else "start" if x < x0 else "bed" if x < x1 else "end"
        mass[k] += m
        if vmax > MOVING_M_S:
            moving[k] += m
        if k == "bed" and 0.0 <= z <= gap:
            layer += m
    ref = 0.7 * density[0] + 0.3 * density[1]
    rho = layer / ((x1 - x0) * width * gap * ref)
    jammed = summary.get("removed_jammed", {}).get("mass_mg", 0.0)
    total = sum(mass.values()) * 1e6 + summary["removed_mass_mg"] + jammed
    checks = (
        abs(rho - summary["packing_density"]) / summary["packing_density"],
        abs(total - summary["generated"]["mass_mg"]) / summary["generated"]["mass_mg"],
    )
    if checks[0] > 1e-9 or checks[1] > 1e-9:
        sys.exit(f"{case}: ρ_d {rho} against the summary's {summary['packing_density']}, mass {total} mg against {summary['generated']['mass_mg']} generated")
    ux = {"behind": [0.0, 0], "ahead": [0.0, 0]}
    with open(os.path.join(case, "ux_field.csv")) as f:
        for row in csv.DictReader(f):
            xp, z, n = float(row["x_prime_mm"]), float(row["z_mm"]) * 1e-3, int(row["samples"])
            if z > gap or not -0.25 <= xp < 0.25:
                continue
            acc = ux["behind" if xp < 0.0 else "ahead"]
            acc[0] += float(row["ux_mm_s"]) * n
            acc[1] += n
    ux = {k: a[0] / a[1] if a[1] else float("nan") for k, a in ux.items()}
    return scene, summary, mass, moving, checks, ux


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("cases", nargs="+")
    ap.add_argument("--bin", default="target/release/spreadscope")
    args = ap.parse_args()
    w = csv.writer(sys.stdout, lineterminator="\n")
    w.writerow(
        ["case", "pattern", "omega_rad_s", "v_mm_s", "seed", "packing_density"]
        + ["mass_ug." + k for k in REGIONS]
        + ["moving_mass_ug." + k for k in REGIONS]
        + ["removed_mass_ug", "ux_mm_s.behind", "ux_mm_s.ahead", "check.packing_density", "check.mass"]
    )
    for case in args.cases:
        if not os.path.exists(os.path.join(case, "final.state")):
            # A case that shares another's run (forward and counter at |ω| = 0) has only its
            # summary.json: the shared run's row stands for it.
            print(f"{case}: no final.state (a shared run), left out", file=sys.stderr)
            continue
        scene, summary, mass, moving, checks, ux = regions(case.rstrip("/"), args.bin)
        w.writerow(
            [os.path.normpath(case), summary["pattern"], summary["omega_rad_s"], summary["v_mm_s"], summary["seed"], summary["packing_density"]]
            + ["%.4f" % (mass[k] * 1e9) for k in REGIONS]
            + ["%.4f" % (moving[k] * 1e9) for k in REGIONS]
            + ["%.4f" % (summary["removed_mass_mg"] * 1e3), "%.3f" % ux["behind"], "%.3f" % ux["ahead"]]
            + ["%.1e" % checks[0], "%.1e" % checks[1]]
        )


if __name__ == "__main__":
    main()
