-- Job leases. A replica that claims a job writes its per-process id (`lease_owner`) and
-- keeps pushing `lease_expires_at_ms` (Unix ms) forward while it runs the job; a `running`
-- job whose lease has passed (or that has none: rows from before leases) belongs to a
-- replica that is gone, and any replica may recover it. Every write of a running job is
-- conditional on (lease_owner, attempts), so a replica that lost its claim changes nothing.
ALTER TABLE training_jobs ADD COLUMN lease_owner TEXT;
ALTER TABLE training_jobs ADD COLUMN lease_expires_at_ms INTEGER;
