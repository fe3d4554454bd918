#!/usr/bin/env bash
# MPI runs of `kite sweep` (ctest mpi_sweep; only in builds with MPI):
#  1. mpirun -n 3 gives the single-process grid and CSV byte for byte (timing aside);
#  2. an MPI run stopped part way (SIGTERM to every rank, as a scheduler's scancel or time
#     limit sends it) keeps its checkpoint, and resumes to the same grid with mpirun and
#     without it;
#  3. a rank that dies (SIGKILL) ends the run with a non-zero status and a message naming
#     the rank, the checkpoint holds whole lines, and resuming gives the same grid.
#  4. a study with a polar axis (files read on every rank) gives the single-process grid.
# Usage: test_mpi.sh KITE MPIEXEC
set -euo pipefail
kite=$1
mpiexec=$2
src=$(cd "$(dirname "$0")/.." && pwd)
dir=$(mktemp -d "${TMPDIR:-/tmp}/kite_test_mpi.XXXXXX")
trap 'rm -rf "$dir"' EXIT
cd "$dir"

fail() { echo "FAIL: $*" >&2; exit 1; }
# Three ranks on any machine: --oversubscribe; as root Open MPI also wants --allow-run-as-root.
mpi=("$mpiexec" --oversubscribe -n 3)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
same_grid() {  # same_grid A B: the grids without their timing, and the CSVs
  cmp -s <(sed 's/"seconds": [0-9.e+-]*/"seconds": T/' "$1.json") <(sed 's/"seconds": [0-9.e+-]*/"seconds": T/' "$2.json") \
    || fail "$1.json and $2.json differ"
  cmp -s "$1.csv" "$2.csv" || fail "$1.csv and $2.csv differ"
}
# Waits until the checkpoint $1 has at least $2 lines (or the run $3 ended).
wait_lines() {
  for _ in $(seq 1 1000); do
    if [ -f "$1" ] && [ "$(wc -l < "$1")" -ge "$2" ]; then return 0; fi
    kill -0 "$3" 2>/dev/null || return 0
    sleep 0.01
  done
}

# 900 points in chains of 8 (rows of 60 along WLOAD).
cat > s.json <<'JSON'
{"name": "s", "axes": [{"parameter": "V0", "range": {"from": 5, "to": 7, "count": 15}},
                       {"parameter": "WLOAD", "range": {"from": 40, "to": 140, "count": 60}}]}
JSON
"$kite" sweep s.json --output single.json --quiet

# 1. Three ranks, one thread each.
"${mpi[@]}" "$kite" sweep s.json --output mpi.json --threads 1 2> mpi.err || { cat mpi.err; fail "mpirun sweep"; }
grep -q "over 3 MPI ranks" mpi.err || { cat mpi.err; fail "no MPI summary line"; }
same_grid single mpi
echo "ok: mpirun -n 3 gives the single-process grid"

# The ranks: mpirun's children.
ranks() { pgrep -P "$1" || true; }

# 2. Stopped part way: SIGTERM to every rank at once.
"${mpi[@]}" "$kite" sweep s.json --output stop.json --threads 1 > /dev/null 2> stop.err &
pid=$!
wait_lines stop.json.checkpoint 100 "$pid"
for r in $(ranks "$pid"); do kill -TERM "$r" 2>/dev/null || true; done
status=0
wait "$pid" || status=$?
[ -f stop.json ] && fail "the run ended before it was stopped; make the study longer"
[ "$status" != 0 ] || fail "a stopped MPI run exited with status 0"
[ -f stop.json.checkpoint ] || fail "no checkpoint after the stop"
[ "$(tail -c 1 stop.json.checkpoint | od -An -c | tr -d ' ')" = '\n' ] || fail "the checkpoint ends mid-line"
saved=$(($(wc -l < stop.json.checkpoint) - 1))
[ "$saved" -lt 900 ] || fail "every point was saved before the stop"
grep -q "stopped by SIGTERM" stop.err || { cat stop.err; fail "no message on the stop"; }
cp stop.json.checkpoint plain.json.checkpoint
"${mpi[@]}" "$kite" sweep s.json --output stop.json --threads 1 --resume 2> resume.err || { cat resume.err; fail "MPI resume"; }
grep -q "resumed from the checkpoint" resume.err || { cat resume.err; fail "nothing resumed"; }
same_grid single stop
"$kite" sweep s.json --output plain.json --resume --quiet || fail "resume without MPI"
same_grid single plain
echo "ok: an MPI run stopped after $saved points resumes to the same grid, with and without mpirun"

# 3. A rank killed part way.
"${mpi[@]}" "$kite" sweep s.json --output dead.json --threads 1 > /dev/null 2> dead.err &
pid=$!
wait_lines dead.json.checkpoint 100 "$pid"
rank1=""
for child in $(ranks "$pid"); do
  if tr '\0' '\n' < "/proc/$child/environ" 2>/dev/null | grep -qx "OMPI_COMM_WORLD_RANK=1"; then rank1=$child; fi
done
[ -n "$rank1" ] || fail "rank 1 not found among mpirun's children"
kill -KILL "$rank1"
status=0
wait "$pid" || status=$?
[ "$status" != 0 ] || fail "a run with a dead rank exited with status 0"
[ -f dead.json ] && fail "a run with a dead rank wrote its grid"
grep -q "rank 1" dead.err || { cat dead.err; fail "the message does not name the dead rank"; }
[ "$(tail -c 1 dead.json.checkpoint | od -An -c | tr -d ' ')" = '\n' ] || fail "the checkpoint ends mid-line"
"$kite" sweep s.json --output dead.json --resume --quiet || fail "resume after a dead rank"
same_grid single dead
echo "ok: a dead rank stops the run (status $status), the checkpoint resumes to the same grid"

# 4. A polar axis: the built-in laws and a polar file, each rank reading the file.
cp "$src/studies/polar/stall_example.csv" stall.csv
cat > p.json <<'JSON'
{"name": "p", "base": {"alpha_asc": 16},
 "axes": [{"parameter": "polar", "values": [null, "stall.csv"]},
          {"parameter": "WLOAD", "range": {"from": 40, "to": 110, "count": 15}}]}
JSON
"$kite" sweep p.json --output psingle.json --quiet
"${mpi[@]}" "$kite" sweep p.json --output pmpi.json --threads 1 2> pmpi.err || { cat pmpi.err; fail "mpirun polar sweep"; }
same_grid psingle pmpi
grep -q '"polar": "stall.csv"' pmpi.json || fail "the MPI grid does not name the polar file"
echo "ok: mpirun -n 3 gives the single-process grid of a polar axis"
