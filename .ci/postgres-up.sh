#!/usr/bin/env bash
# postgres-up.sh [PYTHON]: a PostgreSQL server on 127.0.0.1 for a shared Optuna RDB storage, started
# by hand (pg_ctlcluster, no systemd). Installs Debian's `postgresql` if missing, creates (or
# starts) the cluster, a role and a database, and with PYTHON given installs psycopg2-binary into
# that interpreter if it cannot import psycopg2 (SQLAlchemy's postgresql+psycopg2 driver).
# Idempotent. The last line printed is the storage URL:  storage: postgresql+psycopg2://...
# Environment knobs: FPID_PG_USER (fpid)  FPID_PG_PASSWORD (fpid)  FPID_PG_DB (fpid_optuna)
#   FPID_PG_CLUSTER (main)  FPID_PG_TIMEOUT (60)  FPID_PG_URL_FILE (also write the URL there)
# Must run as root. Stop it with postgres-down.sh.
set -euo pipefail

PY=${1:-}
PGUSER_=${FPID_PG_USER:-fpid}
PGPASS_=${FPID_PG_PASSWORD:-fpid}
PGDB_=${FPID_PG_DB:-fpid_optuna}
CL=${FPID_PG_CLUSTER:-main}
TIMEOUT=${FPID_PG_TIMEOUT:-60}
T0=$SECONDS

say() { printf 'postgres-up: %s\n' "$*"; }
die() {
    printf 'postgres-up: FAILED: %s\n' "$1" >&2
    shift
    for f in "$@"; do [[ -f $f ]] && { printf -- '--- last lines of %s:\n' "$f" >&2; tail -n 15 "$f" >&2; }; done
    exit 1
}
[[ $(id -u) == 0 ]] || die "must run as root"
[[ $PGUSER_ =~ ^[a-z_][a-z0-9_]*$ && $PGDB_ =~ ^[a-z_][a-z0-9_]*$ ]] || die "FPID_PG_USER/FPID_PG_DB: lower-case identifiers only"
[[ $PGPASS_ != *"'"* ]] || die "FPID_PG_PASSWORD must not contain a quote"

if dpkg-query -W -f='${Status}' postgresql 2>/dev/null | grep -q 'install ok installed'; then
    say "postgresql already installed"
else
    say "installing postgresql (apt-get)"
    made_policy=
    if [[ ! -e /usr/sbin/policy-rc.d ]]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d && chmod 755 /usr/sbin/policy-rc.d && made_policy=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq >/tmp/postgres-up.apt.log 2>&1 || die "apt-get update failed" /tmp/postgres-up.apt.log
    apt-get install -y -qq --no-install-recommends postgresql >>/tmp/postgres-up.apt.log 2>&1 \
        || { [[ -n $made_policy ]] && rm -f /usr/sbin/policy-rc.d; die "apt-get install postgresql failed" /tmp/postgres-up.apt.log; }
    [[ -n $made_policy ]] && rm -f /usr/sbin/policy-rc.d
    say "installed in $((SECONDS - T0)) s"
fi

# the newest server version installed
V=$(ls /usr/lib/postgresql 2>/dev/null | sort -n | tail -n 1)
[[ -n $V && -x /usr/lib/postgresql/$V/bin/postgres ]] || die "no PostgreSQL server binary under /usr/lib/postgresql"
if ! pg_lsclusters -h 2>/dev/null | awk -v v="$V" -v c="$CL" '$1 == v && $2 == c {f=1} END {exit !f}'; then
    say "creating cluster $V/$CL"
    pg_createcluster "$V" "$CL" >/tmp/postgres-up.create.log 2>&1 || die "pg_createcluster $V $CL failed" /tmp/postgres-up.create.log
fi
line=$(pg_lsclusters -h | awk -v v="$V" -v c="$CL" '$1 == v && $2 == c')
PORT=$(awk '{print $3}' <<<"$line")
LOGF=$(awk '{print $7}' <<<"$line")
install -d -o postgres -g postgres -m 2775 /run/postgresql
if [[ $(awk '{print $4}' <<<"$line") == online ]]; then
    say "server $V/$CL already running on port $PORT"
else
    say "starting server $V/$CL on port $PORT"
    pg_ctlcluster "$V" "$CL" start >/tmp/postgres-up.start.log 2>&1 || die "pg_ctlcluster $V $CL start failed" /tmp/postgres-up.start.log "$LOGF"
fi
end=$((SECONDS + TIMEOUT))
until pg_isready -q -h 127.0.0.1 -p "$PORT"; do
    ((SECONDS < end)) || die "server not accepting connections on 127.0.0.1:$PORT after ${TIMEOUT}s" "$LOGF"
    sleep 0.3
done

# role and database (password login over TCP: Debian's pg_hba.conf allows scram-sha-256 on 127.0.0.1)
runuser -u postgres -- psql -q -X -v ON_ERROR_STOP=1 -p "$PORT" -d postgres >/dev/null <<EOF || die "creating role $PGUSER_ / database $PGDB_ failed"
SELECT format('CREATE ROLE %I LOGIN', '$PGUSER_') WHERE NOT EXISTS (SELECT FROM pg_roles WHERE rolname = '$PGUSER_')\gexec
ALTER ROLE $PGUSER_ LOGIN PASSWORD '$PGPASS_';
SELECT format('CREATE DATABASE %I OWNER %I', '$PGDB_', '$PGUSER_') WHERE NOT EXISTS (SELECT FROM pg_database WHERE datname = '$PGDB_')\gexec
EOF
PGPASSWORD=$PGPASS_ psql -q -X -h 127.0.0.1 -p "$PORT" -U "$PGUSER_" -d "$PGDB_" -c 'SELECT 1' >/dev/null \
    || die "cannot log in as $PGUSER_ to $PGDB_ on 127.0.0.1:$PORT" "$LOGF"

if [[ -n $PY ]]; then
    [[ -x $PY ]] || die "python '$PY' is not executable"
    if "$PY" -c 'import psycopg2' 2>/dev/null; then
        say "psycopg2 already importable by $PY"
    else
        say "installing psycopg2-binary into $PY"
        "$PY" -m pip install --quiet psycopg2-binary >/tmp/postgres-up.pip.log 2>&1 || die "pip install psycopg2-binary failed" /tmp/postgres-up.pip.log
    fi
fi

URL="postgresql+psycopg2://$PGUSER_:$PGPASS_@127.0.0.1:$PORT/$PGDB_"
[[ -n ${FPID_PG_URL_FILE:-} ]] && printf '%s\n' "$URL" >"$FPID_PG_URL_FILE"
say "ready in $((SECONDS - T0)) s"
echo "storage: $URL"
