//! The per-route score (docs/score.md, "Per route") on node indices: sequence deviation,
//! normalised travel times and the ERP dynamic programme with its edit count.

use crate::domain::TravelMatrix;

/// ERP's gap penalty `g`. It dwarfs every normalised travel time, so on valid proposals the
/// programme never prefers a gap to a substitution.
pub const GAP_PENALTY: f64 = 1000.0;

/// The normalised travel times `t~` (docs/score.md, "Normalised travel times"), row-major
/// in the source matrix's node order: z-scored over all entries (diagonal included, as
/// given), then shifted so that the smallest entry is 0.
#[derive(Debug, Clone, PartialEq)]
pub struct NormalisedTimes {
    n: usize,
    data: Vec<f64>,
}

impl NormalisedTimes {
    /// Normalises a route's travel matrix.
    pub fn new(t: &TravelMatrix) -> Self {
        Self::from_entries(t.len(), t.as_slice())
    }

    /// Normalises `n * n` row-major entries. When every entry is equal (sigma = 0) all
    /// normalised times are 0: no order is faster than another.
    fn from_entries(n: usize, entries: &[f64]) -> Self {
        let count = entries.len() as f64;
        let mean = entries.iter().sum::<f64>() / count;
        let variance = entries.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / count;
        let sigma = variance.sqrt();
        if !(sigma > 0.0 && sigma.is_finite()) {
            return NormalisedTimes {
                n,
                data: vec![0.0; entries.len()],
            };
        }
        let z: Vec<f64> = entries.iter().map(|x| (x - mean) / sigma).collect();
        let min = z.iter().copied().fold(f64::INFINITY, f64::min);
        let data = z.into_iter().map(|v| v - min).collect();
        NormalisedTimes { n, data }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.n
    }

    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// `t~(i, j)`. Panics on an index out of range (a programming error, as for
    /// [`TravelMatrix::get`]).
    #[inline]
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.n + j]
    }
}

/// The route score `SD * ERP / E` (0 when `E = 0`) of a proposed order against the actual
/// one. Both are node indices into `t`, start at the station and are *not* extended: the
/// station is appended here.
///
/// # Panics
/// When `proposed` names a node that `actual` does not contain, or a node outside `t`.
/// Validate id-level input with [`super::validate_proposal`] first.
pub fn route_score(actual: &[usize], proposed: &[usize], t: &TravelMatrix) -> f64 {
    if sequence_deviation(actual, proposed) == 0.0 {
        // The driven order (or its reverse) scores 0: skip normalising the matrix.
        return 0.0;
    }
    score_normalised(actual, proposed, &NormalisedTimes::new(t))
}

/// [`route_score`] with the normalised matrix already built (reuse it across proposals).
pub fn score_normalised(actual: &[usize], proposed: &[usize], t: &NormalisedTimes) -> f64 {
    let deviation = sequence_deviation(actual, proposed);
    if deviation == 0.0 {
        // SD = 0 makes the product 0 whatever ERP is; skip the quadratic programme.
        return 0.0;
    }
    let (erp, edits) = erp_with_edits(
        &extended(actual),
        &extended(proposed),
        |i, j| t.get(i, j),
        GAP_PENALTY,
    );
    if edits == 0 {
        return 0.0;
    }
    deviation * (erp / edits as f64)
}

/// The sequence with its first node (the station) appended again at the end.
pub fn extended(order: &[usize]) -> Vec<usize> {
    let mut out = Vec::with_capacity(order.len() + 1);
    out.extend_from_slice(order);
    out.extend(order.first().copied());
    out
}

