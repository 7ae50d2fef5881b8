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
# book) scaled to this task's share of the seeds, with a margin (`rlbook slurm-task` works them
# out, and refuses a section off the contract or a bad setting before anything is submitted).
# Prints the two job ids.
set -euo pipefail

id="" seeds="" shards="" work="" out="" seed=0 dry=no sets="" smoke=""
set_args=()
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
            set_args+=(--set "$2"); shift 2 ;;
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

# Minutes and megabytes per task, from the recorded cost of the section's default run; the
# settings are refused here, before anything is submitted, as every task would refuse them.
ask=$("$bin" slurm-task "$id" --seeds "$seeds" --seed "$seed" --shards "$shards" --results "$root/results" \
    ${smoke:+--smoke} ${set_args[@]+"${set_args[@]}"})
read -r minutes megabytes <<<"$ask"
work="$(mkdir -p "$work/logs" && cd "$work" && pwd)"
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
