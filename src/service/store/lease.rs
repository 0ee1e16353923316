//! The lease code of the two leased tables, training jobs and their tasks: one claim, one
//! renewal, one progress write and one end, each a statement built from the table's
//! description ([`LeaseTable`]), so a job and a task are fenced by the same rule.
//!
//! Placeholders: a row's key columns come first (`$1`, ...), then the claim's owner and
//! attempt; what a statement writes follows them.

use super::*;
use sqlx::query::Query;
use sqlx::{Database, Encode, Type};

/// A table whose rows runners claim, lease and fence.
pub(super) struct LeaseTable {
    name: &'static str,
    /// The columns that name a row, bound first and in this order.
    key: &'static [&'static str],
    /// A column that also records the claiming replica and keeps it when the lease ends.
    replica: Option<&'static str>,
    /// The text columns a runner's end writes besides the status, bound in this order.
    outputs: &'static [&'static str],
}

pub(super) const JOBS: LeaseTable = LeaseTable {
    name: "training_jobs",
    key: &["id"],
    replica: None,
    outputs: &["error", "metrics", "progress"],
};

pub(super) const TASKS: LeaseTable = LeaseTable {
    name: "training_tasks",
    key: &["job_id", "station_code"],
    replica: Some("replica"),
    outputs: &["result", "error", "progress"],
};

/// Ends a row's lease in a `SET`.
pub(super) const RELEASE: &str = "lease_owner = NULL, lease_expires_at_ms = NULL";

/// A row whose lease is over, or that has none (a row from before leases), with the
/// current time as `$now`.
pub(super) fn lease_over(now: usize) -> String {
    format!("(lease_expires_at_ms IS NULL OR lease_expires_at_ms <= ${now})")
}

/// `now` plus `lease`, in Unix ms.
fn expiry(now: i64, lease: Duration) -> i64 {
    now.saturating_add(i64::try_from(lease.as_millis()).unwrap_or(i64::MAX))
}

impl LeaseTable {
    /// The `WHERE` matching a row by its key.
    fn keyed(&self) -> String {
        let columns = self.key.iter().enumerate();
        let parts: Vec<String> = columns.map(|(i, c)| format!("{c} = ${}", i + 1)).collect();
        parts.join(" AND ")
    }

    /// The placeholder of the claim's owner; its attempt's is the next one.
    fn owner(&self) -> usize {
        self.key.len() + 1
    }

    /// The first placeholder after a claim's (key, owner, attempt).
    fn after_claim(&self) -> usize {
        self.key.len() + 3
    }

    /// The `WHERE` of a write by the runner holding a claim (see [`claimed_query`]).
    pub(super) fn claimed(&self) -> String {
        let owner = self.owner();
        format!(
            "{} AND status = 'running' AND lease_owner = ${owner} AND attempts = ${}",
            self.keyed(),
            owner + 1
        )
    }

    /// Claims a queued row: key, owner, now, lease expiry; returns the new attempt.
    fn claim_sql(&self) -> String {
        let owner = self.owner();
        let (now, expires) = (owner + 1, owner + 2);
        let replica = self
            .replica
            .map_or_else(String::new, |c| format!(", {c} = ${owner}"));
        format!(
            "UPDATE {} SET status = 'running', attempts = attempts + 1, \
             started_at_ms = ${now}, updated_at_ms = ${now}, lease_owner = ${owner}{replica}, \
             lease_expires_at_ms = ${expires} WHERE {} AND status = 'queued' RETURNING attempts",
            self.name,
            self.keyed()
        )
    }

    /// Extends a claim's lease: the claim, then the new expiry.
    fn renew_sql(&self) -> String {
        let expires = self.after_claim();
        let claimed = self.claimed();
        format!(
            "UPDATE {} SET lease_expires_at_ms = ${expires} WHERE {claimed}",
            self.name
        )
    }

    /// Writes a running row's progress: the claim, then the progress and now.
    fn progress_sql(&self) -> String {
        let progress = self.after_claim();
        let claimed = self.claimed();
        format!(
            "UPDATE {} SET progress = ${progress}, updated_at_ms = ${} WHERE {claimed}",
            self.name,
            progress + 1
        )
    }

