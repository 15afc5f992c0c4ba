#!/usr/bin/env bash
# postgres-down.sh: stop the PostgreSQL server(s) that postgres-up.sh started (pg_ctlcluster stop
# -m fast, then immediate). Leaves the package, the cluster and its data in place. Exits 1 if a
# postgres process is still alive at the end.
set -uo pipefail
CL=${FPID_PG_CLUSTER:-main}
say() { printf 'postgres-down: %s\n' "$*"; }
[[ $(id -u) == 0 ]] || { say "FAILED: must run as root"; exit 1; }
live() { ps -eo pid=,stat=,comm= | awk '$3 == "postgres" && $2 !~ /^Z/ {printf "%s ", $1}'; }

if command -v pg_lsclusters >/dev/null; then
    while read -r v c port status _; do
        [[ $c == "$CL" ]] || continue
        if [[ $status == online* ]]; then
            say "stopping server $v/$c (port $port)"
            pg_ctlcluster "$v" "$c" stop -m fast -- -t 20 2>/dev/null \
                || { say "fast stop failed: immediate"; pg_ctlcluster "$v" "$c" stop -m immediate 2>/dev/null; }
        else
            say "server $v/$c not running"
        fi
    done < <(pg_lsclusters -h 2>/dev/null)
fi
left=$(live)
if [[ -n $left ]]; then say "FAILED: postgres processes still alive: $left"; exit 1; fi
say "all stopped"
