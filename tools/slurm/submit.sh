#!/usr/bin/env bash
# Runs one reproduction of rlbook as a Slurm job array of M shards and a merge job that starts
# only when every shard succeeded (--dependency=afterok). The merged results are byte for byte
# those of one `rlbook run` with the same settings.
#
#   tools/slurm/submit.sh --id 13.6.4 --seeds 100 --shards 8 --work /scratch/rlbook/taxi \
#       [--out /scratch/rlbook/taxi/results] [--seed 0] [--bin target/release/rlbook] \
#       [--set NAME=VALUE]... [--smoke] [--dry-run] [-- extra sbatch options, e.g. --partition=cpu]
#
# Each task runs `rlbook run <id> --seeds N --shard-from-env --out <work>/shard-<task>` (its
# slice of the (variant, seed) runs, kept as records); the merge job runs `rlbook merge
# <work>/shard-* --out <out>`. A task that is preempted or resubmitted reuses the runs it kept.
# Each --set is passed to every task; a sweep (--set NAME=V1,V2) runs each task's slice of every
# setting, and the merge writes <out>/NAME=V1/<id>, <out>/NAME=V2/<id>, ... (the time asked for
# is then that of all the settings' slices). --smoke runs the tests' reduced scale, to check a
# cluster quickly (not for results).
# The time and memory asked for come from results/perf/sections.json (the section's CPU seconds
# and peak heap at its default seed count, measured on the machine that last regenerated the
# book) scaled to this task's share of the seeds, with a margin. Prints the two job ids.
set -euo pipefail

id="" seeds="" shards="" work="" out="" seed=0 dry=no sets="" nsettings=1 smoke=""
bin="${RLBOOK_BIN:-}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
while [ $# -gt 0 ]; do
    case "$1" in
        --id) id="$2"; shift 2 ;;
        --seeds) seeds="$2"; shift 2 ;;
        --shards) shards="$2"; shift 2 ;;
        --work) work="$2"; shift 2 ;;
        --out) out="$2"; shift 2 ;;
        --seed) seed="$2"; shift 2 ;;
        --bin) bin="$2"; shift 2 ;;
        --set)
            case "$2" in *"'"*) echo "submit.sh: a --set value cannot hold a single quote" >&2; exit 2 ;; esac
            sets="$sets --set '$2'"
            # Settings a task runs: the product of the lists' lengths (commas outside JSON).
            n=$(python3 -c 'import sys
v, d, n, q = sys.argv[1].split("=", 1)[-1], 0, 1, False
for c in v:
    if q: q = c != "\""
    elif c == "\"": q = True
    elif c in "[{": d += 1
    elif c in "]}": d -= 1
    elif c == "," and d == 0: n += 1
print(n)' "$2")
            nsettings=$(( nsettings * n )); shift 2 ;;
        --smoke) smoke=" --smoke"; shift ;;
        --dry-run) dry=yes; shift ;;
        --) shift; break ;;
        *) echo "submit.sh: unknown option $1" >&2; exit 2 ;;
    esac
done
if [ -z "$id" ] || [ -z "$seeds" ] || [ -z "$shards" ] || [ -z "$work" ]; then
    echo "usage: submit.sh --id ID --seeds N --shards M --work DIR [--out DIR] [--seed S] [--bin PATH] [--set NAME=VALUE]... [--smoke] [--dry-run] [-- sbatch options]" >&2
    exit 2
fi
out="${out:-$work/results}"
bin="${bin:-$root/target/release/rlbook}"
if [ ! -x "$bin" ]; then
    echo "submit.sh: $bin is not an rlbook binary (build it with cargo build --release, or give --bin)" >&2
    exit 2
fi
work="$(mkdir -p "$work/logs" && cd "$work" && pwd)"

# CPU minutes and megabytes per task, from the recorded cost of the section's default run.
read -r minutes megabytes < <(python3 - "$root/results" "$id" "$seeds" "$shards" "$nsettings" <<'PY'
import json, math, sys
results, sid, seeds, shards = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
cost = json.load(open(f"{results}/perf/sections.json"))["sections"].get(sid)
summary = json.load(open(f"{results}/{sid}/summary.json"))
default_seeds = summary["scalars"].get("config", {}).get("seeds") or 1
if cost is None:
    print(60, 2048)
    sys.exit()
per_seed_cpu_s = cost["cpu_s"] / default_seeds
task_seeds = math.ceil(seeds / shards) * int(sys.argv[5])
# A task runs on one core; three times the measured time, at least ten minutes.
minutes = max(10, math.ceil(3 * per_seed_cpu_s * task_seeds / 60))
# The section's peak heap at its default seeds bounds a task's, plus the binary and its pool.
megabytes = max(512, math.ceil(2 * cost["peak_heap_bytes"] / 2**20) + 256)
print(minutes, megabytes)
PY
)

array_cmd="exec '$bin' run '$id' --seeds '$seeds' --seed '$seed'$smoke $sets --shard-from-env --out '$work'/shard-\$SLURM_ARRAY_TASK_ID"
merge_cmd="exec '$bin' merge '$work'/shard-* --out '$out'"
sbatch_array=(sbatch --parsable --job-name="rlbook-$id" --array="0-$((shards - 1))"
    --cpus-per-task=1 --time="$minutes" --mem="${megabytes}M"
    --output="$work/logs/shard-%a.log" "$@" --wrap "$array_cmd")
if [ "$dry" = yes ]; then
    printf '%q ' "${sbatch_array[@]}"; echo
    printf '%q ' sbatch --parsable --job-name="rlbook-$id-merge" --dependency=afterok:ARRAY \
        --cpus-per-task=1 --time=30 --mem="${megabytes}M" --output="$work/logs/merge.log" "$@" --wrap "$merge_cmd"
    echo
    exit 0
fi
array=$("${sbatch_array[@]}")
merge=$(sbatch --parsable --job-name="rlbook-$id-merge" --dependency="afterok:$array" \
    --kill-on-invalid-dep=no --cpus-per-task=1 --time=30 --mem="${megabytes}M" \
    --output="$work/logs/merge.log" "$@" --wrap "$merge_cmd")
echo "$array $merge"
