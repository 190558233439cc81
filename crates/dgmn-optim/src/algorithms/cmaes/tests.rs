use super::*;

/// Independent oracle for [`sym_eigen`]: Numerical Recipes' cyclic Jacobi.
/// Cyclic Jacobi eigendecomposition of the symmetric `n × n` matrix `a`
/// (row-major; its upper triangle is destroyed). Writes the eigenvalues to
/// `vals` and the eigenvectors as the columns of `vecs` (row-major).
fn jacobi_eigen(a: &mut [f64], n: usize, vals: &mut [f64], vecs: &mut [f64]) {
    vecs.iter_mut().for_each(|v| *v = 0.0);
    for i in 0..n {
        vecs[i * n + i] = 1.0;
        vals[i] = a[i * n + i];
    }
    let mut bvec: Vec<f64> = vals.to_vec();
    let mut zvec = vec![0.0; n];
    let idx = |i: usize, j: usize| i * n + j;
    for sweep in 0..100 {
        let mut off = 0.0;
        for p in 0..n {
            for q in p + 1..n {
                off += a[idx(p, q)].abs();
            }
        }
        // Converged: the off-diagonal mass left is below 1e-15 of the
        // trace (it changes B·Λ·Bᵀ by less than that).
        let scale: f64 = vals.iter().map(|v| v.abs()).sum();
        if off == 0.0 || off <= 1e-15 * scale {
            break;
        }
        let tresh = if sweep < 3 {
            0.2 * off / (n * n) as f64
        } else {
            0.0
        };
        for p in 0..n {
            for q in p + 1..n {
                let apq = a[idx(p, q)];
                let g = 100.0 * apq.abs();
                // Negligible: below rounding of the diagonal (Numerical
                // Recipes' test), or below 1e-15 of the geometric mean of
                // the two diagonal entries (ignoring it changes B·Λ·Bᵀ by
                // less than that, relative).
                if (vals[p].abs() + g == vals[p].abs() && vals[q].abs() + g == vals[q].abs())
                    || apq.abs() <= 1e-15 * (vals[p] * vals[q]).abs().sqrt()
                {
                    a[idx(p, q)] = 0.0;
                } else if apq.abs() > tresh {
                    let h = vals[q] - vals[p];
                    let t = if h.abs() + g == h.abs() {
                        apq / h
                    } else {
                        let theta = 0.5 * h / apq;
                        let t = 1.0 / (theta.abs() + (1.0 + theta * theta).sqrt());
                        if theta < 0.0 { -t } else { t }
                    };
                    let c = 1.0 / (1.0 + t * t).sqrt();
                    let s = t * c;
                    let tau = s / (1.0 + c);
                    let h = t * apq;
                    zvec[p] -= h;
                    zvec[q] += h;
                    vals[p] -= h;
                    vals[q] += h;
                    a[idx(p, q)] = 0.0;
                    let rot = |m: &mut [f64], i: usize, k: usize| {
                        let g = m[i];
                        let h = m[k];
                        m[i] = g - s * (h + g * tau);
                        m[k] = h + s * (g - h * tau);
                    };
                    for j in 0..p {
                        rot(a, idx(j, p), idx(j, q));
                    }
                    for j in p + 1..q {
                        rot(a, idx(p, j), idx(j, q));
                    }
                    for j in q + 1..n {
                        rot(a, idx(p, j), idx(q, j));
                    }
                    for j in 0..n {
                        rot(vecs, idx(j, p), idx(j, q));
                    }
                }
            }
        }
        for p in 0..n {
            bvec[p] += zvec[p];
            vals[p] = bvec[p];
            zvec[p] = 0.0;
        }
    }
}

