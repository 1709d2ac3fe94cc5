#!/usr/bin/env bash
# Side-by-side CPU benchmark: granular vs LAMMPS (Debian's `lammps`) on the same settle system,
# alternating the two codes so that machine noise hits both, REPS times each at 1 and 2
# threads/ranks. Prints every run's JSON line, then medians and ratios.
#
#   benches/compare.sh [--preset settle-10k] [--reps 3]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
preset=settle-10k
reps=3
while [ $# -gt 0 ]; do
  case "$1" in
    --preset) preset="$2"; shift 2 ;;
    --reps) reps="$2"; shift 2 ;;
    *) echo "compare.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
command -v lmp >/dev/null || { echo "compare.sh: LAMMPS missing: apt-get install -y lammps openmpi-bin" >&2; exit 1; }
(cd "$root" && cargo build --release -q -p granular-cli)
bin="$root/target/release/granular"
out=$(mktemp)
for rep in $(seq "$reps"); do
  for t in 1 2; do
    "$bin" bench --preset "$preset" --threads "$t" --energy false --json | tee -a "$out"
    "$bin" bench --preset "$preset" --threads "$t" --energy true --json | tee -a "$out"
    "$here/lammps/run.sh" --preset "$preset" --ranks "$t" --jitter 5e-5 2>/dev/null | tee -a "$out"
  done
done
python3 - "$out" <<'PY'
import json, statistics, sys
runs = [json.loads(l) for l in open(sys.argv[1]) if l.startswith("{")]
def med(code, t, energy=None):
    key = "threads" if code == "granular" else "ranks"
    v = [r["particle_steps_per_s"] for r in runs if r["code"] == code and r[key] == t
         and (energy is None or r.get("energy_tracking") == energy)]
    return statistics.median(v), len(v)
for t in (1, 2):
    l, nl = med("lammps", t)
    for energy in (False, True):
        g, ng = med("granular", t, energy)
        print(f"{t} thread(s)/rank(s), energy ledger {'on ' if energy else 'off'}: granular {g:.3e} "
              f"(median of {ng}), lammps {l:.3e} (median of {nl}), ratio {g/l:.2f}")
PY
