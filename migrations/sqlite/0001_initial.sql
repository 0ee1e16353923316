-- routelore schema, SQLite flavour. Timestamps are Unix milliseconds; JSON is stored as TEXT.

CREATE TABLE history_routes (
    route_id          TEXT PRIMARY KEY,
    station_code      TEXT NOT NULL,
    route_date        TEXT,
    label             TEXT,
    stop_count        INTEGER NOT NULL,
    has_travel_times  BOOLEAN NOT NULL,
    content           TEXT NOT NULL,
    created_at_ms     INTEGER NOT NULL,
    updated_at_ms     INTEGER NOT NULL
);
CREATE INDEX history_routes_station_date ON history_routes (station_code, route_date);

CREATE TABLE models (
    version         INTEGER PRIMARY KEY AUTOINCREMENT,
    created_at_ms   INTEGER NOT NULL,
    format_version  INTEGER NOT NULL,
    job_id          TEXT,
    metadata        TEXT NOT NULL,
    metrics         TEXT NOT NULL,
    artifact        TEXT NOT NULL,
    active          BOOLEAN NOT NULL DEFAULT FALSE
);
-- At most one active model, enforced by the database.
CREATE UNIQUE INDEX models_one_active ON models (active) WHERE active;

CREATE TABLE training_jobs (
    id                TEXT PRIMARY KEY,
    status            TEXT NOT NULL,
    request           TEXT NOT NULL,
    progress          TEXT NOT NULL,
    metrics           TEXT,
    model_version     INTEGER,
    error             TEXT,
    attempts          INTEGER NOT NULL DEFAULT 0,
    cancel_requested  BOOLEAN NOT NULL DEFAULT FALSE,
    created_at_ms     INTEGER NOT NULL,
    started_at_ms     INTEGER,
    finished_at_ms    INTEGER,
    updated_at_ms     INTEGER NOT NULL
);
CREATE INDEX training_jobs_status ON training_jobs (status, created_at_ms);

CREATE TABLE idempotency_keys (
    idempotency_key  TEXT PRIMARY KEY,
    request          TEXT NOT NULL,
    job_id           TEXT NOT NULL,
    created_at_ms    INTEGER NOT NULL
);
