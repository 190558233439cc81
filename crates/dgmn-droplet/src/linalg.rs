//! Small dense linear systems: the normal equations `AᵀA x = Aᵀb` of the toolkit's
//! least-squares fits (backlight polynomials here and in `dgmn-measure`), a handful of
//! unknowns each.

/// When [`solve`] takes its system for singular: the test applied to each pivot (the entry of
/// largest magnitude in its column, below the diagonal, after the previous eliminations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pivot {
    /// Singular when a pivot's magnitude is below this value.
    Absolute(f64),
    /// Singular when a pivot's magnitude is at most this fraction of the largest magnitude in
    /// its whole column at that stage (rows above the diagonal included), so that the test
    /// does not depend on the system's scale.
    Relative(f64),
}

/// Solve the small dense system `a x = b` by Gaussian elimination with partial pivoting;
/// `None` when a pivot fails the `singular` test.
///
/// Meant for the symmetric positive (semi-)definite systems of least-squares fits (normal
/// equations), where a singular system means too few or collinear samples; symmetry and
/// definiteness are not checked (any square system with a pivot passing the test is solved).
/// `a` holds `b.len()` rows of `b.len()` entries. The work is `O(n³)`, for small `n`.
pub fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>, singular: Pivot) -> Option<Vec<f64>> {
    let n = b.len();
    for col in 0..n {
        let piv = (col..n).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        let is_singular = match singular {
            Pivot::Absolute(tol) => a[piv][col].abs() < tol,
            Pivot::Relative(tol) => {
                let scale = a.iter().map(|r| r[col].abs()).fold(0.0, f64::max);
                a[piv][col].abs() <= tol * scale.max(1e-300)
            }
        };
        if is_singular {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        for row in col + 1..n {
            let f = a[row][col] / a[col][col];
            for k in col..n {
                a[row][k] -= f * a[col][k];
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = vec![0.0; n];
    for row in (0..n).rev() {
        let mut s = b[row];
        for k in row + 1..n {
            s -= a[row][k] * x[k];
        }
        x[row] = s / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    const BOTH: [Pivot; 2] = [Pivot::Absolute(1e-12), Pivot::Relative(1e-12)];

    /// A 3×3 SPD matrix (`L Lᵀ` with `L = [[2, 0, 0], [6, 1, 0], [-8, 5, 3]]`).
    fn spd() -> Vec<Vec<f64>> {
        vec![
            vec![4.0, 12.0, -16.0],
            vec![12.0, 37.0, -43.0],
            vec![-16.0, -43.0, 98.0],
        ]
    }

    #[test]
    fn a_known_spd_system_is_solved() {
        // b = A (1, 2, 3).
        let b = vec![-20.0, -43.0, 192.0];
        for p in BOTH {
            let x = solve(spd(), b.clone(), p).expect("nonsingular");
            for (got, want) in x.iter().zip([1.0, 2.0, 3.0]) {
                assert!((got - want).abs() < 1e-12, "{p:?}: {x:?}");
            }
        }
    }

    #[test]
    fn singular_systems_are_none() {
        // Rank 1 (positive semi-definite), and all zeros.
        let rank1 = vec![
            vec![1.0, 2.0, 3.0],
            vec![2.0, 4.0, 6.0],
            vec![3.0, 6.0, 9.0],
        ];
        for p in BOTH {
            assert_eq!(solve(rank1.clone(), vec![1.0, 2.0, 3.0], p), None, "{p:?}");
            assert_eq!(
                solve(vec![vec![0.0; 2]; 2], vec![1.0, 1.0], p),
                None,
                "{p:?}"
            );
        }
    }

    #[test]
    fn the_relative_test_does_not_depend_on_the_scale() {
        let tiny: Vec<Vec<f64>> = spd()
            .into_iter()
            .map(|r| r.into_iter().map(|v| v * 1e-14).collect())
            .collect();
        let b = vec![-20e-14, -43e-14, 192e-14];
        assert_eq!(solve(tiny.clone(), b.clone(), Pivot::Absolute(1e-12)), None);
        let x = solve(tiny, b, Pivot::Relative(1e-12)).expect("nonsingular");
        for (got, want) in x.iter().zip([1.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-9, "{x:?}");
        }
    }
}
