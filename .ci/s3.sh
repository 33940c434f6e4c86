# Sourced by .ci/run: a throwaway S3-compatible server for the object store pass of the
# tests.
#
# start_s3 installs moto's server (PyPI, pinned in tests/s3/requirements.txt) into a
# virtual environment, starts it on a free port of 127.0.0.1 (in memory: nothing is
# written to disk, and nothing but this machine's tests reaches it), creates the test
# bucket, exports the AWS_* settings that the object_store crate reads and
# BEARING_TRANSFER_TEST_BLOB_STORE for the tests, and stops the server on exit (after
# whatever the EXIT trap did before).

start_s3() {
    s3_venv=$(pwd)/target/s3-venv
    python3 -m venv "$s3_venv"
    "$s3_venv/bin/pip" install --quiet --disable-pip-version-check -r tests/s3/requirements.txt
    s3_port=$(python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
    s3_log=$(mktemp "${TMPDIR:-/tmp}/bt-s3.XXXXXX.log")
    "$s3_venv/bin/moto_server" -H 127.0.0.1 -p "$s3_port" >"$s3_log" 2>&1 &
    s3_pid=$!
    local previous
    previous=$(trap -p EXIT | sed -E "s/^trap -- '(.*)' EXIT$/\1/")
    trap "stop_s3${previous:+; $previous}" EXIT
    local bucket=bt-test created=
    # Creating the bucket is also the check that the server answers (within 20 s).
    for _ in $(seq 100); do
        if python3 -c 'import sys, urllib.request
urllib.request.urlopen(urllib.request.Request(sys.argv[1], method="PUT"), timeout=2)' \
            "http://127.0.0.1:$s3_port/$bucket" 2>/dev/null; then
            created=yes
            break
        fi
        kill -0 "$s3_pid" 2>/dev/null || break
        sleep 0.2
    done
    if [ -z "$created" ]; then
        echo "the S3 test server on port $s3_port did not create the bucket $bucket:" >&2
        cat "$s3_log" >&2
        return 1
    fi
    export AWS_ENDPOINT="http://127.0.0.1:$s3_port"
    export AWS_ALLOW_HTTP=true
    export AWS_DEFAULT_REGION=us-east-1
    # moto takes any credentials; object_store signs every request with them.
    export AWS_ACCESS_KEY_ID=bt-test
    export AWS_SECRET_ACCESS_KEY=bt-test
    export BEARING_TRANSFER_TEST_BLOB_STORE="s3://$bucket"
}

stop_s3() {
    if [ -n "${s3_pid:-}" ]; then
        kill "$s3_pid" 2>/dev/null || true
        wait "$s3_pid" 2>/dev/null || true
        s3_pid=
    fi
}