/// The sequence deviation SD on station-first orders (not extended): the station is left
/// out, and SD = 0 when there are at most one stop.
///
/// # Panics
/// When `proposed` names a node that `actual` does not contain.
pub fn sequence_deviation(actual: &[usize], proposed: &[usize]) -> f64 {
    let stops = actual.get(1..).unwrap_or_default();
    let n = stops.len();
    if n <= 1 {
        return 0.0;
    }
    let mut position = vec![usize::MAX; stops.iter().max().map_or(0, |&m| m + 1)];
    for (k, &node) in stops.iter().enumerate() {
        position[node] = k;
    }
    let positions: Vec<usize> = proposed
        .iter()
        .skip(1)
        .map(|&node| position[node])
        .collect();
    assert!(
        positions.iter().all(|&p| p != usize::MAX),
        "proposal names a node the actual order lacks"
    );
    let total: usize = positions.windows(2).map(|w| w[0].abs_diff(w[1]) - 1).sum();
    (2 * total) as f64 / (n * (n - 1)) as f64
}

/// ERP of `a` against `b` with cost `cost(a_i, b_j)` for a substitution and `gap` for a
/// deletion or insertion, and the edit count along the chosen alignment. Ties go to
/// substitution, then deletion, then insertion (as docs/score.md, "ERP with edit count",
/// and the challenge's code). Runs over suffixes with two rows: O(|a| |b|) time, O(|b|)
/// memory.
pub fn erp_with_edits(
    a: &[usize],
    b: &[usize],
    cost: impl Fn(usize, usize) -> f64,
    gap: f64,
) -> (f64, usize) {
    let m = b.len();
    // `below` holds D(i + 1, .) and `row` D(i, .), each with its edit count.
    let mut below: Vec<(f64, usize)> = (0..=m).map(|j| (gap * (m - j) as f64, m - j)).collect();
    let mut row = below.clone();
    for i in (0..a.len()).rev() {
        let remaining = a.len() - i;
        row[m] = (gap * remaining as f64, remaining);
        for j in (0..m).rev() {
            let substitution = below[j + 1].0 + cost(a[i], b[j]);
            let deletion = below[j].0 + gap;
            let insertion = row[j + 1].0 + gap;
            row[j] = if substitution <= deletion && substitution <= insertion {
                (substitution, below[j + 1].1 + usize::from(a[i] != b[j]))
            } else if deletion <= insertion {
                (deletion, below[j].1 + 1)
            } else {
                (insertion, row[j + 1].1 + 1)
            };
        }
        std::mem::swap(&mut below, &mut row);
    }
    below[0]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// The closed form on valid proposals (docs/score.md, "A closed form on valid routes"):
    /// SD times the mean of `t~(a_k, b_k)` over the positions where the extended sequences
    /// differ. A test oracle only; it assumes a zero diagonal (then every matched position
    /// costs `t~(x, x) = 0`).
    fn closed_form(actual: &[usize], proposed: &[usize], t: &TravelMatrix) -> f64 {
        closed_form_with_matched_costs(actual, proposed, t, false)
    }

    /// The closed form for any diagonal: ERP also pays `t~(x, x)` at matched positions
    /// (no edit), as the programme does. Real matrices have a few 1-4 s diagonal entries.
    fn closed_form_with_matched_costs(
        actual: &[usize],
        proposed: &[usize],
        t: &TravelMatrix,
        matched_cost: bool,
    ) -> f64 {
        let norm = NormalisedTimes::new(t);
        let (a, b) = (extended(actual), extended(proposed));
        let pairs = || a.iter().zip(&b).map(|(&x, &y)| (x, y));
        let edits = pairs().filter(|(x, y)| x != y).count();
        if edits == 0 {
            return 0.0;
        }
        let erp: f64 = pairs()
            .filter(|(x, y)| matched_cost || x != y)
            .map(|(x, y)| norm.get(x, y))
            .sum();
        sequence_deviation(actual, proposed) * erp / edits as f64
    }

    /// Four nodes, off-diagonal 2 except t(1, 2) = 4, zero diagonal.
    fn four_nodes() -> TravelMatrix {
        let mut rows = vec![vec![2.0; 4]; 4];
        for (i, row) in rows.iter_mut().enumerate() {
            row[i] = 0.0;
        }
        rows[1][2] = 4.0;
        TravelMatrix::from_rows(rows).unwrap()
    }

    #[test]
    fn identity_scores_zero() {
        let t = four_nodes();
        assert_eq!(route_score(&[0, 1, 2, 3], &[0, 1, 2, 3], &t), 0.0);
        assert_eq!(route_score(&[0, 3, 1, 2], &[0, 3, 1, 2], &t), 0.0);
    }

    #[test]
    fn reversed_stop_order_scores_zero() {
        let t = four_nodes();
        assert_eq!(sequence_deviation(&[0, 1, 2, 3], &[0, 3, 2, 1]), 0.0);
        assert_eq!(route_score(&[0, 1, 2, 3], &[0, 3, 2, 1], &t), 0.0);
    }

    #[test]
    fn one_stop_or_none_scores_zero() {
        let t = TravelMatrix::from_rows(vec![vec![0.0, 5.0], vec![7.0, 0.0]]).unwrap();
        assert_eq!(route_score(&[0, 1], &[0, 1], &t), 0.0);
        let single = TravelMatrix::from_rows(vec![vec![0.0]]).unwrap();
        assert_eq!(route_score(&[0], &[0], &single), 0.0);
    }

    #[test]
    fn hand_computed_adjacent_swap() {
        // SD: stops 2, 1, 3 sit at 1, 0, 2 of the actual -> (0 + 1) * 2 / (3 * 2) = 1/3.
        assert!((sequence_deviation(&[0, 1, 2, 3], &[0, 2, 1, 3]) - 1.0 / 3.0).abs() < 1e-15);
        // Entries: eleven 2s, one 4, four 0s: mean 1.625, variance 17.75 / 16. The diagonal
        // is the minimum, so t~ = t / sigma; ERP = (4 + 2) / sigma over E = 2 edits.
        let sigma = (17.75f64 / 16.0).sqrt();
        let score = route_score(&[0, 1, 2, 3], &[0, 2, 1, 3], &four_nodes());
        assert!((score - 1.0 / sigma).abs() < 1e-12, "{score}");
    }

    #[test]
    fn hand_computed_rotation_uses_actual_to_proposed_direction() {
        // B = (0, 2, 3, 1, 0) against A = (0, 1, 2, 3, 0): substitutions t~(1,2), t~(2,3),
        // t~(3,1) = (4 + 2 + 2) / sigma over 3 edits; SD = (0 + 1) * 2 / 6 = 1/3.
        let sigma = (17.75f64 / 16.0).sqrt();
        let score = route_score(&[0, 1, 2, 3], &[0, 2, 3, 1], &four_nodes());
        assert!((score - 8.0 / 9.0 / sigma).abs() < 1e-12, "{score}");
    }

    #[test]
    fn erp_substitutes_from_actual_to_proposed() {
        let cost = |i: usize, j: usize| (10 * i + j) as f64;
        assert_eq!(erp_with_edits(&[0, 1], &[0, 2], cost, 1000.0), (12.0, 1));
    }

    #[test]
    fn erp_ties_prefer_substitution() {
        // Substitution costs 10; a deletion then an insertion also cost 5 + 5 = 10.
        assert_eq!(erp_with_edits(&[1], &[2], |_, _| 10.0, 5.0), (10.0, 1));
        // A cheaper gap wins and counts both edits.
        assert_eq!(erp_with_edits(&[1], &[2], |_, _| 10.0, 4.0), (8.0, 2));
    }

    #[test]
    fn erp_against_an_empty_sequence_is_all_gaps() {
        assert_eq!(
            erp_with_edits(&[], &[1, 2], |_, _| 0.0, 1000.0),
            (2000.0, 2)
        );
        assert_eq!(
            erp_with_edits(&[1, 2, 3], &[], |_, _| 0.0, 1000.0),
            (3000.0, 3)
        );
        // Substituting 3 for 2 then inserting 2 costs 500 + 1000; inserting 3 only 1000.
        let cost = |i: usize, j: usize| if i == j { 0.0 } else { 500.0 };
        assert_eq!(
            erp_with_edits(&[1, 2], &[1, 3, 2], cost, 1000.0),
            (1000.0, 1)
        );
    }

    #[test]
    fn normalisation_keeps_a_nonzero_diagonal_and_guards_constant_matrices() {
        let t = TravelMatrix::from_rows(vec![vec![1.0, 3.0], vec![3.0, 1.0]]).unwrap();
        let n = NormalisedTimes::new(&t);
        // mean 2, sigma 1: t~ = (t - 2) - (-1).
        assert_eq!((n.get(0, 0), n.get(0, 1)), (0.0, 2.0));
        let flat = TravelMatrix::from_rows(vec![vec![5.0; 3]; 3]).unwrap();
        let n = NormalisedTimes::new(&flat);
        assert!((0..3).all(|i| (0..3).all(|j| n.get(i, j) == 0.0)));
        assert_eq!(route_score(&[0, 1, 2], &[0, 2, 1], &flat), 0.0);
    }

    #[test]
    fn normalisation_does_not_depend_on_the_unit() {
        let t = four_nodes();
        let minutes =
            TravelMatrix::from_flat(4, t.as_slice().iter().map(|x| x / 60.0).collect()).unwrap();
        let (a, b) = ([0, 1, 2, 3], [0, 3, 1, 2]);
        assert!((route_score(&a, &b, &t) - route_score(&a, &b, &minutes)).abs() < 1e-12);
    }

    /// A random matrix (zero diagonal, or with a few small non-zero diagonal entries when
    /// `diagonal`) and two random orders of its nodes from the station.
    fn matrix_and_orders(
        diagonal: bool,
    ) -> impl Strategy<Value = (TravelMatrix, Vec<usize>, Vec<usize>)> {
        (2usize..40).prop_flat_map(move |n| {
            let nodes = n + 1;
            let order = Just((1..=n).collect::<Vec<usize>>()).prop_shuffle();
            (
                proptest::collection::vec(1.0f64..5000.0, nodes * nodes),
                order.clone(),
                order,
            )
                .prop_map(move |(mut data, actual, proposed)| {
                    for i in 0..nodes {
                        let small = diagonal && i % 7 == 3;
                        data[i * nodes + i] = if small { (i % 4 + 1) as f64 } else { 0.0 };
                    }
                    let with_station =
                        |stops: Vec<usize>| std::iter::once(0).chain(stops).collect::<Vec<_>>();
                    (
                        TravelMatrix::from_flat(nodes, data).unwrap(),
                        with_station(actual),
                        with_station(proposed),
                    )
                })
        })
    }

    fn close(x: f64, y: f64) -> bool {
        (x - y).abs() <= 1e-9 * y.abs().max(1.0)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(200))]

        #[test]
        fn dp_agrees_with_the_closed_form((t, actual, proposed) in matrix_and_orders(false)) {
            let dp = route_score(&actual, &proposed, &t);
            let oracle = closed_form(&actual, &proposed, &t);
            prop_assert!(close(dp, oracle), "{} vs {}", dp, oracle);
            prop_assert!(dp >= 0.0);
        }

        #[test]
        fn dp_pays_diagonal_entries_at_matched_positions(
            (t, actual, proposed) in matrix_and_orders(true)
        ) {
            let dp = route_score(&actual, &proposed, &t);
            let oracle = closed_form_with_matched_costs(&actual, &proposed, &t, true);
            prop_assert!(close(dp, oracle), "{} vs {}", dp, oracle);
        }

        #[test]
        fn reversal_and_identity_score_zero((t, actual, _p) in matrix_and_orders(true)) {
            let mut reversed = actual.clone();
            reversed[1..].reverse();
            prop_assert_eq!(route_score(&actual, &reversed, &t), 0.0);
            prop_assert_eq!(route_score(&actual, &actual, &t), 0.0);
        }
    }
}
