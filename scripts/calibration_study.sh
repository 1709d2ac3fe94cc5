#!/usr/bin/env bash
# The measurements behind docs/calibration.md's "Why the thesis's simulated corn misses": one lab
# test of materials/corn.toml at a time, each with one key changed, two runs side by side (one
# thread each). Writes OUT/NAME.json per run and OUT/summary.txt; about 15 minutes on 2 cores.
#   scripts/calibration_study.sh [OUT]        (default: calibration/study)
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-calibration/study}
mkdir -p "$out"
cargo build --release -q -p granular --example lab_study
probe=target/release/examples/lab_study
# The particle density and packed porosity the density iteration gives (calibration.json).
base="--set material.density=925.27 --porosity 0.159"
one_stress='--stress 2000'
{
  for seed in 1 2 3 4; do
    echo "density_seed$seed density --set simulation.seed=$seed"
    echo "oedometer_seed$seed oedometer --set simulation.seed=$seed"
    echo "shear2k_seed$seed shear $one_stress --set simulation.seed=$seed"
  done
  for fill in 0.0 0.05; do
    for seed in 1 2; do
      echo "density_fill${fill}_seed$seed density --set simulation.fill_friction=$fill --set simulation.seed=$seed"
      echo "oedometer_fill${fill}_seed$seed oedometer --set simulation.fill_friction=$fill --set simulation.seed=$seed"
      echo "shear2k_fill${fill}_seed$seed shear $one_stress --set simulation.fill_friction=$fill --set simulation.seed=$seed"
    done
  done
  for kn in 840e3 1680e3 3360e3; do
    echo "oedometer_kn$kn oedometer --set material.kn=$kn --set material.ks=$kn --set steel.kn=$kn --set steel.ks=$kn"
  done
  echo "oedometer_smooth_walls oedometer --set steel.friction=0.0"
  echo "oedometer_frictionless oedometer --set material.friction=0.0 --set steel.friction=0.0"
} | RAYON_NUM_THREADS=1 xargs -P 2 -L 1 sh -c \
    'name=$0; test=$1; shift; '"$probe"' materials/corn.toml $test '"$base"' "$@" > '"$out"'/$name.json.tmp && mv '"$out"'/$name.json.tmp '"$out"'/$name.json && echo "$name done"'
python3 scripts/calibration_study_summary.py "$out" | tee "$out/summary.txt"
