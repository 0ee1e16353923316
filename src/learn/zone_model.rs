//! The zone model of one station: label-weighted zone transition counts from driven
//! routes, and the smoothed transition probabilities (docs/method.md, "Transition
//! probabilities"),
//! `p_ab = (N[a][b] + alpha) / (sum_k N[a][k] + alpha * K_a)`, renormalised over the zones
//! of the instance at hand.
//!
//! Beyond the paper ([`Backoff::Hierarchy`]): counts are also kept for the ancestors of
//! every zone id (`D-16.2C` -> `D-16.2` -> `D-16` -> `D`), and the uniform prior of the
//! formula above is replaced by the next coarser level's estimate, recursively (a chain of
//! Dirichlet priors with the same prior mass `alpha * K_a` at every level, the top prior
//! uniform). A parent-level count is shared equally among the instance zones that have that
//! parent, so a row still sums to one. With no data at all a row is uniform, with rich data
//! at the zone level the zone counts dominate, and an unseen zone or transition inherits
//! what is known about its parents. With [`Backoff::None`] the formula is exactly the
//! paper's. Counts are additive, so leave-one-out subtracts a route's own transitions.

use crate::domain::{zone_ancestors, Quality, ZoneId};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

/// Levels of the zone-id hierarchy kept: the zone itself and three ancestors.
pub const LEVELS: usize = 4;

/// Probabilities are floored here so that `-log p` stays finite with `alpha = 0`.
const MIN_PROBABILITY: f64 = 1e-12;

/// The weight v(label) of a route's transitions in the counts; 0 excludes the label.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LabelWeights {
    pub high: f64,
    pub medium: f64,
    pub low: f64,
    /// Routes without a label (e.g. the challenge's evaluation routes).
    pub unlabeled: f64,
}

impl Default for LabelWeights {
    /// The paper found using all routes best: every label weighs 1.
    fn default() -> Self {
        LabelWeights {
            high: 1.0,
            medium: 1.0,
            low: 1.0,
            unlabeled: 1.0,
        }
    }
}

impl LabelWeights {
    pub fn weight(&self, label: Option<Quality>) -> f64 {
        match label {
            Some(Quality::High) => self.high,
            Some(Quality::Medium) => self.medium,
            Some(Quality::Low) => self.low,
            None => self.unlabeled,
        }
    }
}

/// How unseen zones and transitions are estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Backoff {
    /// The paper's formula: an unseen transition gets the pseudo-count `alpha`.
    None,
    /// Back off through the zone-id hierarchy (see the module docs). The default: with the
    /// stage-1 features beyond the paper and validation it improved the held-out zone score
    /// on all three shared stations (docs/research/2026-12-13-learning-core.md).
    #[default]
    Hierarchy,
}

/// The parameters of the probability estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ZoneModelParams {
    /// Pseudo-count per transition (default 0.1), >= 0 ([`super::ModelParams::check`]).
    pub alpha: f64,
    pub labels: LabelWeights,
    pub backoff: Backoff,
}

impl Default for ZoneModelParams {
    fn default() -> Self {
        ZoneModelParams {
            alpha: 0.1,
            labels: LabelWeights::default(),
            backoff: Backoff::default(),
        }
    }
}

/// The key of a zone at a level of the hierarchy: the zone itself at level 0, its
/// `level`-th ancestor above (the topmost one for shallower ids; the station's zone node
/// and flat ids are their own key at every level).
pub fn level_key(zone: &str, level: usize) -> &str {
    if level == 0 {
        return zone;
    }
    let ancestors = zone_ancestors(zone);
    ancestors
        .get(level - 1)
        .or(ancestors.last())
        .copied()
        .unwrap_or(zone)
}

/// A route's own contribution to the counts, keyed like the model's: (level, from, to).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RouteTransitions(HashMap<(u8, u32, u32), f64>);

/// Transition counts of one station, sparse, at every level of the hierarchy.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ZoneModelDoc", into = "ZoneModelDoc")]
pub struct ZoneModel {
    keys: Vec<String>,
    index: HashMap<String, u32>,
    levels: Vec<HashMap<(u32, u32), f64>>,
    /// Routes counted (with a positive weight).
    routes: usize,
}

impl ZoneModel {
    pub fn new() -> Self {
        ZoneModel {
            levels: vec![HashMap::new(); LEVELS],
            ..ZoneModel::default()
        }
    }

    /// Routes counted with a positive weight.
    pub fn routes(&self) -> usize {
        self.routes
    }

