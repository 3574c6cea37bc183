#!/bin/bash
# Try the Slurm flow for real on this one machine (outside CI: it needs
# root and daemons): install slurm-wlm and munge from Debian, start munged,
# slurmctld and slurmd for a one-node cluster, render a scene as a 4-part
# array twice (each part preprocessing for itself, then with a preprocess
# job and --load-preprocess), merge, compare with the single-machine render
# of the same spp and seed, print the timings, and stop the daemons it
# started (by their pids).
#
#   sudo deploy/slurm/try-local.sh [SCENE] [SPP]
#
# CAUSTICA defaults to target/release/caustica; ARGS to an irradiance-cache
# render of the Cornell box. Work goes to $WORK (default /tmp/caustica-slurm).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
SCENE=$(realpath "${1:-$root/scenes/cornell-box.xml}")
SPP=${2:-64}
N=4
export CAUSTICA=${CAUSTICA:-$root/target/release/caustica}
export ARGS=${ARGS:---integrator irrcache -P sample_rays=256 -D res=48 --seed 1}
export PRE_CPUS=$(nproc)
WORK=${WORK:-/tmp/caustica-slurm}
[ "$(id -u)" = 0 ] || { echo "run as root (it installs packages and starts daemons)"; exit 1; }
[ -x "$CAUSTICA" ] || { echo "$CAUSTICA: build it first (cargo build --release)"; exit 1; }

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq slurm-wlm munge
fi
echo "== $(slurmctld -V), $(munged -V 2>&1 | head -1)"

rm -rf "$WORK" && mkdir -p "$WORK"/state "$WORK"/spool
node=$(hostname -s)
cpus=$(nproc)
mem=$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)
conf=/etc/slurm/slurm.conf
[ -f "$conf" ] && cp "$conf" "$WORK/slurm.conf.before"
cat > "$conf" <<CONF
# Written by caustica deploy/slurm/try-local.sh: a one-node cluster.
ClusterName=caustica-local
SlurmctldHost=$node
SlurmUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SwitchType=switch/none
MpiDefault=none
ReturnToService=2
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
StateSaveLocation=$WORK/state
SlurmdSpoolDir=$WORK/spool
SlurmctldPidFile=$WORK/slurmctld.pid
SlurmdPidFile=$WORK/slurmd.pid
SlurmctldLogFile=$WORK/slurmctld.log
SlurmdLogFile=$WORK/slurmd.log
AccountingStorageType=accounting_storage/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/none
NodeName=$node NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$mem State=UNKNOWN
PartitionName=local Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF

pids=()
stop() {
    for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
    [ -f "$WORK/slurm.conf.before" ] && cp "$WORK/slurm.conf.before" "$conf"
    echo "== stopped the daemons this script started (pids ${pids[*]})"
}
trap stop EXIT

mkdir -p /run/munge && chown munge:munge /run/munge
[ -s /etc/munge/munge.key ] || mungekey --create
runuser -u munge -- /usr/sbin/munged --pid-file=/run/munge/munged.pid
sleep 1
pids+=("$(cat /run/munge/munged.pid)")
slurmctld
sleep 2
pids+=("$(cat "$WORK/slurmctld.pid")")
slurmd
sleep 2
pids+=("$(cat "$WORK/slurmd.pid")")
for _ in $(seq 30); do
    sinfo -h -o %T | grep -q idle && break
    sleep 1
done
sinfo

cd "$WORK"
now() { date +%s.%N; }
secs() { awk "BEGIN{printf \"%.2f\", $2 - $1}"; }
wait_jobs() {
    while [ -n "$(squeue -h -j "$1" 2>/dev/null)" ]; do sleep 1; done
}

echo "== single machine: $SPP spp, $cpus threads"
t0=$(now)
# shellcheck disable=SC2086
"$CAUSTICA" render "$SCENE" --spp "$SPP" --threads "$cpus" --report single.json -o single.exr $ARGS 2>single.log || { cat single.log; exit 1; }
t1=$(now)
echo "single render wall $(secs "$t0" "$t1") s ($(grep -o '"preprocess_seconds": [0-9.]*' single.json))"

for mode in self shared; do
    out=$WORK/$mode
    echo "== array of $N parts, preprocessing: $mode"
    t0=$(now)
    if [ $mode = shared ]; then
        jobs=$("$here/submit.sh" "$SCENE" "$SPP" "$N" "$out" --preprocess)
    else
        jobs=$("$here/submit.sh" "$SCENE" "$SPP" "$N" "$out")
    fi
    echo "$jobs"
    ids=$(echo "$jobs" | awk '{print $3}' | paste -sd,)
    wait_jobs "$ids"
    t1=$(now)
    echo "submit to merged: $(secs "$t0" "$t1") s"
    for f in caustica-*.log; do
        echo "-- $f"; sed 's/^/   /' "$f"
    done
    mkdir -p "$out/logs" && mv caustica-*.log "$out/logs/"
    for j in "$out"/part-*.json; do
        echo "$(basename "$j"): $(grep -o '"seconds": [0-9.]*' "$j"), $(grep -o '"preprocess_seconds": [0-9.]*' "$j")"
    done
    [ -f "$out/merged.exr" ] || { echo "no merged image"; exit 1; }
    "$CAUSTICA" compare "$out/merged.exr" single.exr
done
