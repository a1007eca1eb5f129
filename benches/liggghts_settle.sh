#!/usr/bin/env bash
# Runs issue #2's settle case in spreadscope and in LIGGGHTS-PUBLIC 3.8 (Debian package
# `liggghts`) on the same initial state and laws (Hertz + tangential history + constant-
# torque rolling friction, cohesion off), and prints element-steps/s of both: the whole run,
# its first half (the pour: spheres falling) and its second half (the bed forming and dense),
# each code timing its halves apart (spreadscope's `phases`, LIGGGHTS' two `run` loops).
# Usage: benches/liggghts_settle.sh [N [STEPS [THREADS]]]   (defaults 20000 60000 1: the pour
# and the dense bed; from the repository root, after
# `cargo build --release`; `apt-get install liggghts` first).
#
# It also compares the state both codes end in: particle–particle contacts per element
# (2 × contacts / N; LIGGGHTS' compute contact/atom, summed) and the centre-of-mass height,
# and exits 1 when either differs by more than BOUND (default 0.05, i.e. 5 %). The
# comparison means something once the bed is dense: `benches/liggghts_settle.sh 5000 60000`.
set -euo pipefail
n=${1:-20000}; steps=${2:-60000}; threads=${3:-1}
half=$((steps / 2)); rest=$((steps - half))
bin=target/release/spreadscope
d=$(mktemp -d)
$bin bench settle --n "$n" --steps "$steps" --threads "$threads" --json --export-lammps "$d/data.lmp" > "$d/spreadscope.json"
dt=$(python3 -c "import json; print(json.load(open('$d/spreadscope.json'))['dt_s'])")
cat > "$d/in.settle" <<IN
atom_style granular
atom_modify map array
boundary p p f
newton off
communicate single vel yes
units si
read_data $d/data.lmp
neighbor 3e-6 bin
neigh_modify delay 0
fix m1 all property/global youngsModulus peratomtype 2.3e7
fix m2 all property/global poissonsRatio peratomtype 0.4
fix m3 all property/global coefficientRestitution peratomtypepair 1 0.8
fix m4 all property/global coefficientFriction peratomtypepair 1 0.3
fix m5 all property/global coefficientRollingFriction peratomtypepair 1 0.01
pair_style gran model hertz tangential history rolling_friction cdt
pair_coeff * *
timestep $dt
fix gravi all gravity 9.81 vector 0.0 0.0 -1.0
fix zwall all wall/gran model hertz tangential history rolling_friction cdt primitive type 1 zplane 0.0
fix integr all nve/sphere
velocity all set 0 0 -0.2
compute cc all contact/atom
compute csum all reduce sum c_cc
compute com all com
thermo_style custom step atoms c_csum c_com[3]
thermo $steps
run $half
run $rest
IN
procs=$threads
if [ "$procs" -gt 1 ]; then
  (cd "$d" && mpirun --allow-run-as-root --oversubscribe -np "$procs" liggghts -in in.settle -log log.lammps > out.txt 2>&1)
else
  (cd "$d" && liggghts -in in.settle -log log.lammps > out.txt 2>&1)
fi
# One "Loop time of T on P procs for S steps" line per run: the pour half, then the dense half.
loops=$(grep "Loop time" "$d/out.txt" | awk '{printf "%s ", $4}')
# The thermo row of the last step: step, atoms, Σ contacts per atom, centre-of-mass z.
last=$(awk -v s="$steps" '$1 == s && NF == 4 {row = $0} END {print row}' "$d/out.txt")
status=0
python3 - "$d/spreadscope.json" "$loops" "$n" "$steps" "$last" "${BOUND:-0.05}" <<'PY' || status=$?
import json, sys
s = json.load(open(sys.argv[1])); loops = [float(t) for t in sys.argv[2].split()]
n = int(sys.argv[3]); steps = int(sys.argv[4])
if len(loops) != 2:
    sys.exit(f"expected two LIGGGHTS run loops, found {len(loops)}")
half = steps // 2
rows = [("whole", steps, s['element_steps_per_s'], sum(loops)),
        ("pour half", half, s['phases']['pour']['element_steps_per_s'], loops[0]),
        ("dense half", steps - half, s['phases']['dense']['element_steps_per_s'], loops[1])]
print(f"N={n} steps={steps} threads/procs={s['threads']}:")
for name, k, us, t in rows:
    lig = n * k / t
    print(f"  {name:10s}: spreadscope {us:.3e} element-steps/s, LIGGGHTS {lig:.3e} element-steps/s, ratio {us / lig:.2f}")
row, bound = sys.argv[5].split(), float(sys.argv[6])
if len(row) != 4:
    sys.exit(f"no thermo row for step {steps} in LIGGGHTS' output")
z_lig, c_lig = float(row[3]), float(row[2]) / n
z_us, c_us = s['centre_of_mass_z_m'], s['contacts_per_element']
bad = False
for name, us, them in [("contacts per element", c_us, c_lig), ("centre-of-mass z (m)", z_us, z_lig)]:
    rel = (us - them) / them if them else float('inf')
    bad |= not abs(rel) <= bound
    print(f"{name}: spreadscope {us:.4g}, LIGGGHTS {them:.4g}, difference {100 * rel:+.2f} % (bound {100 * bound:.0f} %)")
sys.exit(1 if bad else 0)
PY
[ -n "${KEEP:-}" ] && echo "kept $d" || rm -rf "$d"
exit $status
