//! Reading stored history a route at a time: the pages `GET /history` lists (summaries,
//! without the routes' content) and the one route `GET /history/{route_id}` shows.

use super::*;

/// Which routes a page lists, and where it starts.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HistoryQuery {
    pub station: Option<String>,
    /// `YYYY-MM-DD`, inclusive.
    pub from_date: Option<String>,
    /// `YYYY-MM-DD`, inclusive.
    pub to_date: Option<String>,
    /// The routes after this one in the listing's order (the previous page's last).
    pub after: Option<HistoryKey>,
    pub limit: usize,
}

/// Where a route stands in the listing: newest date first, then route id; a route without
/// a date after every dated one (its date sorts as the empty text, below any `YYYY-MM-DD`).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct HistoryKey {
    /// `YYYY-MM-DD`, or `None` for a route stored without a date.
    pub date: Option<String>,
    pub route_id: String,
}

/// One page of route summaries, newest first (see [`HistoryKey`]).
#[derive(Debug, Clone, PartialEq)]
pub struct HistoryPage {
    pub routes: Vec<HistorySummary>,
    /// The last route of this page when more routes follow it.
    pub next_after: Option<HistoryKey>,
}

/// A stored route without its content.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct HistorySummary {
    pub route_id: String,
    pub station_code: String,
    pub date: Option<String>,
    pub label: Option<String>,
    pub stop_count: i64,
    pub has_travel_times: bool,
    /// `request`, `osrm`, or `null` without travel times (openapi's StoredTravelTimeSource).
    pub travel_time_source: Option<StoredTimes>,
}

type SummaryTuple = (
    String,
    String,
    Option<String>,
    Option<String>,
    i64,
    bool,
    Option<String>,
);

impl From<SummaryTuple> for HistorySummary {
    fn from(t: SummaryTuple) -> Self {
        HistorySummary {
            route_id: t.0,
            station_code: t.1,
            date: t.2,
            label: t.3,
            stop_count: t.4,
            has_travel_times: t.5,
            travel_time_source: t.6.as_deref().and_then(StoredTimes::parse),
        }
    }
}

impl Store {
    /// One page of the routes matching `query`, newest first. Keyed by the last route's
    /// (date, route id), not an offset, so a route stored while a client pages through
    /// neither repeats nor hides another. `COALESCE(route_date, '')` makes an undated
    /// route's place the same on both databases (SQLite sorts NULL first and PostgreSQL
    /// last); the `history_routes_newest` index (migration 4) is on that expression in this
    /// order, and the (station, date) index serves the filters.
    pub async fn history_page(&self, query: &HistoryQuery) -> Result<HistoryPage, StoreError> {
        const SQL: &str = "SELECT route_id, station_code, route_date, label, stop_count, \
             has_travel_times, travel_time_source FROM history_routes \
             WHERE ($1 IS NULL OR station_code = $1) \
             AND ($2 IS NULL OR route_date >= $2) AND ($3 IS NULL OR route_date <= $3) \
             AND ($4 IS NULL OR COALESCE(route_date, '') < $4 \
                  OR (COALESCE(route_date, '') = $4 AND route_id > $5)) \
             ORDER BY COALESCE(route_date, '') DESC, route_id LIMIT $6";
        let (after_date, after_id) = match &query.after {
            Some(key) => (
                Some(key.date.clone().unwrap_or_default()),
                Some(key.route_id.clone()),
            ),
            None => (None, None),
        };
        // One more than asked: whether it comes back says whether a next page exists.
        let fetch = i64::try_from(query.limit.saturating_add(1)).unwrap_or(i64::MAX);
        let rows: Vec<SummaryTuple> = with_pool!(self, pool => {
            sqlx::query_as(SQL)
                .bind(&query.station)
                .bind(&query.from_date)
                .bind(&query.to_date)
                .bind(after_date)
                .bind(after_id)
                .bind(fetch)
                .fetch_all(pool)
                .await
        })?;
        let mut routes: Vec<HistorySummary> = rows.into_iter().map(Into::into).collect();
        let next_after = if routes.len() > query.limit {
            routes.truncate(query.limit);
            routes.last().map(|r| HistoryKey {
                date: r.date.clone(),
                route_id: r.route_id.clone(),
            })
        } else {
            None
        };
        Ok(HistoryPage { routes, next_after })
    }

    /// One stored route, content included.
    pub async fn history_route(&self, route_id: &str) -> Result<Option<HistoryRecord>, StoreError> {
        let sql = format!("SELECT {HISTORY_COLUMNS} FROM history_routes WHERE route_id = $1");
        let row: Option<HistoryTuple> = with_pool!(self, pool => {
            sqlx::query_as(&sql).bind(route_id).fetch_optional(pool).await
        })?;
        Ok(row.map(HistoryRecord::from))
    }
}
