#!/usr/bin/env bash
# slurm-up.sh: a single-node SLURM cluster WITH accounting on this host, started by hand (no systemd).
#   munge -> MariaDB -> slurmdbd -> (sacctmgr add cluster) -> slurmctld -> slurmd
# Installs the Debian packages if missing (munge slurm-wlm slurmdbd mariadb-server), writes
# /etc/slurm/slurm.conf and /etc/slurm/slurmdbd.conf, starts what is not running, and waits until
# `sinfo` shows the node idle and `sacct` answers. Idempotent: a second run only checks.
# Must run as root. Environment knobs (all optional):
#   FPID_SLURM_CLUSTER (fpidlab)  FPID_SLURM_PARTITION (debug)  FPID_SLURM_MEM_PCT (80)
#   FPID_SLURM_DBPASS (fpid-slurmdbd)  FPID_SLURM_TIMEOUT (90: seconds to wait for each daemon)
# Stop everything with slurm-down.sh.
set -euo pipefail

CLUSTER=${FPID_SLURM_CLUSTER:-fpidlab}
PARTITION=${FPID_SLURM_PARTITION:-debug}
MEM_PCT=${FPID_SLURM_MEM_PCT:-80}
DBPASS=${FPID_SLURM_DBPASS:-fpid-slurmdbd}
TIMEOUT=${FPID_SLURM_TIMEOUT:-90}
PACKAGES=(munge slurm-wlm slurmdbd mariadb-server)
LOG=/var/log/slurm
T0=$SECONDS

say() { printf 'slurm-up: %s\n' "$*"; }
die() {
    printf 'slurm-up: FAILED: %s\n' "$1" >&2
    shift
    for f in "$@"; do [[ -f $f ]] && { printf -- '--- last lines of %s:\n' "$f" >&2; tail -n 15 "$f" >&2; }; done
    exit 1
}
# alive NAME PIDFILE: the pid in PIDFILE lives and is the program NAME
alive() {
    local pid
    [[ -r $2 ]] || return 1
    pid=$(cat "$2" 2>/dev/null) || return 1
    [[ $pid =~ ^[0-9]+$ ]] && [[ $(ps -o stat=,comm= -p "$pid" 2>/dev/null) =~ ^[^Z][^\ ]*\ +$1$ ]]
}
# wait_for SECONDS WHAT CMD...: retry CMD every 0.5 s until it succeeds
wait_for() {
    local limit=$1 what=$2 end
    shift 2
    end=$((SECONDS + limit))
    until "$@" >/dev/null 2>&1; do
        ((SECONDS < end)) || return 1
        sleep 0.5
    done
}

[[ $(id -u) == 0 ]] || die "must run as root (it installs packages and starts daemons)"

