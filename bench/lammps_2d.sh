#!/usr/bin/env bash
# hbsfrac against LAMMPS on ../shared/bench/lammps-2d: the eight cases (N4000 and N20000,
# plain and bonded, 1 thread against 1 core and 2 threads against 2 MPI ranks), both programs
# timed in the same invocation, one after the other, $ROUNDS times in turn (default 5; the
# medians are reported, the ratio as the median of the rounds' ratios, since this machine's
# speed drifts by up to a factor of two within minutes). Needs Debian's lammps and
# openmpi-bin (apt-get install -y lammps openmpi-bin). Writes one JSON line per case to
# docs/bench/lammps_2d.jsonl (or $1). About 30 minutes on the 2-core machine at 5 rounds.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/bench/lammps_2d.jsonl}"
rounds="${ROUNDS:-5}"
cargo build --release --quiet
: > "$out"
for threads in 1 2; do
  for tag in N4000 N20000; do
    steps=50000
    [ "$tag" = N20000 ] && steps=10000
    for bonded in "" "--bonded"; do
      echo "== $tag, $threads thread(s) ${bonded:-plain}" >&2
      target/release/hbsfrac bench lammps-2d --tag "$tag" --steps "$steps" --threads "$threads" \
        $bonded --lammps --rounds "$rounds" | tail -n 1 >> "$out"
    done
  done
done
echo "wrote $out" >&2
