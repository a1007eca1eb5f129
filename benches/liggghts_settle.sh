#!/usr/bin/env bash
# Runs issue #2's settle case in spreadscope and in LIGGGHTS-PUBLIC 3.8 (Debian package
# `liggghts`) on the same initial state and laws (Hertz + tangential history + constant-
# torque rolling friction, cohesion off), and prints element-steps/s of both.
# Usage: benches/liggghts_settle.sh N STEPS [THREADS]   (from the repository root, after
# `cargo build --release`; `apt-get install liggghts` first).
set -euo pipefail
n=${1:-20000}; steps=${2:-2000}; threads=${3:-1}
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
thermo 100000
run $steps
IN
procs=$threads
if [ "$procs" -gt 1 ]; then
  (cd "$d" && mpirun --allow-run-as-root --oversubscribe -np "$procs" liggghts -in in.settle -log log.lammps > out.txt 2>&1)
else
  (cd "$d" && liggghts -in in.settle -log log.lammps > out.txt 2>&1)
fi
loop=$(grep "Loop time" "$d/out.txt" | tail -1)
python3 - "$d/spreadscope.json" "$loop" "$n" "$steps" <<'PY'
import json, sys
s = json.load(open(sys.argv[1])); loop = sys.argv[2].split()
t = float(loop[3]); n = int(sys.argv[3]); steps = int(sys.argv[4])
lig = n * steps / t
print(f"N={n} steps={steps} threads/procs={s['threads']}: spreadscope {s['element_steps_per_s']:.3e} element-steps/s, LIGGGHTS {lig:.3e} element-steps/s, ratio {s['element_steps_per_s']/lig:.2f}")
PY
[ -n "${KEEP:-}" ] && echo "kept $d" || rm -rf "$d"
