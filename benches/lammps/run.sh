#!/usr/bin/env bash
# LAMMPS reference run of the granular "settle" benchmark.
#
#   benches/lammps/run.sh [--preset settle-10k|settle-100k|settle-1m]
#                         [--ranks 1|2|...] [--newton off|on] [--seed S]
#                         [--jitter J] [--settle STEPS] [--keep-log DIR]
#
# Settles the pile for 20000 steps (untimed; --settle overrides), then times 2000 steps and
# prints ONE JSON line on stdout:
#   {"code":"lammps","preset":...,"particles":N,"steps":2000,"ranks":R,
#    "loop_time_s":T,"particle_steps_per_s":N*2000/T, ...extra info...}
# Everything else (LAMMPS screen output) goes to the log file; its path
# is printed on stderr.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
preset="settle-10k"
ranks=1
newton="off"
seed=1
jitter=0
settle=20000
steps=2000
keep=""

die() { echo "run.sh: $*" >&2; exit 1; }

while [ $# -gt 0 ]; do
  case "$1" in
    --preset) preset="${2:?}"; shift 2 ;;
    --preset=*) preset="${1#*=}"; shift ;;
    --ranks) ranks="${2:?}"; shift 2 ;;
    --ranks=*) ranks="${1#*=}"; shift ;;
    --newton) newton="${2:?}"; shift 2 ;;
    --newton=*) newton="${1#*=}"; shift ;;
    --seed) seed="${2:?}"; shift 2 ;;
    --seed=*) seed="${1#*=}"; shift ;;
    --jitter) jitter="${2:?}"; shift 2 ;;
    --jitter=*) jitter="${1#*=}"; shift ;;
    --settle) settle="${2:?}"; shift 2 ;;
    --settle=*) settle="${1#*=}"; shift ;;
    --keep-log) keep="${2:?}"; shift 2 ;;
    --keep-log=*) keep="${1#*=}"; shift ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *) die "unknown argument '$1' (see --help)" ;;
  esac
done

case "$preset" in
  settle-10k)  n=10000 ;;
  settle-100k) n=100000 ;;
  settle-1m)   n=1000000 ;;
  *) die "unknown preset '$preset' (settle-10k|settle-100k|settle-1m)" ;;
esac
[[ "$ranks" =~ ^[1-9][0-9]*$ ]] || die "--ranks must be a positive integer"
[[ "$settle" =~ ^[0-9]+$ ]] || die "--settle must be a step count"
[[ "$jitter" =~ ^[0-9.eE+-]+$ ]] || die "--jitter must be a number (metres)"
[[ "$newton" == on || "$newton" == off ]] || die "--newton must be on or off"
# W = 0.25 m * sqrt(N/10000), computed here with awk so that it is explicit
w=$(awk -v n="$n" 'BEGIN{printf "%.15g", 0.25*sqrt(n/10000)}')

# Debian ships the binary as "lmp" (package lammps, 29 Sep 2021 stable);
# accept the other common names too.
lmp=""
for c in lmp lmp_stable lmp_serial lmp_mpi; do
  if command -v "$c" >/dev/null 2>&1; then lmp="$c"; break; fi
done
[ -n "$lmp" ] || die "LAMMPS not found (no lmp/lmp_stable/lmp_serial/lmp_mpi on PATH). Install it with: apt-get install -y lammps"
help=$("$lmp" -h 2>/dev/null || true)
grep -q "gran/hooke/history" <<<"$help" \
  || die "$lmp lacks the GRANULAR package (pair gran/hooke/history); install Debian's: apt-get install -y lammps"
version=$(sed -n 's/.*Simulator - \(.*\)$/\1/p' <<<"$help" | head -n 1)

launch=("$lmp")
if [ "$ranks" -gt 1 ]; then
  command -v mpirun >/dev/null 2>&1 || die "mpirun not found (apt-get install -y lammps openmpi-bin)"
  mpiflags=(-np "$ranks")
  if mpirun --version 2>&1 | grep -qi "open mpi"; then
    # OpenMPI refuses root without --allow-run-as-root; --oversubscribe
    # permits more ranks than detected slots; no core binding so a busy
    # machine can migrate ranks.
    mpiflags+=(--oversubscribe --bind-to none)
    [ "$(id -u)" -eq 0 ] && mpiflags+=(--allow-run-as-root)
  fi
  launch=(mpirun "${mpiflags[@]}" "$lmp")
fi

if [ -n "$keep" ]; then mkdir -p "$keep"; logdir="$(cd "$keep" && pwd)"
else logdir="$(mktemp -d "${TMPDIR:-/tmp}/lammps-settle.XXXXXX")"; fi
tag="${preset}-r${ranks}-newton${newton}-settle${settle}"; [ "$jitter" = 0 ] || tag="$tag-jitter$jitter"
log="$logdir/$tag.log"
screen="$logdir/$tag.screen"
echo "run.sh: ${launch[*]} -in settle.in (N=$n W=$w ranks=$ranks newton=$newton); log: $log" >&2

export OMP_NUM_THREADS=1
( cd "$here" && "${launch[@]}" -in settle.in -log "$log" -nocite \
    -var N "$n" -var W "$w" -var seed "$seed" -var newton "$newton" -var jitter "$jitter" \
    -var settle "$settle" -var steps "$steps" ) >"$screen" 2>&1 \
  || { tail -n 20 "$screen" >&2; die "LAMMPS failed (see $screen)"; }

# Loop time of the timed run = the last "Loop time" line before "TIMED".
loop=$(awk '/^Loop time of/{t=$4; p=$6; s=$9} /^TIMED /{print t, p, s; exit}' "$log")
read -r loop_t procs nsteps <<<"$loop"
[ -n "${loop_t:-}" ] || die "could not find the timed Loop time in $log"
[ "$nsteps" = "$steps" ] || die "timed run has $nsteps steps, expected $steps"
[ "$procs" = "$ranks" ] || die "LAMMPS ran on $procs procs, expected $ranks"

getf() { awk -v key="$2" -v tag="$1" '$1==tag{for(i=2;i<=NF;i++){split($i,a,"="); if(a[1]==key){print a[2]; exit}}}' "$log"; }

awk -v preset="$preset" -v n="$n" -v steps="$steps" -v r="$ranks" -v t="$loop_t" \
    -v settle="$settle" -v jitter="$jitter" -v newton="$newton" -v ver="$version" -v w="$w" \
    -v ke="$(getf SETTLED ke)" -v vmax="$(getf SETTLED vmax)" \
    -v h="$(getf SETTLED hmax)" -v z="$(getf SETTLED z_mean)" \
    -v ke2="$(getf FINAL ke)" -v vmax2="$(getf FINAL vmax)" 'BEGIN{
  printf "{\"code\":\"lammps\",\"preset\":\"%s\",\"particles\":%d,\"steps\":%d,\"ranks\":%d,", preset, n, steps, r
  printf "\"loop_time_s\":%.6g,\"particle_steps_per_s\":%.6g,", t, n*steps/t
  printf "\"settle_steps\":%d,\"jitter_m\":%.6g,\"newton\":\"%s\",\"lammps_version\":\"%s\",\"width_m\":%.6g,", settle, jitter, newton, ver, w
  printf "\"settled_ke_J_per_m\":%.6g,\"settled_vmax_m_s\":%.6g,\"settled_pile_height_m\":%.6g,\"settled_mean_contacts\":%.4g,", ke, vmax, h, z
  printf "\"final_ke_J_per_m\":%.6g,\"final_vmax_m_s\":%.6g}\n", ke2, vmax2
}'
