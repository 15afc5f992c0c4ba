#!/usr/bin/env bash
# slurm-down.sh: stop what slurm-up.sh started: cancel the jobs, then slurmd, slurmctld,
# slurmdbd, mariadbd and munged (SIGTERM, SIGKILL after FPID_SLURM_STOP_WAIT s, default 20).
# Kills job steps (slurmstepd) left behind. Leaves packages, configuration and data in place.
# Exits 1 if any of these programs still runs at the end. Safe to run when nothing runs.
set -uo pipefail

WAIT=${FPID_SLURM_STOP_WAIT:-20}
say() { printf 'slurm-down: %s\n' "$*"; }
[[ $(id -u) == 0 ]] || { say "FAILED: must run as root"; exit 1; }

# live pids of a program, by exact process name (only the cluster's own daemons are looked up);
# zombies do not count: PID 1 here may be slow to reap the parents that daemons leave when they fork
pids_of() { ps -eo pid=,stat=,comm= | awk -v n="$1" '$3 == n && $2 !~ /^Z/ {printf "%s ", $1}'; }

# any_alive PID...: one of them is a live process (a zombie does not count)
any_alive() {
    local p st
    for p; do
        st=$(awk '{print $3}' "/proc/$p/stat" 2>/dev/null) || continue
        [[ -n $st && $st != Z ]] && return 0
    done
    return 1
}

# stop NAME:PIDFILE...: TERM each pid (from its pid file, else by name) at once, wait, then KILL
stop() {
    local spec name pidfile pid pids=() names=() end
    for spec in "$@"; do
        name=${spec%%:*} pidfile=${spec#*:}
        pid=$( [[ -r $pidfile ]] && cat "$pidfile" 2>/dev/null)
        if [[ -z $pid ]] || ! kill -0 "$pid" 2>/dev/null; then pid=$(pids_of "$name"); fi
        rm -f "$pidfile"
        if [[ -z ${pid// /} ]]; then say "$name not running"; continue; fi
        say "stopping $name (pid ${pid% })"
        pids+=($pid) names+=("$name")
    done
    ((${#pids[@]})) || return 0
    kill -TERM "${pids[@]}" 2>/dev/null
    end=$((SECONDS + WAIT))
    while any_alive "${pids[@]}" && ((SECONDS < end)); do sleep 0.2; done
    for name in "${names[@]}"; do
        if [[ -n $(pids_of "$name") ]]; then
            say "$name still alive after ${WAIT}s: SIGKILL"
            kill -KILL $(pids_of "$name") 2>/dev/null
        fi
    done
    sleep 0.2
}

# jobs first, while slurmctld can still cancel them
if [[ -n $(pids_of slurmctld) ]] && command -v squeue >/dev/null; then
    jobs=$(squeue -h -o %A 2>/dev/null | tr '\n' ' ')
    if [[ -n ${jobs// /} ]]; then
        say "cancelling jobs $jobs"
        scancel $jobs 2>/dev/null
        end=$((SECONDS + WAIT + 15))   # KillWait (30 s) may apply to a job that ignores SIGTERM
        while [[ -n $(squeue -h -o %A 2>/dev/null) ]] && ((SECONDS < end)); do sleep 0.5; done
    fi
fi
stop slurmd:/run/slurmd.pid slurmctld:/run/slurmctld.pid slurmdbd:/run/slurmdbd.pid
steps=$(pids_of slurmstepd)
if [[ -n ${steps// /} ]]; then say "killing leftover job steps (slurmstepd $steps)"; kill -KILL $steps 2>/dev/null; fi
stop mariadbd:/run/mysqld/mysqld.pid munged:/run/munge/munged.pid

left=
for n in slurmd slurmctld slurmdbd slurmstepd mariadbd mysqld_safe munged; do
    p=$(pids_of "$n"); [[ -n ${p// /} ]] && left+=" $n($p)"
done
if [[ -n $left ]]; then say "FAILED: still running:$left"; exit 1; fi
say "all stopped"
