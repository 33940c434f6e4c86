# Sourced by .ci/run: a throwaway PostgreSQL cluster for the PostgreSQL pass of the tests.
#
# start_postgres installs Debian's `postgresql` if no server is installed, creates a
# cluster in a temporary directory owned by an unprivileged user (PostgreSQL refuses to
# run as root, and CI is root), starts it on a free port of 127.0.0.1 with trust
# authentication (nothing but this machine's tests reaches it), exports
# BEARING_TRANSFER_TEST_DATABASE_URL for the tests, and stops it and removes it on exit.

pg_user=bt-postgres

start_postgres() {
    if ! compgen -G '/usr/lib/postgresql/*/bin/initdb' >/dev/null; then
        apt-get update
        DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends postgresql
    fi
    # Debian installs each major version's server programs beside each other, off PATH.
    pg_bin=$(printf '%s\n' /usr/lib/postgresql/*/bin | sort -V | tail -n1)
    id -u "$pg_user" >/dev/null 2>&1 ||
        useradd --system --no-create-home --shell /usr/sbin/nologin "$pg_user"
    pg_dir=$(mktemp -d "${TMPDIR:-/tmp}/bt-postgres.XXXXXX")
    chown "$pg_user" "$pg_dir"
    pg_port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    # C locale: text sorts byte-wise, as in SQLite (the schema says so too, per column).
    runuser -u "$pg_user" -- "$pg_bin/initdb" --pgdata="$pg_dir/data" --username=postgres \
        --auth=trust --encoding=UTF8 --locale=C >"$pg_dir/initdb.log"
    trap stop_postgres EXIT
    # fsync off: the cluster is thrown away after the run, and on CI's two cores the
    # API tests' many small commits would otherwise wait for the disk. Enough connections
    # for the parallel tests' servers (each pools up to 8, its job listener among them).
    # The server's log says why it did not start, if it does not.
    runuser -u "$pg_user" -- "$pg_bin/pg_ctl" --pgdata="$pg_dir/data" --log="$pg_dir/server.log" \
        --wait --options="-c listen_addresses=127.0.0.1 -c port=$pg_port \
        -c unix_socket_directories=$pg_dir -c fsync=off -c max_connections=400" start ||
        { cat "$pg_dir/server.log" >&2; return 1; }
    export BEARING_TRANSFER_TEST_DATABASE_URL="postgres://postgres@127.0.0.1:$pg_port/postgres"
}

stop_postgres() {
    if [ -n "${pg_dir:-}" ] && [ -d "$pg_dir/data" ]; then
        runuser -u "$pg_user" -- "$pg_bin/pg_ctl" --pgdata="$pg_dir/data" --mode=fast \
            --wait stop || true
        rm -rf "$pg_dir"
    fi
}
