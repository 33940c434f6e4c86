-- Initial schema of the PostgreSQL backend: one consolidated migration that reaches the
-- schema SQLite reaches through migrations/sqlite/0001..0007 (the column comments are
-- there). Later changes come as migrations of their own in both directories.
--
-- The same column types as SQLite's, so both backends decode rows the same way
-- (src/service/storage/rows.rs): ids are TEXT (UUIDs), instants BIGINT milliseconds since
-- the Unix epoch (UTC), documents TEXT holding JSON, booleans BOOLEAN. Every integer is
-- BIGINT (SQLite's INTEGER is 64-bit; PostgreSQL's is not). Text compares and sorts
-- byte-wise (COLLATE "C"), as in SQLite, whatever the database's locale, so lists come
-- in the same order on both.

CREATE TABLE tokens (
    id            TEXT COLLATE "C" PRIMARY KEY,
    name          TEXT COLLATE "C" NOT NULL,
    role          TEXT COLLATE "C" NOT NULL
                  CHECK (role IN ('reader', 'surveyor', 'net-admin', 'admin')),
    secret_sha256 TEXT COLLATE "C" NOT NULL UNIQUE,
    created_at    BIGINT NOT NULL,
    created_by    TEXT COLLATE "C" NOT NULL,
    revoked_at    BIGINT
);

CREATE TABLE net_lineages (
    id         TEXT COLLATE "C" PRIMARY KEY,
    name       TEXT COLLATE "C" NOT NULL UNIQUE,
    created_at BIGINT NOT NULL
);

CREATE TABLE net_versions (
    id            TEXT COLLATE "C" PRIMARY KEY,
    lineage_id    TEXT COLLATE "C" NOT NULL REFERENCES net_lineages (id),
    revision      BIGINT NOT NULL CHECK (revision >= 1),
    name          TEXT COLLATE "C" NOT NULL,
    description   TEXT COLLATE "C" NOT NULL,
    supersedes_id TEXT COLLATE "C" UNIQUE REFERENCES net_versions (id),
    points        TEXT COLLATE "C" NOT NULL,
    point_count   BIGINT NOT NULL,
    points_sha256 TEXT COLLATE "C" NOT NULL,
    created_at    BIGINT NOT NULL,
    created_by    TEXT COLLATE "C" NOT NULL,
    UNIQUE (lineage_id, revision),
    UNIQUE (lineage_id, name),
    CHECK ((revision = 1) = (supersedes_id IS NULL))
);

CREATE TABLE campaigns (
    id                  TEXT COLLATE "C" PRIMARY KEY,
    name                TEXT COLLATE "C" NOT NULL UNIQUE,
    site                TEXT COLLATE "C" NOT NULL,
    description         TEXT COLLATE "C" NOT NULL,
    head_latitude_deg   DOUBLE PRECISION NOT NULL,
    head_longitude_deg  DOUBLE PRECISION NOT NULL,
    head_height_m       DOUBLE PRECISION NOT NULL,
    net_lineage_id      TEXT COLLATE "C" REFERENCES net_lineages (id),
    net_version_id      TEXT COLLATE "C" REFERENCES net_versions (id),
    created_at          BIGINT NOT NULL,
    created_by          TEXT COLLATE "C" NOT NULL,
    navigation          TEXT COLLATE "C" NOT NULL DEFAULT '{}',
    navigation_revision BIGINT NOT NULL DEFAULT 0,
    archived_at         BIGINT,
    archived_by         TEXT COLLATE "C",
    CHECK ((net_lineage_id IS NULL) <> (net_version_id IS NULL))
);
CREATE INDEX campaigns_by_lineage ON campaigns (net_lineage_id);

CREATE TABLE files (
    id              TEXT COLLATE "C" PRIMARY KEY,
    campaign_id     TEXT COLLATE "C" NOT NULL REFERENCES campaigns (id),
    kind            TEXT COLLATE "C" NOT NULL CHECK (kind IN ('imu', 'protocol', 'attitude')),
    filename        TEXT COLLATE "C",
    media_type      TEXT COLLATE "C" NOT NULL,
    size_bytes      BIGINT NOT NULL CHECK (size_bytes >= 0),
    sha256          TEXT COLLATE "C" NOT NULL,
    detected_format TEXT COLLATE "C",
    analysis_state  TEXT COLLATE "C" NOT NULL
                    CHECK (analysis_state IN ('not_applicable', 'pending', 'valid', 'invalid')),
    analysis        TEXT COLLATE "C",
    uploaded_at     BIGINT NOT NULL,
    uploaded_by     TEXT COLLATE "C" NOT NULL,
    retired_at      BIGINT,
    retired_by      TEXT COLLATE "C",
    UNIQUE (campaign_id, kind, sha256)
);
CREATE INDEX files_by_campaign ON files (campaign_id, kind, uploaded_at);

