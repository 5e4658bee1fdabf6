//! Which parameters the data can identify.
//!
//! The weighted Jacobian J (m × p) is scaled column by column by each
//! parameter's expected deviation size e_j (default 1 mm for lengths, 1 mrad
//! for angles): column j of J·diag(e) is then the effect, in units of the
//! instrument's σ, of a deviation of typical size. Scaling by expected size
//! rather than by column norm is deliberate: a column that is numerically
//! zero (θ6 of a PUMA measured on the wrist axes, where its lever arm is 0)
//! stays tiny and is declared unidentifiable, whereas normalising it to unit
//! length would blow rounding noise up into a spuriously "independent"
//! column. Lengths and angles become commensurate through e.
//!
//! Faer's column-pivoting QR of the scaled matrix orders the columns by how
//! much new information each adds: |R_00| ≥ |R_11| ≥ …. The numerical rank
//! is the number of pivots with |R_kk| > τ·|R_00|, τ = `rank_tolerance`
//! (default 1e-6: a parameter whose typical deviation changes the
//! measurements by less than a millionth of what the strongest one does is
//! indistinguishable from an exact redundancy, which shows up at 1e-12 and
//! below), and |R_kk| ≥ [`MIN_SIGNAL`] (0.1 σ): the data must carry some
//! information about the parameter beyond the noise. The first `rank` pivoted columns are identifiable; each other
//! parameter is reported with the combination of identifiable parameters it
//! trades with: the least-squares fit J_j ≈ Σ k_i J_i, meaning a change δ of
//! parameter j looks like changes k_i·δ of the parameters i. All of them come
//! from one QR of the identifiable columns.
//!
//! The singular values of the whole scaled matrix are kept for the report
//! (a picture of how close to redundant the unknowns are); the rank
//! decision itself is the pivot rule above.
//!
//! Identification passes the reduced problem (the R factor of the weighted
//! Jacobian, [`crate::problem::Reduced`]) in place of the Jacobian: every
//! quantity here depends on the columns only through their inner products,
//! which it keeps, so the analysis costs O(p³) whatever the rows.

use nalgebra::DMatrix;

use crate::problem::Unknown;

use crate::linalg::{least_squares, least_squares_many, pivoted_qr};

/// Expected deviation sizes: the scale of the columns and of the weak rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExpectedSize {
    /// Expected deviation of a length, m.
    pub length_m: f64,
    /// Expected deviation of an angle, rad.
    pub angle_rad: f64,
}

impl Default for ExpectedSize {
    fn default() -> Self {
        ExpectedSize {
            length_m: 1e-3,
            angle_rad: 1e-3,
        }
    }
}

impl ExpectedSize {
    /// The expected size of unknown `u` (m or rad).
    pub fn of(&self, u: Unknown) -> f64 {
        if u.is_angle() {
            self.angle_rad
        } else {
            self.length_m
        }
    }

    /// The expected size of each of `unknowns` (m, rad).
    pub fn sizes(&self, unknowns: &[Unknown]) -> Vec<f64> {
        unknowns.iter().map(|&u| self.of(u)).collect()
    }
}

/// A parameter the data cannot identify, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Unidentified {
    /// Index into the parameter list.
    pub index: usize,
    /// True when the parameter has no effect at all on the measurements.
    pub no_effect: bool,
    /// The main identifiable parameters it trades with: (index, k) with
    /// J_j ≈ Σ k·J_i, the terms of at least 5 % of the largest, largest
    /// first, at most six (for messages).
    pub trades_with: Vec<(usize, f64)>,
    /// Every term of that fit with a non-zero coefficient, in index order:
    /// what the identifiable parameters absorb of this one.
    pub dependence: Vec<(usize, f64)>,
}

/// The outcome of the rank analysis at one parameter point.
#[derive(Clone, Debug, PartialEq)]
pub struct Identifiability {
    /// Indices of identifiable parameters, in parameter-list order.
    pub identifiable: Vec<usize>,
    /// The others.
    pub unidentified: Vec<Unidentified>,
    /// Numerical rank of the scaled Jacobian.
    pub rank: usize,
    /// 2-norm condition number of the scaled Jacobian's identifiable columns.
    pub condition_number: f64,
    /// Singular values of the whole scaled Jacobian (every column), largest
    /// first, in units of the instrument's σ per expected deviation size.
    pub singular_values: Vec<f64>,
}

/// Below this fraction of the largest scaled column norm a column counts as
/// exactly zero (no effect), not merely small.
const NO_EFFECT: f64 = 1e-12;