    /// Ends a row as its runner says, releasing its lease: the claim, then the status, the
    /// outputs, the finish time (none when requeued), now, and 1 to give the attempt back
    /// (requeued) or 0.
    pub(super) fn end_sql(&self) -> String {
        let status = self.after_claim();
        let outputs = self.outputs.iter().enumerate();
        let outputs: Vec<String> = outputs
            .map(|(i, c)| format!("{c} = ${}", status + 1 + i))
            .collect();
        let finished = status + 1 + self.outputs.len();
        format!(
            "UPDATE {} SET status = ${status}, {}, finished_at_ms = ${finished}, \
             updated_at_ms = ${}, {RELEASE}, attempts = attempts - ${} WHERE {}",
            self.name,
            outputs.join(", "),
            finished + 1,
            finished + 2,
            self.claimed()
        )
    }

    /// Ends the leases a replica holds now (`$1` its id); the rows stay `running`, for the
    /// next recovery to requeue or fail at once.
    fn end_leases_sql(&self) -> String {
        format!(
            "UPDATE {} SET lease_expires_at_ms = 0 WHERE status = 'running' AND lease_owner = $1",
            self.name
        )
    }
}

/// A runner's claim on a row of a leased table.
pub(super) trait Claim {
    const TABLE: LeaseTable;
    /// The row's key, in the order of the table's key columns.
    fn key(&self) -> Vec<&str>;
    fn owner(&self) -> &str;
    fn attempt(&self) -> i64;
}

impl Claim for JobClaim {
    const TABLE: LeaseTable = JOBS;
    fn key(&self) -> Vec<&str> {
        vec![&self.job_id]
    }
    fn owner(&self) -> &str {
        &self.owner
    }
    fn attempt(&self) -> i64 {
        self.attempt
    }
}

impl Claim for TaskClaim {
    const TABLE: LeaseTable = TASKS;
    fn key(&self) -> Vec<&str> {
        vec![&self.job_id, &self.station]
    }
    fn owner(&self) -> &str {
        &self.owner
    }
    fn attempt(&self) -> i64 {
        self.attempt
    }
}

/// `sql` bound to a claim (its key, owner and attempt); its `WHERE` ends in
/// [`LeaseTable::claimed`].
pub(super) fn claimed_query<'q, DB, C>(
    sql: &'q str,
    claim: &'q C,
) -> Query<'q, DB, <DB as Database>::Arguments<'q>>
where
    DB: Database,
    C: Claim,
    &'q str: Encode<'q, DB> + Type<DB>,
    i64: Encode<'q, DB> + Type<DB>,
{
    let mut query = sqlx::query(sql);
    for part in claim.key() {
        query = query.bind(part);
    }
    query.bind(claim.owner()).bind(claim.attempt())
}

/// How a runner ends its row, bound after the claim by [`LeaseTable::end_sql`].
pub(super) struct LeaseEnd<'a> {
    pub(super) status: JobStatus,
    /// The table's output columns' values, in its order.
    pub(super) outputs: [Option<&'a str>; 3],
    pub(super) now: i64,
}

/// [`LeaseTable::end_sql`] bound to a claim and its end.
pub(super) fn ended_query<'q, DB, C>(
    sql: &'q str,
    claim: &'q C,
    end: &LeaseEnd<'q>,
) -> Query<'q, DB, <DB as Database>::Arguments<'q>>
where
    DB: Database,
    C: Claim,
    &'q str: Encode<'q, DB> + Type<DB>,
    Option<&'q str>: Encode<'q, DB> + Type<DB>,
    i64: Encode<'q, DB> + Type<DB>,
    Option<i64>: Encode<'q, DB> + Type<DB>,
{
    let requeued = end.status == JobStatus::Queued;
    let mut query = claimed_query(sql, claim).bind(end.status.as_str());
    for output in end.outputs {
        query = query.bind(output);
    }
    query
        .bind((!requeued).then_some(end.now))
        .bind(end.now)
        .bind(i64::from(requeued))
}