# ---------------------------------------------------------------- packages
missing=()
for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if ((${#missing[@]})); then
    say "installing ${missing[*]} (apt-get)"
    # keep the packages' maintainer scripts from starting services (there is no init system to ask)
    made_policy=
    if [[ ! -e /usr/sbin/policy-rc.d ]]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d && made_policy=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/tmp/cluster-up.apt.log 2>&1 || die "apt-get update failed" /tmp/cluster-up.apt.log
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >>/tmp/cluster-up.apt.log 2>&1 \
        || { [[ -n $made_policy ]] && rm -f /usr/sbin/policy-rc.d; die "apt-get install ${missing[*]} failed" /tmp/cluster-up.apt.log; }
    [[ -n $made_policy ]] && rm -f /usr/sbin/policy-rc.d
    say "installed in $((SECONDS - T0)) s"
else
    say "packages already installed"
fi
for c in munged mariadbd slurmdbd slurmctld slurmd sacctmgr sinfo sacct; do
    command -v "$c" >/dev/null || die "$c not found after install"
done

HOST=$(hostname -s)
[[ -n $HOST ]] || die "hostname -s is empty"

# ---------------------------------------------------------------- munge
install -d -o munge -g munge -m 700 /etc/munge /var/lib/munge /var/log/munge
install -d -o munge -g munge -m 755 /run/munge
if [[ ! -s /etc/munge/munge.key ]]; then
    say "creating /etc/munge/munge.key"
    dd if=/dev/urandom of=/etc/munge/munge.key bs=1024 count=1 status=none
fi
chown munge:munge /etc/munge/munge.key
chmod 400 /etc/munge/munge.key
if alive munged /run/munge/munged.pid && munge -n | unmunge >/dev/null 2>&1; then
    say "munged already running"
else
    say "starting munged"
    rm -f /run/munge/munged.pid /run/munge/munge.socket.2*
    runuser -u munge -- /usr/sbin/munged >>/var/log/munge/munged.out 2>&1 \
        || die "munged did not start" /var/log/munge/munged.log /var/log/munge/munged.out
    wait_for "$TIMEOUT" munge bash -c 'munge -n | unmunge' || die "munge -n | unmunge fails" /var/log/munge/munged.log
fi

# ---------------------------------------------------------------- MariaDB
install -d -o mysql -g mysql -m 755 /run/mysqld /var/log/mysql
cat >/etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf.new <<'EOF'
# written by slurm-up.sh: what slurmdbd recommends, sized for a small test host
[mariadbd]
innodb_lock_wait_timeout = 900
innodb_buffer_pool_size = 256M
innodb_log_file_size = 64M
max_allowed_packet = 16M
bind-address = 127.0.0.1
EOF
if cmp -s /etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf.new /etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf; then
    rm /etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf.new
else
    mv /etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf.new /etc/mysql/mariadb.conf.d/99-fpid-slurm.cnf
fi
if [[ ! -d /var/lib/mysql/mysql ]]; then
    say "initialising the MariaDB data folder"
    mariadb-install-db --user=mysql --datadir=/var/lib/mysql --auth-root-authentication-method=socket \
        >/var/log/mysql/install-db.log 2>&1 || die "mariadb-install-db failed" /var/log/mysql/install-db.log
fi
if alive mariadbd /run/mysqld/mysqld.pid && mariadb-admin ping >/dev/null 2>&1; then
    say "mariadbd already running"
else
    say "starting mariadbd"
    rm -f /run/mysqld/mysqld.pid
    setsid /usr/sbin/mariadbd --user=mysql --pid-file=/run/mysqld/mysqld.pid \
        --socket=/run/mysqld/mysqld.sock --log-error=/var/log/mysql/error.log </dev/null >/dev/null 2>&1 &
    wait_for "$TIMEOUT" mariadb mariadb-admin ping || die "mariadbd does not answer ping" /var/log/mysql/error.log
fi
# root@localhost authenticates through the unix socket (Debian's default): no password here
mariadb --protocol=socket -uroot <<EOF || die "creating the accounting database and user failed"
CREATE DATABASE IF NOT EXISTS slurm_acct_db;
CREATE USER IF NOT EXISTS 'slurm'@'localhost' IDENTIFIED BY '$DBPASS';
ALTER USER 'slurm'@'localhost' IDENTIFIED BY '$DBPASS';
GRANT ALL PRIVILEGES ON slurm_acct_db.* TO 'slurm'@'localhost';
FLUSH PRIVILEGES;
EOF

# ---------------------------------------------------------------- SLURM configuration
install -d -m 755 /etc/slurm "$LOG" /var/spool/slurmctld /var/spool/slurmd
# the node as slurmd sees it (sockets, cores, threads), with MEM_PCT % of its memory
node=$(slurmd -C 2>/dev/null | head -n 1) || true
[[ $node == NodeName=* ]] || die "slurmd -C printed no node line: '$node'"
realmem=$(sed -n 's/.*RealMemory=\([0-9]*\).*/\1/p' <<<"$node")
[[ -n $realmem ]] || die "no RealMemory in '$node'"
mem=$((realmem * MEM_PCT / 100))
nodeline=$(sed -e "s/^NodeName=[^ ]*/NodeName=$HOST NodeAddr=127.0.0.1/" -e "s/RealMemory=[0-9]*/RealMemory=$mem/" \
    -e 's/ UpTime=.*//' <<<"$node")

write_if_changed() { # PATH MODE OWNER: stdin to PATH; prints "changed" if it changed
    local new
    new=$(mktemp "$1.XXXX")
    cat >"$new"
    chmod "$2" "$new"
    chown "$3" "$new"
    if cmp -s "$new" "$1"; then rm -f "$new"; else mv "$new" "$1"; echo changed; fi
}

conf_changed=$(write_if_changed /etc/slurm/slurm.conf 644 root:root <<EOF
# written by slurm-up.sh: one host is controller and compute node, accounting through slurmdbd
ClusterName=$CLUSTER
SlurmctldHost=$HOST(127.0.0.1)
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
CredType=cred/munge
MpiDefault=none
MailProg=/bin/true
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
ReturnToService=2
SlurmctldPidFile=/run/slurmctld.pid
SlurmdPidFile=/run/slurmd.pid
SlurmctldLogFile=$LOG/slurmctld.log
SlurmdLogFile=$LOG/slurmd.log
StateSaveLocation=/var/spool/slurmctld
SlurmdSpoolDir=/var/spool/slurmd
SchedulerType=sched/backfill
KillWait=30
MinJobAge=300
AccountingStorageType=accounting_storage/slurmdbd
AccountingStorageHost=localhost
AccountingStoragePort=6819
JobAcctGatherType=jobacct_gather/linux
JobAcctGatherFrequency=30
JobCompType=jobcomp/none
$nodeline State=UNKNOWN
PartitionName=$PARTITION Nodes=ALL Default=YES MaxTime=INFINITE State=UP
EOF
)
# slurmdbd.conf holds the database password: mode 600, owned by SlurmUser (root), or slurmdbd refuses it
dbd_changed=$(write_if_changed /etc/slurm/slurmdbd.conf 600 root:root <<EOF
# written by slurm-up.sh
AuthType=auth/munge
DbdHost=localhost
DbdPort=6819
SlurmUser=root
LogFile=$LOG/slurmdbd.log
PidFile=/run/slurmdbd.pid
StorageType=accounting_storage/mysql
StorageHost=localhost
StorageLoc=slurm_acct_db
StorageUser=slurm
StoragePass=$DBPASS
EOF
)

# ---------------------------------------------------------------- slurmdbd
dbd_up() { sacctmgr -n -P show cluster format=cluster; }
if alive slurmdbd /run/slurmdbd.pid && [[ -z $dbd_changed ]] && dbd_up >/dev/null 2>&1; then
    say "slurmdbd already running"
else
    if alive slurmdbd /run/slurmdbd.pid; then
        say "restarting slurmdbd (its configuration changed)"
        kill "$(cat /run/slurmdbd.pid)"
        wait_for 20 slurmdbd-stop bash -c '! kill -0 $(cat /run/slurmdbd.pid) 2>/dev/null' || true
    else
        say "starting slurmdbd"
    fi
    slurmdbd >>"$LOG/slurmdbd.out" 2>&1 || die "slurmdbd did not start" "$LOG/slurmdbd.log" "$LOG/slurmdbd.out"
    wait_for "$TIMEOUT" slurmdbd dbd_up || die "slurmdbd does not answer sacctmgr" "$LOG/slurmdbd.log"
fi
if ! dbd_up 2>/dev/null | grep -qx "$CLUSTER"; then
    say "registering cluster $CLUSTER in the accounting database"
    sacctmgr -i add cluster "$CLUSTER" >/dev/null || die "sacctmgr add cluster $CLUSTER failed" "$LOG/slurmdbd.log"
fi

# ---------------------------------------------------------------- slurmctld, slurmd
if alive slurmctld /run/slurmctld.pid && scontrol ping 2>/dev/null | grep -q UP; then
    if [[ -n $conf_changed ]]; then say "slurm.conf changed: scontrol reconfigure"; scontrol reconfigure; fi
    say "slurmctld already running"
else
    say "starting slurmctld"
    slurmctld >>"$LOG/slurmctld.out" 2>&1 || die "slurmctld did not start" "$LOG/slurmctld.log" "$LOG/slurmctld.out"
    wait_for "$TIMEOUT" slurmctld bash -c 'scontrol ping | grep -q UP' || die "slurmctld does not answer scontrol ping" "$LOG/slurmctld.log"
fi
if alive slurmd /run/slurmd.pid; then
    say "slurmd already running"
else
    say "starting slurmd"
    slurmd >>"$LOG/slurmd.out" 2>&1 || die "slurmd did not start" "$LOG/slurmd.log" "$LOG/slurmd.out"
fi

# ---------------------------------------------------------------- ready?
state() { sinfo -h -n "$HOST" -o %T 2>/dev/null | head -n 1; }
end=$((SECONDS + TIMEOUT)); resumed=
while :; do
    s=$(state)
    case $s in
        idle | mixed | allocated | completing) break ;;
        down* | drain* | fail* | inval*)
            if [[ -z $resumed ]]; then
                say "node $HOST is $s: scontrol update state=resume"
                scontrol update nodename="$HOST" state=resume || true
                resumed=1
            fi ;;
    esac
    ((SECONDS < end)) || die "node $HOST is '${s:-not listed}' after ${TIMEOUT}s, not idle (reason: $(sinfo -h -n "$HOST" -o %E 2>/dev/null))" \
        "$LOG/slurmd.log" "$LOG/slurmctld.log"
    sleep 0.5
done
wait_for "$TIMEOUT" sacct sacct -n -X -S now-1hour || die "sacct does not answer" "$LOG/slurmdbd.log"
say "ready in $((SECONDS - T0)) s: cluster $CLUSTER, node $HOST $(state), partition $PARTITION," \
    "$(sed -n 's/.*\(CPUs=[0-9]*\).*/\1/p' <<<"$nodeline") RealMemory=${mem}MB, accounting on (sacct answers)"