/// Least new signal, in units of the instrument's σ, that a deviation of
/// expected size must add for its parameter to count as identifiable: a
/// pivot |R_kk| below it means the parameter's standard deviation (given
/// the ones before it) exceeds 1/MIN_SIGNAL = 10 expected sizes, so its
/// estimate would be noise. Such directions also make Gauss-Newton wander:
/// the PUMA's θ6 with the point on axis 6 gains a lever only from the
/// noise-level estimate of a6, and followed it by whole radians.
pub const MIN_SIGNAL: f64 = 0.1;

/// Rank analysis of a weighted Jacobian; `sizes` are the columns' expected
/// deviation sizes (m or rad).
pub fn analyze(jacobian: &DMatrix<f64>, sizes: &[f64], rank_tolerance: f64) -> Identifiability {
    let none = vec![false; sizes.len()];
    analyze_with(jacobian, sizes, rank_tolerance, &none, &none)
}

/// Pivoted QR of the columns `cols` of `a`; returns those whose pivot
/// exceeds `threshold`, in pivot order.
fn independent(a: &DMatrix<f64>, cols: &[usize], threshold: f64) -> Vec<usize> {
    if cols.is_empty() {
        return Vec::new();
    }
    let sub = DMatrix::from_fn(a.nrows(), cols.len(), |i, k| a[(i, cols[k])]);
    let qr = pivoted_qr(&sub);
    qr.order
        .iter()
        .enumerate()
        .filter(|&(k, _)| k < a.nrows() && qr.pivots[k] > threshold)
        .map(|(_, &c)| cols[c])
        .collect()
}

/// What every column not `identifiable` trades with: none for those without
/// effect (not `effective`), the least-squares combination of the
/// identifiable columns (`basis`, scaled) for the dependent ones, from one
/// QR of the basis; in physical units, k_i = c_i · e_i / e_j.
fn unidentified(
    scaled: &DMatrix<f64>,
    basis: &DMatrix<f64>,
    sizes: &[f64],
    effective: &[usize],
    identifiable: &[usize],
) -> Vec<Unidentified> {
    let dependent: Vec<usize> = effective
        .iter()
        .copied()
        .filter(|j| !identifiable.contains(j))
        .collect();
    let coefficients = if identifiable.is_empty() {
        DMatrix::zeros(0, dependent.len())
    } else {
        least_squares_many(basis, &columns(scaled, &dependent))
    };
    let mut out: Vec<Unidentified> = (0..sizes.len())
        .filter(|j| !effective.contains(j))
        .map(|index| Unidentified {
            index,
            no_effect: true,
            trades_with: Vec::new(),
            dependence: Vec::new(),
        })
        .collect();
    for (d, &j) in dependent.iter().enumerate() {
        let c = coefficients.column(d);
        let all: Vec<(usize, f64)> = c
            .iter()
            .enumerate()
            .map(|(k, v)| (identifiable[k], v * sizes[identifiable[k]] / sizes[j]))
            .collect();
        let biggest = c.iter().map(|v| v.abs()).fold(0.0, f64::max);
        let mut trades_with: Vec<(usize, f64)> = c
            .iter()
            .zip(&all)
            .filter(|(v, _)| v.abs() >= 0.05 * biggest && v.abs() > 1e-9)
            .map(|(_, &d)| d)
            .collect();
        let dependence: Vec<(usize, f64)> = all.into_iter().filter(|d| d.1 != 0.0).collect();
        trades_with.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
        trades_with.truncate(6);
        out.push(Unidentified {
            index: j,
            no_effect: false,
            trades_with,
            dependence,
        });
    }
    out.sort_by_key(|u| u.index);
    out
}