    /// The zones (indices into `zones`) that no counted route visited.
    pub fn unseen_zones(&self, zones: &[ZoneId]) -> Vec<usize> {
        let visited: std::collections::HashSet<u32> =
            self.levels[0].keys().flat_map(|&(a, b)| [a, b]).collect();
        (0..zones.len())
            .filter(|&z| {
                !self
                    .index
                    .get(zones[z].as_str())
                    .is_some_and(|id| visited.contains(id))
            })
            .collect()
    }

    /// Adds a zone cycle (station zone node first, the zones in first-visit order; the
    /// return to the station is implied) with weight `weight`. Zero weight adds nothing.
    pub fn add_cycle(&mut self, cycle: &[ZoneId], weight: f64) {
        if weight <= 0.0 || cycle.len() < 2 {
            return;
        }
        self.routes += 1;
        for level in 0..LEVELS {
            for (a, b) in cycle_pairs(cycle, level) {
                let (a, b) = (self.intern(a), self.intern(b));
                *self.levels[level].entry((a, b)).or_insert(0.0) += weight;
            }
        }
    }

    /// What [`ZoneModel::add_cycle`] added for this cycle, for leave-one-out.
    pub fn transitions(&self, cycle: &[ZoneId], weight: f64) -> RouteTransitions {
        let mut out = HashMap::new();
        if weight <= 0.0 || cycle.len() < 2 {
            return RouteTransitions(out);
        }
        for level in 0..LEVELS {
            for (a, b) in cycle_pairs(cycle, level) {
                if let (Some(&a), Some(&b)) = (self.index.get(a), self.index.get(b)) {
                    *out.entry((level as u8, a, b)).or_insert(0.0) += weight;
                }
            }
        }
        RouteTransitions(out)
    }

    /// The count N[a][b] at a level (0 when unseen).
    pub fn count(&self, level: usize, from: &str, to: &str) -> f64 {
        match (self.index.get(from), self.index.get(to)) {
            (Some(&a), Some(&b)) => self.count_ids(level, a, b, None),
            _ => 0.0,
        }
    }

    fn count_ids(&self, level: usize, a: u32, b: u32, exclude: Option<&RouteTransitions>) -> f64 {
        let n = self.levels[level].get(&(a, b)).copied().unwrap_or(0.0);
        let own = exclude
            .and_then(|e| e.0.get(&(level as u8, a, b)))
            .copied()
            .unwrap_or(0.0);
        (n - own).max(0.0)
    }

    fn intern(&mut self, key: &str) -> u32 {
        if let Some(&id) = self.index.get(key) {
            return id;
        }
        let id = self.keys.len() as u32;
        self.keys.push(key.to_owned());
        self.index.insert(key.to_owned(), id);
        id
    }

    /// `log p_ab` for the zones of one instance (m x m, row-major, diagonal 0), with the
    /// counts of `exclude` (a route's own, for leave-one-out) taken out.
    pub fn log_probabilities(
        &self,
        zones: &[ZoneId],
        params: &ZoneModelParams,
        exclude: Option<&RouteTransitions>,
    ) -> Vec<f64> {
        let m = zones.len();
        let mut out = vec![0.0; m * m];
        if m < 2 {
            return out;
        }
        let levels = match params.backoff {
            Backoff::None => 1,
            Backoff::Hierarchy => LEVELS,
        };
        let keys: Vec<LevelKeys> = (0..levels)
            .map(|level| self.level_keys(zones, level))
            .collect();
        let k = (m - 1) as f64;
        // alpha >= 0: checked params only (`ModelParams::check`, and model files on read).
        let prior_mass = params.alpha * k;
        let mut p = vec![0.0; m];
        let mut n = vec![0.0; m];
        for a in 0..m {
            p.fill(1.0 / k);
            for level in (0..levels).rev() {
                let total = self.shared_counts(level, &keys[level], a, exclude, &mut n);
                if total + prior_mass <= 0.0 {
                    continue;
                }
                for b in (0..m).filter(|&b| b != a) {
                    p[b] = (n[b] + prior_mass * p[b]) / (total + prior_mass);
                }
            }
            for b in (0..m).filter(|&b| b != a) {
                out[a * m + b] = p[b].max(MIN_PROBABILITY).ln();
            }
        }
        out
    }

