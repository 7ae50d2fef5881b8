#!/usr/bin/env bash
# A real single-node Slurm cluster on localhost (Debian's slurm-wlm and munge), started for the
# CI and stopped again: runs a tabular section as a 4-task job array plus its merge job
# (tools/slurm/submit.sh), diffs the merged results byte for byte with a single-process run,
# does the same for a sweep of two settings (--set episodes=40,60) as a 2-task array and for a
# deep section (13.7.2) at smoke scale as a 2-task array, then runs
# an array with one task cancelled, whose merge job never starts (afterok) and whose merge by
# hand fails naming the missing seeds. Stops the daemons it started, however it ends.
#
#   tools/slurm/ci.sh [path/to/rlbook]      (default target/debug/rlbook; needs root)
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="$(cd "$root" && realpath "${1:-target/debug/rlbook}")"
id=13.6.3
seeds=7

d="$(mktemp -d /tmp/rlbook-slurm.XXXXXX)"
chmod 755 "$d"
started=()
stop() {
    for p in "${started[@]}"; do
        kill "$p" 2>/dev/null || true
    done
    for p in "${started[@]}"; do
        for _ in $(seq 50); do kill -0 "$p" 2>/dev/null || break; sleep 0.1; done
    done
}
trap stop EXIT

# munge: the system's daemon if one runs, else ours (stopped at the end).
if ! pgrep -x munged >/dev/null; then
    install -d -o munge -g munge -m 0755 /run/munge
    [ -s /etc/munge/munge.key ] || { mungekey --create 2>/dev/null || /usr/sbin/create-munge-key -f; }
    runuser -u munge -- /usr/sbin/munged
    for _ in $(seq 50); do [ -s /run/munge/munged.pid ] && break; sleep 0.1; done
    started+=("$(cat /run/munge/munged.pid)")
fi

host="$(hostname -s)"
cpus="$(nproc)"
mem=$(( $(awk '/MemTotal/ {print int($2 / 1024)}' /proc/meminfo) / 2 ))
mkdir -p "$d/state" "$d/spool"
cat > "$d/slurm.conf" <<CONF
ClusterName=rlbook-ci
SlurmctldHost=$host(127.0.0.1)
SlurmctldPort=16817
SlurmdPort=16818
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
StateSaveLocation=$d/state
SlurmdSpoolDir=$d/spool
SlurmctldPidFile=$d/slurmctld.pid
SlurmdPidFile=$d/slurmd.pid
SlurmctldLogFile=$d/slurmctld.log
SlurmdLogFile=$d/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU_Memory
SchedulerType=sched/backfill
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
ReturnToService=2
MinJobAge=600
NodeName=$host NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=ci Nodes=$host Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$d/slurm.conf"
/usr/sbin/slurmctld -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$d/slurmctld.pid" ] && break; sleep 0.1; done
started+=("$(cat "$d/slurmctld.pid")")
/usr/sbin/slurmd -f "$SLURM_CONF"
for _ in $(seq 100); do [ -s "$d/slurmd.pid" ] && break; sleep 0.1; done
started+=("$(cat "$d/slurmd.pid")")
for _ in $(seq 300); do
    sinfo -h -o %t 2>/dev/null | grep -qx idle && break
    sleep 0.2
done
sinfo -h -o %t | grep -qx idle || { echo "the node never became idle"; sinfo; tail -20 "$d"/*.log; exit 1; }
echo "slurm: node $host idle ($cpus CPUs, $mem MB)"

# Waits until job $1 (an array or a job) has left the queue, or $2 seconds pass.
wait_gone() {
    for _ in $(seq $(( $2 * 5 ))); do
        [ -z "$(squeue -h -j "$1" 2>/dev/null)" ] && return 0
        sleep 0.2
    done
    echo "job $1 still queued after $2 s:"; squeue; return 1
}
state() { scontrol show job "$1" | grep -o 'JobState=[A-Z_]*' | sort | uniq -c | tr -s ' '; }

# Submits an array of section $2 in $3 tasks into the work directory $1 (submit.sh's other
# options follow), waits until it and its merge job have left the queue, and fails (showing
# the merge's log) unless the merge completed.
array_and_merge() {
    local work="$1" section="$2" shards="$3"
    shift 3
    read -r array merge < <("$root/tools/slurm/submit.sh" --id "$section" --shards "$shards" \
        --work "$work" --bin "$bin" "$@")
    wait_gone "$array" 300
    wait_gone "$merge" 300
    state "$array"
    state "$merge" | grep -q COMPLETED || { echo "merge job: $(state "$merge")"; cat "$work/logs/merge.log"; exit 1; }
}

echo "--- $id at $seeds seeds: a 4-task array and its merge, against one process"
"$bin" run "$id" --seeds "$seeds" --out "$d/single" >/dev/null
array_and_merge "$d/ok" "$id" 4 --seeds "$seeds"
diff -r "$d/single/$id" "$d/ok/results/$id"
echo "merged results are byte-identical to the single-process run ($(find "$d/ok/results/$id" -type f | wc -l) files)"

echo "--- a sweep of two settings of $id as a 2-task array and its merge, against one process"
sweep=(--set episodes=40,60)
"$bin" run "$id" --seeds "$seeds" "${sweep[@]}" --out "$d/sweep-single" >/dev/null
array_and_merge "$d/sweep" "$id" 2 --seeds "$seeds" "${sweep[@]}"
for setting in episodes=40 episodes=60; do
    [ -d "$d/sweep/results/$setting/$id" ] || { echo "the sweep's merge wrote no $setting/$id"; exit 1; }
done
diff -r "$d/sweep-single" "$d/sweep/results"
echo "merged sweep is byte-identical to the single-process sweep ($(find "$d/sweep/results" -type f | wc -l) files in $(ls "$d/sweep/results" | wc -l) settings)"

deep=13.7.2
echo "--- $deep (a deep section) at smoke scale, 3 seeds: a 2-task array and its merge, against one process"
"$bin" run "$deep" --smoke --seeds 3 --out "$d/deep-single" >/dev/null 2>&1
array_and_merge "$d/deep" "$deep" 2 --seeds 3 --smoke
diff -r "$d/deep-single/$deep" "$d/deep/results/$deep"
echo "merged $deep is byte-identical to the single-process run ($(find "$d/deep/results/$deep" -type f | wc -l) files)"

echo "--- the same array with task 2 cancelled: the merge must not start, and fails by hand"
read -r array merge < <("$root/tools/slurm/submit.sh" --id "$id" --seeds "$seeds" --shards 4 \
    --work "$d/cut" --bin "$bin" -- --hold)
scancel "${array}_2"
scontrol release "$array"
scontrol release "$merge"
wait_gone "$array" 300
state "$array"
for _ in $(seq 50); do
    scontrol show job "$merge" | grep -q 'Reason=DependencyNeverSatisfied' && break
    sleep 0.2
done
scontrol show job "$merge" | grep -q 'Reason=DependencyNeverSatisfied' \
    || { echo "the merge job did not wait on its failed dependency:"; scontrol show job "$merge"; exit 1; }
scancel "$merge"
echo "merge job $merge held back: DependencyNeverSatisfied"
if "$bin" merge "$d"/cut/shard-* --out "$d/cut/results" 2>"$d/cut/merge.err"; then
    echo "a merge with a cancelled shard succeeded"; exit 1
fi
cat "$d/cut/merge.err"
grep -q "missing seeds" "$d/cut/merge.err"
[ ! -e "$d/cut/results" ] || { echo "the refused merge wrote $d/cut/results"; exit 1; }
echo "slurm: all checks passed"
rm -rf "$d"