/// Rank analysis with preferences: `priority` columns are pivoted first (so
/// that, of a redundant pair, the one already being estimated stays
/// identifiable), the others only for what they add beyond them; `excluded`
/// columns are never identifiable (frozen at nominal by the caller).
pub fn analyze_with(
    jacobian: &DMatrix<f64>,
    sizes: &[f64],
    rank_tolerance: f64,
    priority: &[bool],
    excluded: &[bool],
) -> Identifiability {
    let scaled = scale_columns(jacobian, sizes);
    let norms: Vec<f64> = (0..scaled.ncols())
        .map(|j| scaled.column(j).norm())
        .collect();
    let largest = norms
        .iter()
        .zip(excluded)
        .filter(|(_, &x)| !x)
        .map(|(n, _)| *n)
        .fold(0.0, f64::max);
    let effective: Vec<usize> = (0..sizes.len())
        .filter(|&j| largest > 0.0 && norms[j] > NO_EFFECT * largest)
        .collect();
    // The largest column norm is the first pivot of a pivoted QR: the rank
    // threshold is relative to it whichever group it is in.
    let threshold = (rank_tolerance * largest).max(MIN_SIGNAL);
    let first: Vec<usize> = effective
        .iter()
        .copied()
        .filter(|&j| priority[j] && !excluded[j])
        .collect();
    let mut identifiable = independent(&scaled, &first, threshold);
    let rest: Vec<usize> = effective
        .iter()
        .copied()
        .filter(|&j| !priority[j] && !excluded[j])
        .collect();
    if !rest.is_empty() {
        // What the other columns add beyond the priority ones.
        let mut residual = scaled.clone();
        if !identifiable.is_empty() {
            let basis = columns(&scaled, &identifiable);
            let others = columns(&scaled, &rest);
            let c = least_squares_many(&basis, &others);
            let projected = &others - &basis * c;
            for (k, &j) in rest.iter().enumerate() {
                residual.set_column(j, &projected.column(k));
            }
        }
        identifiable.extend(independent(&residual, &rest, threshold));
    }
    identifiable.truncate(scaled.nrows());
    identifiable.sort_unstable();
    let rank = identifiable.len();
    let basis = columns(&scaled, &identifiable);
    let unidentified = unidentified(&scaled, &basis, sizes, &effective, &identifiable);
    let condition_number = if rank == 0 {
        f64::INFINITY
    } else {
        let (_, r) = least_squares(&basis, &nalgebra::DVector::zeros(basis.nrows()));
        let sv = r.singular_values();
        let max = sv.iter().copied().fold(0.0, f64::max);
        let min = sv.iter().copied().fold(f64::INFINITY, f64::min);
        max / min
    };
    let mut singular_values: Vec<f64> = if scaled.nrows() == 0 || scaled.ncols() == 0 {
        Vec::new()
    } else {
        scaled.singular_values().iter().copied().collect()
    };
    singular_values.resize(sizes.len(), 0.0);
    singular_values.sort_by(|a, b| b.total_cmp(a));
    Identifiability {
        identifiable,
        unidentified,
        rank,
        condition_number,
        singular_values,
    }
}

/// The columns `cols` of `a`, in that order.
fn columns(a: &DMatrix<f64>, cols: &[usize]) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), cols.len(), |i, k| a[(i, cols[k])])
}

/// J · diag(expected size of each column's unknown).
pub(crate) fn scale_columns(jacobian: &DMatrix<f64>, sizes: &[f64]) -> DMatrix<f64> {
    let mut scaled = jacobian.clone();
    for (j, &size) in sizes.iter().enumerate() {
        scaled.column_mut(j).scale_mut(size);
    }
    scaled
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn redundant_and_dead_columns_are_named() {
        // Column 1 is twice column 0 (in physical units), column 2 is zero,
        // column 3 is independent. Expected: rank 2; one of columns 0/1
        // unidentifiable trading with the other by the factor 2 or 1/2.
        // Expected sizes of 1 (J is in units of σ per expected size).
        let params = [1.0; 4];
        let j = DMatrix::from_row_slice(
            4,
            4,
            &[
                1.0, 2.0, 0.0, 0.3, 0.5, 1.0, 0.0, -1.0, -2.0, -4.0, 0.0, 0.7, 0.1, 0.2, 0.0, 2.0,
            ],
        );
        let id = analyze(&j, &params, 1e-6);
        assert_eq!(id.rank, 2);
        let dead = id.unidentified.iter().find(|u| u.index == 2).unwrap();
        assert!(dead.no_effect);
        let dep = id.unidentified.iter().find(|u| u.index < 2).unwrap();
        let (other, k) = dep.trades_with[0];
        assert_eq!(other, 1 - dep.index);
        let expected = if dep.index == 1 { 2.0 } else { 0.5 };
        assert!((k - expected).abs() < 1e-12, "{k}");
        // With column 1 preferred, column 0 is the dependent one.
        let id = analyze_with(&j, &params, 1e-6, &[false, true, false, false], &[false; 4]);
        assert_eq!(id.identifiable, [1, 3]);
        // Excluded columns are never identifiable.
        let id = analyze_with(&j, &params, 1e-6, &[false; 4], &[false, false, false, true]);
        assert!(!id.identifiable.contains(&3));
    }
}