    /// `log p` of the transition between the zones' keys at `level` (1: parents), the
    /// paper's formula over the instance's distinct keys at that level (a key may follow
    /// itself: two sibling zones in a row), for every pair of instance zones (m x m,
    /// diagonal 0). A separate stage-1 feature, whatever the backoff.
    pub fn level_log_probabilities(
        &self,
        zones: &[ZoneId],
        level: usize,
        params: &ZoneModelParams,
        exclude: Option<&RouteTransitions>,
    ) -> Vec<f64> {
        let m = zones.len();
        let mut out = vec![0.0; m * m];
        if m < 2 || level >= LEVELS {
            return out;
        }
        let keys = self.level_keys(zones, level);
        let k = keys.multiplicity.len();
        let mut model_of = vec![None; k];
        for (z, &l) in keys.local.iter().enumerate() {
            model_of[l] = keys.model[z];
        }
        let alpha = params.alpha;
        let mut log_p = vec![0.0; k * k];
        for a in 0..k {
            let counts: Vec<f64> = (0..k)
                .map(|b| match (model_of[a], model_of[b]) {
                    (Some(x), Some(y)) => self.count_ids(level, x, y, exclude),
                    _ => 0.0,
                })
                .collect();
            let total = counts.iter().sum::<f64>() + alpha * k as f64;
            for b in 0..k {
                let p = if total > 0.0 {
                    (counts[b] + alpha) / total
                } else {
                    1.0 / k as f64
                };
                log_p[a * k + b] = p.max(MIN_PROBABILITY).ln();
            }
        }
        for a in 0..m {
            for b in (0..m).filter(|&b| b != a) {
                out[a * m + b] = log_p[keys.local[a] * k + keys.local[b]];
            }
        }
        out
    }

    /// Row a's counts at a level into `n` (each divided among the instance zones sharing the
    /// target's key), returning their sum.
    fn shared_counts(
        &self,
        level: usize,
        keys: &LevelKeys,
        a: usize,
        exclude: Option<&RouteTransitions>,
        n: &mut [f64],
    ) -> f64 {
        let mut total = 0.0;
        for (b, slot) in n.iter_mut().enumerate() {
            *slot = 0.0;
            if b == a {
                continue;
            }
            if let (Some(ka), Some(kb)) = (keys.model[a], keys.model[b]) {
                let share =
                    keys.multiplicity[keys.local[b]] - usize::from(keys.local[a] == keys.local[b]);
                *slot = self.count_ids(level, ka, kb, exclude) / share.max(1) as f64;
                total += *slot;
            }
        }
        total
    }

    fn level_keys(&self, zones: &[ZoneId], level: usize) -> LevelKeys {
        let mut local_index: HashMap<&str, usize> = HashMap::new();
        let mut local = Vec::with_capacity(zones.len());
        let mut model = Vec::with_capacity(zones.len());
        for zone in zones {
            let key = level_key(zone.as_str(), level);
            let fresh = local_index.len();
            local.push(*local_index.entry(key).or_insert(fresh));
            model.push(self.index.get(key).copied());
        }
        let mut multiplicity = vec![0usize; local_index.len()];
        for &l in &local {
            multiplicity[l] += 1;
        }
        LevelKeys {
            local,
            multiplicity,
            model,
        }
    }
}

/// The keys of an instance's zones at one level.
struct LevelKeys {
    /// Instance-local key id per zone (siblings share one at a parent level).
    local: Vec<usize>,
    /// Number of instance zones per local key.
    multiplicity: Vec<usize>,
    /// The model's id of each zone's key, if the model has seen it.
    model: Vec<Option<u32>>,
}

/// Consecutive pairs of a closed zone cycle at a level of the hierarchy.
fn cycle_pairs(cycle: &[ZoneId], level: usize) -> Vec<(&str, &str)> {
    let keys: Vec<&str> = cycle.iter().map(|z| level_key(z.as_str(), level)).collect();
    let mut pairs: Vec<(&str, &str)> = keys.windows(2).map(|w| (w[0], w[1])).collect();
    if let (Some(&last), Some(&first)) = (keys.last(), keys.first()) {
        pairs.push((last, first));
    }
    pairs
}

/// The serialised form: keys once, then per level sorted (from, to, count) triples.
#[derive(Serialize, Deserialize)]
struct ZoneModelDoc {
    keys: Vec<String>,
    routes: usize,
    levels: Vec<Vec<(u32, u32, f64)>>,
}

impl From<ZoneModel> for ZoneModelDoc {
    fn from(model: ZoneModel) -> Self {
        let levels = model
            .levels
            .iter()
            .map(|counts| {
                let mut triples: Vec<(u32, u32, f64)> =
                    counts.iter().map(|(&(a, b), &n)| (a, b, n)).collect();
                triples.sort_by_key(|&(a, b, _)| (a, b));
                triples
            })
            .collect();
        ZoneModelDoc {
            keys: model.keys,
            routes: model.routes,
            levels,
        }
    }
}

