#!/usr/bin/env bash
# The scaling benchmark of docs/scaling.md: one study run REPS times in each of these ways,
# alternated so that a busy machine affects each alike. Per way (medians over the
# repetitions): the wall time and the points per wall second; the CPU time of every
# process of the run (user + system) and the points per CPU second, the figure a busy or
# oversubscribed machine does not distort:
#   single -t1, single -t2       one process, 1 or 2 OpenMP threads
#   mpi -n1/-n2/-n3 -t1          mpirun with 1, 2 or 3 ranks of one thread each
#   shards 3x -t1                three --shard runs one after another, then kite merge
# Every grid is checked against the first single-process one (timing aside).
# For the MPI runs it also prints the coordinator's CPU time per point, from the summary.
# Usage: bench_scaling.sh [KITE] [STUDY] [REPS]; needs mpirun (Open MPI) for the MPI ways.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
kite=$(realpath "${1:-$here/../../build/kite}")
study=$(realpath "${2:-$here/bench_2000.json}")
reps=${3:-3}
dir=$(mktemp -d "${TMPDIR:-/tmp}/kite_bench_scaling.XXXXXX")
trap 'rm -rf "$dir"' EXIT
cd "$dir"
mpi=(mpirun --oversubscribe --bind-to none)
[ "$(id -u)" = 0 ] && mpi+=(--allow-run-as-root)
points=$("$kite" sweep "$study" --output ref.json 2>&1 | sed -n 's/.*: \([0-9]*\) points.*/\1/p')
strip() { sed 's/"seconds": [0-9.e+-]*/"seconds": T/' "$1"; }
strip ref.json > ref.txt
check() { strip "$1" | cmp -s - ref.txt || { echo "bench_scaling.sh: $1 differs from the single-process grid" >&2; exit 1; }; }

declare -A times cpus busy
TIMEFORMAT="%R %U %S"
ways=("single -t1" "single -t2" "mpi -n1 -t1" "mpi -n2 -t1" "mpi -n3 -t1" "shards 3x -t1")
for rep in $(seq 1 "$reps"); do
  for way in "${ways[@]}"; do
    rm -f out.* s*.json
    { time {
    case $way in
      "single -t1") "$kite" sweep "$study" --output out.json --threads 1 --quiet ;;
      "single -t2") "$kite" sweep "$study" --output out.json --threads 2 --quiet ;;
      mpi*)
        n=${way#mpi -n}; n=${n%% *}
        "${mpi[@]}" -n "$n" "$kite" sweep "$study" --output out.json --threads 1 2> out.err
        b=$(sed -n 's/.*coordinator busy \([0-9.]*\) %.*/\1/p' out.err)
        s=$(sed -n 's/.* in \([0-9.]*\) s over.*/\1/p' out.err)
        busy[$way]+="$(echo "$b * $s / 100 / $points * 1000000" | bc -l) "
        ;;
      shards*)
        for k in 1 2 3; do "$kite" sweep "$study" --shard "$k/3" --output "s$k.json" --threads 1 --quiet; done
        "$kite" merge "$study" s1.json s2.json s3.json --output out.json --quiet ;;
    esac
    } ; } 2> time.txt
    check out.json
    read -r wall user sys < <(tail -1 time.txt)
    times[$way]+="$wall "
    cpus[$way]+="$(echo "$user + $sys" | bc -l) "
  done
done

median() { tr ' ' '\n' | grep -v '^$' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
printf "%s: %s points, %s repetitions, %s cores (nproc)\n" "$(basename "$study")" "$points" "$reps" "$(nproc)"
printf "%-15s %8s %10s %8s %12s %22s\n" way "wall s" "points/s" "CPU s" "points/CPU-s" "coordinator us/point"
for way in "${ways[@]}"; do
  t=$(echo "${times[$way]}" | median)
  c=$(echo "${cpus[$way]}" | median)
  b=""
  [ -n "${busy[$way]:-}" ] && b=$(printf "%.1f" "$(echo "${busy[$way]}" | median)")
  printf "%-15s %8.2f %10.0f %8.2f %12.0f %22s\n" "$way" "$t" "$(echo "$points / $t" | bc -l)" "$c" \
    "$(echo "$points / $c" | bc -l)" "$b"
done
echo "load average at the end: $(cut -d' ' -f1-3 /proc/loadavg)"