/// Reconstruction, orthogonality, and agreement with Jacobi.
fn check_eigen(m: &[f64], n: usize) {
    let mut v = m.to_vec();
    let mut vals = vec![0.0; n];
    let mut e = vec![0.0; n];
    assert!(sym_eigen(&mut v, n, &mut vals, &mut e));
    let scale = m.iter().map(|x| x.abs()).fold(1e-300, f64::max);
    for i in 0..n {
        for j in 0..n {
            let r: f64 = (0..n).map(|k| v[i * n + k] * vals[k] * v[j * n + k]).sum();
            assert!((r - m[i * n + j]).abs() < 1e-12 * scale, "n={n} ({i},{j})");
            let o: f64 = (0..n).map(|k| v[k * n + i] * v[k * n + j]).sum();
            let id = if i == j { 1.0 } else { 0.0 };
            assert!((o - id).abs() < 1e-12, "n={n} orthogonality ({i},{j})");
        }
    }
    let mut a = m.to_vec();
    let mut jv = vec![0.0; n];
    let mut jvec = vec![0.0; n * n];
    jacobi_eigen(&mut a, n, &mut jv, &mut jvec);
    vals.sort_by(f64::total_cmp);
    jv.sort_by(f64::total_cmp);
    for (x, y) in vals.iter().zip(&jv) {
        assert!((x - y).abs() < 1e-12 * scale, "n={n}: {x} vs {y}");
    }
}

#[test]
fn symmetric_eigensolver_is_exact_to_rounding() {
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    for n in [1usize, 2, 3, 7, 30] {
        let mut m = vec![0.0; n * n];
        for i in 0..n {
            for j in 0..=i {
                let x = next() + if i == j { 2.0 } else { 0.0 };
                m[i * n + j] = x;
                m[j * n + i] = x;
            }
        }
        check_eigen(&m, n);
        // Identity and a matrix with a repeated eigenvalue.
        let mut id = vec![0.0; n * n];
        for i in 0..n {
            id[i * n + i] = if i % 2 == 0 { 1.0 } else { 1e-6 };
        }
        check_eigen(&id, n);
    }
    // A rank-one update of the identity (ill-conditioned as in CMA-ES).
    let n = 10;
    let u: Vec<f64> = (0..n).map(|i| (i as f64 + 1.0) * 1e3).collect();
    let m: Vec<f64> = (0..n * n)
        .map(|k| u[k / n] * u[k % n] + if k / n == k % n { 1.0 } else { 0.0 })
        .collect();
    check_eigen(&m, n);
    // Non-finite input is reported, not looped on.
    let mut v = vec![f64::NAN, 1.0, 1.0, 2.0];
    let (mut d, mut e) = (vec![0.0; 2], vec![0.0; 2]);
    assert!(!sym_eigen(&mut v, 2, &mut d, &mut e));
}

#[test]
fn box_transform_matches_pycma() {
    // Values of cma.transformations.BoxConstraintsLinQuadTransformation
    // ([[0, 1]]) printed by pycma 4.6.0 (al = au = 0.05 for [0, 1]).
    let cases = [
        (0.3, 0.3),
        (0.95, 0.95),
        (0.0, 0.0125),
        (-0.05, 0.0),
        (-0.3, 0.2),
        (1.0, 0.9875),
        (1.2, 0.9),
        (1.6, 0.5),
        (2.0, 0.1),
        (-1.0, 0.9),
        (7.77, 0.93),
        (-5.5, 0.9875),
    ];
    for (t, y) in cases {
        assert!(
            (box_transform(t) - y).abs() < 1e-12,
            "T({t}) = {} vs {y}",
            box_transform(t)
        );
    }
    assert_eq!(box_transform(f64::NAN), 0.5);
    for k in -100..100 {
        let t = k as f64 * 0.137;
        let y = box_transform(t);
        assert!((0.0..=1.0).contains(&y));
        assert!((box_transform(t + PERIOD) - y).abs() < 1e-9);
    }
}

#[test]
fn default_weights_follow_the_tutorial() {
    let mut rng = rng_from_seed(1);
    let st = State::new(10, 10, 0.3, &mut rng);
    let pos: f64 = st.weights.iter().filter(|w| **w > 0.0).sum();
    assert!((pos - 1.0).abs() < 1e-12);
    assert_eq!(st.mu, 5);
    assert!((st.mueff - 3.1672).abs() < 1e-3, "mueff {}", st.mueff);
    assert!(st.weights[5..].iter().all(|w| *w < 0.0));
}