impl Store {
    /// Claims a queued row of `table` (named by `key`) for replica `owner` with a lease of
    /// `lease`: its new attempt, or `None` when it is not queued any more.
    pub(super) async fn claim_row(
        &self,
        table: &LeaseTable,
        key: &[&str],
        owner: &str,
        lease: Duration,
    ) -> Result<Option<i64>, StoreError> {
        let now = now_ms();
        let sql = table.claim_sql();
        let row: Option<(i64,)> = with_pool!(self, pool => {
            let mut query = sqlx::query_as(&sql);
            for part in key {
                query = query.bind(*part);
            }
            query
                .bind(owner)
                .bind(now)
                .bind(expiry(now, lease))
                .fetch_optional(pool)
                .await
        })?;
        Ok(row.map(|(attempt,)| attempt))
    }

    /// Extends a claim's lease to `lease` from now; false when the claim is no longer the
    /// row's.
    pub(super) async fn renew_claim<C: Claim>(
        &self,
        claim: &C,
        lease: Duration,
    ) -> Result<bool, StoreError> {
        let sql = C::TABLE.renew_sql();
        let done = with_pool!(self, pool => {
            claimed_query(&sql, claim)
                .bind(expiry(now_ms(), lease))
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(done == 1)
    }

    /// Writes a claimed row's progress; false when the claim is no longer the row's.
    pub(super) async fn claimed_progress<C: Claim>(
        &self,
        claim: &C,
        progress: &str,
    ) -> Result<bool, StoreError> {
        let sql = C::TABLE.progress_sql();
        let done = with_pool!(self, pool => {
            claimed_query(&sql, claim)
                .bind(progress)
                .bind(now_ms())
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(done == 1)
    }

    /// Ends the leases held under `owner` now in `table`; returns how many.
    pub(super) async fn end_leases_in(
        &self,
        table: &LeaseTable,
        owner: &str,
    ) -> Result<u64, StoreError> {
        let sql = table.end_leases_sql();
        let done = with_pool!(self, pool => {
            sqlx::query(&sql)
                .bind(owner)
                .execute(pool)
                .await
                .map(|r| r.rows_affected())
        })?;
        Ok(done)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    // Each table's statements spelled out: callers bind in this placeholder order.
    #[test]
    fn the_statements_are_those_of_each_table() {
        let statements = [
            (
                JOBS.claim_sql(),
                "UPDATE training_jobs SET status = 'running', attempts = attempts + 1, \
                 started_at_ms = $3, updated_at_ms = $3, lease_owner = $2, \
                 lease_expires_at_ms = $4 WHERE id = $1 AND status = 'queued' RETURNING attempts",
            ),
            (
                TASKS.claim_sql(),
                "UPDATE training_tasks SET status = 'running', attempts = attempts + 1, \
                 started_at_ms = $4, updated_at_ms = $4, lease_owner = $3, replica = $3, \
                 lease_expires_at_ms = $5 WHERE job_id = $1 AND station_code = $2 \
                 AND status = 'queued' RETURNING attempts",
            ),
            (
                TASKS.renew_sql(),
                "UPDATE training_tasks SET lease_expires_at_ms = $5 WHERE job_id = $1 AND \
                 station_code = $2 AND status = 'running' AND lease_owner = $3 AND attempts = $4",
            ),
            (
                JOBS.progress_sql(),
                "UPDATE training_jobs SET progress = $4, updated_at_ms = $5 WHERE id = $1 AND \
                 status = 'running' AND lease_owner = $2 AND attempts = $3",
            ),
            (
                JOBS.end_sql(),
                "UPDATE training_jobs SET status = $4, error = $5, metrics = $6, progress = $7, \
                 finished_at_ms = $8, updated_at_ms = $9, lease_owner = NULL, \
                 lease_expires_at_ms = NULL, attempts = attempts - $10 WHERE id = $1 AND \
                 status = 'running' AND lease_owner = $2 AND attempts = $3",
            ),
            (
                TASKS.end_sql(),
                "UPDATE training_tasks SET status = $5, result = $6, error = $7, progress = $8, \
                 finished_at_ms = $9, updated_at_ms = $10, lease_owner = NULL, \
                 lease_expires_at_ms = NULL, attempts = attempts - $11 WHERE job_id = $1 AND \
                 station_code = $2 AND status = 'running' AND lease_owner = $3 AND attempts = $4",
            ),
        ];
        for (built, written) in statements {
            assert_eq!(built, written);
        }
    }
}
