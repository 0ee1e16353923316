-- Per-station training tasks. A claimed job is planned once: its stations become one task
-- each (the station models are independent), and `plan` (JSON: the job's model parameters
-- and what planning counted) is set in the same transaction, which also ends the job's own
-- lease: from then on the tasks carry the leases. A task is claimed, leased, renewed and
-- fenced as jobs are (lease_owner, attempts); `replica` keeps the last claimer's id after
-- the lease ends. `result` is the station's trained model (JSON) once it succeeded; the
-- transaction that ends a job's last task assembles and publishes the model.
ALTER TABLE training_jobs ADD COLUMN plan TEXT;
CREATE TABLE training_tasks (
    job_id               TEXT NOT NULL REFERENCES training_jobs (id),
    station_code         TEXT NOT NULL,
    status               TEXT NOT NULL,
    planned_calls        INTEGER NOT NULL,
    attempts             INTEGER NOT NULL DEFAULT 0,
    lease_owner          TEXT,
    lease_expires_at_ms  INTEGER,
    replica              TEXT,
    progress             TEXT NOT NULL,
    result               TEXT,
    error                TEXT,
    created_at_ms        INTEGER NOT NULL,
    started_at_ms        INTEGER,
    finished_at_ms       INTEGER,
    updated_at_ms        INTEGER NOT NULL,
    PRIMARY KEY (job_id, station_code)
);
CREATE INDEX training_tasks_status ON training_tasks (status, created_at_ms);