CREATE TABLE jobs (
    id                TEXT COLLATE "C" PRIMARY KEY,
    kind              TEXT COLLATE "C" NOT NULL,
    payload           TEXT COLLATE "C" NOT NULL,
    state             TEXT COLLATE "C" NOT NULL
                      CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    attempts          BIGINT NOT NULL CHECK (attempts >= 0),
    max_attempts      BIGINT NOT NULL CHECK (max_attempts >= 1),
    run_after         BIGINT NOT NULL,
    lease_owner       TEXT COLLATE "C",
    lease_expires_at  BIGINT,
    cancel_requested  BOOLEAN NOT NULL,
    progress_fraction DOUBLE PRECISION NOT NULL,
    progress_message  TEXT COLLATE "C" NOT NULL,
    last_error        TEXT COLLATE "C",
    idempotency_key   TEXT COLLATE "C" UNIQUE,
    request_sha256    TEXT COLLATE "C",
    campaign_id       TEXT COLLATE "C" REFERENCES campaigns (id),
    file_id           TEXT COLLATE "C" REFERENCES files (id),
    created_by        TEXT COLLATE "C" NOT NULL,
    created_at        BIGINT NOT NULL,
    updated_at        BIGINT NOT NULL,
    started_at        BIGINT,
    finished_at       BIGINT
);
CREATE INDEX jobs_claimable ON jobs (state, run_after);
CREATE INDEX jobs_by_campaign ON jobs (campaign_id, created_at);
-- What SQLite finds through its automatic indexes or scans cheaply: the jobs of a file
-- (reconciliation, settling abandoned decodes).
CREATE INDEX jobs_by_file ON jobs (file_id);

CREATE TABLE navigations (
    id               TEXT COLLATE "C" PRIMARY KEY,
    cache_key        TEXT COLLATE "C" NOT NULL UNIQUE,
    imu_file_id      TEXT COLLATE "C" NOT NULL REFERENCES files (id),
    imu_sha256       TEXT COLLATE "C" NOT NULL,
    job_id           TEXT COLLATE "C" NOT NULL REFERENCES jobs (id),
    parameters       TEXT COLLATE "C" NOT NULL,
    software_version TEXT COLLATE "C" NOT NULL,
    sample_count     BIGINT NOT NULL CHECK (sample_count >= 0),
    travel_count     BIGINT NOT NULL CHECK (travel_count >= 0),
    stops            TEXT COLLATE "C" NOT NULL,
    solution         TEXT COLLATE "C" NOT NULL,
    created_at       BIGINT NOT NULL,
    unreadable       TEXT COLLATE "C"
);
CREATE INDEX navigations_by_file ON navigations (imu_sha256, created_at);

CREATE TABLE evaluations (
    id                     TEXT COLLATE "C" PRIMARY KEY,
    campaign_id            TEXT COLLATE "C" NOT NULL REFERENCES campaigns (id),
    job_id                 TEXT COLLATE "C" NOT NULL UNIQUE REFERENCES jobs (id),
    sequence               BIGINT NOT NULL CHECK (sequence >= 1),
    supersedes_id          TEXT COLLATE "C" UNIQUE REFERENCES evaluations (id),
    net_version_id         TEXT COLLATE "C" NOT NULL REFERENCES net_versions (id),
    net_version_name       TEXT COLLATE "C" NOT NULL,
    protocol_file_id       TEXT COLLATE "C" NOT NULL REFERENCES files (id),
    protocol_sha256        TEXT COLLATE "C" NOT NULL,
    set_measurement_files  TEXT COLLATE "C" NOT NULL,
    heading_source         TEXT COLLATE "C" NOT NULL,
    heading_file_id        TEXT COLLATE "C" REFERENCES files (id),
    heading_sha256         TEXT COLLATE "C" NOT NULL,
    parameters             TEXT COLLATE "C" NOT NULL,
    software_version       TEXT COLLATE "C" NOT NULL,
    trigger_kind           TEXT COLLATE "C" NOT NULL
                           CHECK (trigger_kind IN ('user', 'net_revision')),
    trigger                TEXT COLLATE "C" NOT NULL,
    trigger_net_version_id TEXT COLLATE "C" REFERENCES net_versions (id),
    result                 TEXT COLLATE "C" NOT NULL,
    changes                TEXT COLLATE "C",
    created_at             BIGINT NOT NULL,
    navigation_id          TEXT COLLATE "C" REFERENCES navigations (id),
    navigation_report      TEXT COLLATE "C",
    UNIQUE (campaign_id, sequence),
    CHECK ((sequence = 1) = (supersedes_id IS NULL))
);

-- Every inserted job is announced on the channel the workers LISTEN on
-- (src/service/storage/postgres/mod.rs, JOBS_CHANNEL), so workers in other processes start
-- at once. In the database rather than in each statement that inserts one: no extra round
-- trip per job (a net revision inserts one per campaign), and no insert can forget it.
-- PostgreSQL delivers the notification at commit, and only then, and folds those of one
-- transaction into one.
CREATE FUNCTION announce_job() RETURNS trigger LANGUAGE plpgsql AS $$
BEGIN
    PERFORM pg_notify('bearing_transfer_jobs', '');
    RETURN NULL;
END;
$$;
CREATE TRIGGER jobs_announce AFTER INSERT ON jobs
    FOR EACH ROW EXECUTE FUNCTION announce_job();