impl TryFrom<ZoneModelDoc> for ZoneModel {
    type Error = String;
    fn try_from(doc: ZoneModelDoc) -> Result<Self, String> {
        if doc.levels.len() != LEVELS {
            return Err(format!(
                "zone model has {} levels, expected {LEVELS}",
                doc.levels.len()
            ));
        }
        let len = doc.keys.len() as u32;
        let mut levels = Vec::with_capacity(LEVELS);
        for triples in doc.levels {
            let mut counts = HashMap::with_capacity(triples.len());
            for (a, b, n) in triples {
                if a >= len || b >= len || !n.is_finite() || n < 0.0 {
                    return Err(format!("zone model count ({a}, {b}, {n}) is invalid"));
                }
                counts.insert((a, b), n);
            }
            levels.push(counts);
        }
        let index = doc
            .keys
            .iter()
            .enumerate()
            .map(|(i, k)| (k.clone(), i as u32))
            .collect();
        Ok(ZoneModel {
            keys: doc.keys,
            index,
            levels,
            routes: doc.routes,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cycle(zones: &[&str]) -> Vec<ZoneId> {
        zones.iter().map(|z| ZoneId::from(*z)).collect()
    }

    fn history() -> ZoneModel {
        let mut m = ZoneModel::new();
        m.add_cycle(&cycle(&["s", "A-1.1A", "A-1.1B", "A-2.1A"]), 1.0);
        m.add_cycle(&cycle(&["s", "A-1.1A", "A-2.1A", "A-1.1B"]), 1.0);
        m.add_cycle(&cycle(&["s", "A-1.1A", "A-1.1B"]), 2.0);
        m
    }

    fn paper_params(alpha: f64) -> ZoneModelParams {
        ZoneModelParams {
            alpha,
            backoff: Backoff::None,
            ..ZoneModelParams::default()
        }
    }

    #[test]
    fn counts_are_label_weighted_and_include_the_station_arcs() {
        let m = history();
        assert_eq!(m.routes(), 3);
        assert_eq!(m.count(0, "s", "A-1.1A"), 4.0);
        assert_eq!(m.count(0, "A-1.1A", "A-1.1B"), 3.0);
        assert_eq!(m.count(0, "A-1.1B", "s"), 3.0);
        assert_eq!(m.count(0, "A-2.1A", "s"), 1.0);
        assert_eq!(m.count(0, "A-1.1B", "A-1.1A"), 0.0);
        // Parent level: A-1.1A and A-1.1B share.
        assert_eq!(m.count(1, "A-1.1", "A-1.1"), 3.0);
        assert_eq!(m.count(1, "A-1.1", "A-2.1"), 2.0);
        let mut zero = ZoneModel::new();
        zero.add_cycle(&cycle(&["s", "A"]), 0.0);
        assert_eq!(zero.routes(), 0);
    }

    #[test]
    fn probabilities_follow_the_formula_renormalised_over_the_instance_zones() {
        let m = history();
        let zones = cycle(&["s", "A-1.1A", "A-1.1B"]);
        let lp = m.log_probabilities(&zones, &paper_params(0.1), None);
        // Row A-1.1A over {s, A-1.1B}: N = (0, 3), K = 2.
        let p = |k: usize| lp[k].exp();
        assert!((p(3 + 2) - 3.1 / 3.2).abs() < 1e-12);
        assert!((p(3) - 0.1 / 3.2).abs() < 1e-12);
        // Row s over {A-1.1A, A-1.1B}: N = (4, 0): A-2.1A is not in this instance.
        assert!((p(1) - 4.1 / 4.2).abs() < 1e-12);
        for a in 0..3 {
            let row: f64 = (0..3).filter(|&b| b != a).map(|b| p(a * 3 + b)).sum();
            assert!((row - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn leave_one_out_equals_the_model_without_the_route() {
        let full = history();
        let own = cycle(&["s", "A-1.1A", "A-2.1A", "A-1.1B"]);
        let mut without = ZoneModel::new();
        without.add_cycle(&cycle(&["s", "A-1.1A", "A-1.1B", "A-2.1A"]), 1.0);
        without.add_cycle(&cycle(&["s", "A-1.1A", "A-1.1B"]), 2.0);
        for backoff in [Backoff::None, Backoff::Hierarchy] {
            let params = ZoneModelParams {
                backoff,
                ..paper_params(0.1)
            };
            let excluded = full.transitions(&own, 1.0);
            let loo = full.log_probabilities(&own, &params, Some(&excluded));
            let reference = without.log_probabilities(&own, &params, None);
            for (x, y) in loo.iter().zip(&reference) {
                assert!((x - y).abs() < 1e-12, "{backoff:?}: {x} vs {y}");
            }
            let with_own = full.log_probabilities(&own, &params, None);
            assert!(with_own[4 + 2] > loo[4 + 2]);
        }
    }

    #[test]
    fn backoff_estimates_an_unseen_transition_from_its_parents() {
        let m = history();
        // A-2.1B was never seen; A-2.1 (its parent) follows twice.
        let zones = cycle(&["s", "A-1.1A", "A-2.1B", "A-3.1A"]);
        let none = m.log_probabilities(&zones, &paper_params(0.1), None);
        let hier = m.log_probabilities(
            &zones,
            &ZoneModelParams {
                backoff: Backoff::Hierarchy,
                ..paper_params(0.1)
            },
            None,
        );
        let (to_seen_parent, to_unseen_parent) = (4 + 2, 4 + 3);
        // Without backoff both are the pseudo-count alone: equal.
        assert!((none[to_seen_parent] - none[to_unseen_parent]).abs() < 1e-12);
        assert!(hier[to_seen_parent] > hier[to_unseen_parent] + 1.0);
        // An unseen row (A-3.1A) is uniform without backoff.
        let row3: Vec<f64> = (0..3).map(|b| none[3 * 4 + b].exp()).collect();
        assert!(row3.iter().all(|p| (p - 1.0 / 3.0).abs() < 1e-12));
        // Rows stay distributions with backoff.
        for a in 0..4 {
            let row: f64 = (0..4)
                .filter(|&b| b != a)
                .map(|b| hier[a * 4 + b].exp())
                .sum();
            assert!((row - 1.0).abs() < 1e-9, "row {a}: {row}");
        }
    }

    #[test]
    fn parent_level_probabilities_follow_the_formula_over_the_parents() {
        let m = history();
        // Parents: s, A-1.1 (twice), A-2.1. Level-1 counts from: self 3, A-2.1 2,
        // s 3 (one cycle ends in A-2.1 -> s); alpha 0.1 over 3 distinct parents.
        let zones = cycle(&["s", "A-1.1A", "A-1.1B", "A-2.1A"]);
        let lp = m.level_log_probabilities(&zones, 1, &paper_params(0.1), None);
        let p = |a: usize, b: usize| lp[a * 4 + b].exp();
        let total = 3.0 + 2.0 + 3.0 + 0.3;
        assert!((p(1, 2) - 3.1 / total).abs() < 1e-12);
        assert!((p(2, 1) - 3.1 / total).abs() < 1e-12);
        assert!((p(1, 3) - 2.1 / total).abs() < 1e-12);
        assert!((p(2, 0) - 3.1 / total).abs() < 1e-12);
        assert_eq!(lp[0], 0.0);
        // Leave-one-out takes the route's parent-level counts out.
        let own = cycle(&["s", "A-1.1A", "A-1.1B"]);
        let excluded = m.transitions(&own, 2.0);
        let loo = m.level_log_probabilities(&zones, 1, &paper_params(0.1), Some(&excluded));
        let p = |a: usize, b: usize| loo[a * 4 + b].exp();
        assert!((p(1, 2) - 1.1 / (1.0 + 2.0 + 1.0 + 0.3)).abs() < 1e-12);
    }

    #[test]
    fn level_keys_follow_the_hierarchy_and_clamp_at_the_top() {
        assert_eq!(level_key("D-16.2C", 0), "D-16.2C");
        assert_eq!(level_key("D-16.2C", 1), "D-16.2");
        assert_eq!(level_key("D-16.2C", 3), "D");
        assert_eq!(level_key("D-16", 3), "D");
        assert_eq!(level_key("station:DLA3", 2), "station:DLA3");
    }

    #[test]
    fn serialises_sparse_and_round_trips() {
        let m = history();
        let json = serde_json::to_string(&m).unwrap();
        let back: ZoneModel = serde_json::from_str(&json).unwrap();
        assert_eq!(back, m);
        assert_eq!(back.unseen_zones(&cycle(&["A-2.1A", "A-2.1", "X"])), [1, 2]);
        let bad = json.replacen("\"levels\":[[[0,", "\"levels\":[[[999,", 1);
        assert_ne!(bad, json);
        assert!(serde_json::from_str::<ZoneModel>(&bad).is_err());
    }
}
