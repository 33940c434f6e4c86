# bearing-transfer: the HTTP service with its in-process workers.
#
#   docker build --build-arg BEARING_TRANSFER_GIT_COMMIT=$(git rev-parse --short=12 HEAD) \
#       -t bearing-transfer .
#   docker run -p 8080:8080 -v bearing-transfer-data:/data bearing-transfer --demo
#
# The first start on an empty volume prints `admin token: …` in the container's log.
# Arguments after the image name are passed to `bearing-transfer serve`.

# The Rust release rust-toolchain.toml names (the file itself stays out: the image has it).
FROM rust:1.95-bookworm AS builder
WORKDIR /src
# Results record the commit they were computed with; .git is not in the build context.
ARG BEARING_TRANSFER_GIT_COMMIT=unknown
ENV BEARING_TRANSFER_GIT_COMMIT=${BEARING_TRANSFER_GIT_COMMIT}
COPY Cargo.toml Cargo.lock build.rs ./
COPY src ./src
COPY migrations ./migrations
# Declared bench targets must exist for the manifest to load.
COPY benches ./benches
RUN cargo build --release --locked --bin bearing-transfer

FROM debian:bookworm-slim
# curl for the health check only.
RUN apt-get update \
    && apt-get install -y --no-install-recommends ca-certificates curl \
    && rm -rf /var/lib/apt/lists/*
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home bearing \
    && mkdir -p /data \
    && chown bearing:bearing /data
COPY --from=builder /src/target/release/bearing-transfer /usr/local/bin/bearing-transfer
ENV BEARING_TRANSFER_DATA_DIR=/data \
    BEARING_TRANSFER_LISTEN=0.0.0.0:8080
VOLUME ["/data"]
USER bearing
EXPOSE 8080
# Readiness, not mere liveness: unhealthy while the database does not answer or the data
# volume has less than --min-free-space free (uploads would get 507). Checks the port
# above; if you change BEARING_TRANSFER_LISTEN, override the health check.
HEALTHCHECK --interval=30s --timeout=3s --start-period=15s --retries=3 \
    CMD curl -fsS http://127.0.0.1:8080/readyz || exit 1
ENTRYPOINT ["bearing-transfer", "serve"]
