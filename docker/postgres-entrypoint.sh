#!/bin/sh
# The compose profile's PostgreSQL: on first start, a cluster whose superuser is `swarmevo` with the password
# in POSTGRES_PASSWORD (scram-sha-256 for every TCP connection, nothing without a password) and a database
# `swarmevo`; then the server, on POSTGRES_LISTEN (default every address of the container's network) and
# POSTGRES_PORT (5432).
set -eu
BIN=$(ls -d /usr/lib/postgresql/*/bin | tail -n 1)
if [ ! -s "$PGDATA/PG_VERSION" ]; then
    if [ -z "${POSTGRES_PASSWORD:-}" ]; then
        echo "set POSTGRES_PASSWORD, the swarmevo role's password: export POSTGRES_PASSWORD=\$(python3 -c 'import secrets; print(secrets.token_urlsafe(24))')" >&2
        exit 2
    fi
    pwfile=$(mktemp)
    trap 'rm -f "$pwfile"' EXIT  # gone even when initdb fails
    printf '%s' "$POSTGRES_PASSWORD" > "$pwfile"
    "$BIN/initdb" -D "$PGDATA" -U swarmevo --pwfile="$pwfile" --auth=scram-sha-256 -E UTF8 --locale=C.UTF-8 >/dev/null
    rm -f "$pwfile"
    echo "host all all all scram-sha-256" >> "$PGDATA/pg_hba.conf"
    echo "CREATE DATABASE swarmevo OWNER swarmevo;" | "$BIN/postgres" --single -D "$PGDATA" -j postgres >/dev/null
    echo "made the cluster in $PGDATA: role swarmevo, database swarmevo"
fi
exec "$BIN/postgres" -D "$PGDATA" -c listen_addresses="${POSTGRES_LISTEN:-*}" -p "${POSTGRES_PORT:-5432}" \
    -c unix_socket_directories=/tmp
