//! Layer 2: the numerical methods the forms and the diagnosis share, below the declarations
//! that use them: the small dense solves (1x1 to 8x8, allocation-free) and Lagrange's
//! equations by hyper-dual automatic differentiation, and the eigenvalues of a linearisation.
//! Nothing here knows a system or a stage.

use nalgebra::{Complex, DMatrix, SMatrix, SVector};
use num_dual::HyperDual64;

/// The largest system solved: the harness's largest number of coordinates (`model::layout::MAX_DOF`
/// is this).
pub const MAX_N: usize = 8;

/// The equations do not determine the unknowns: the `what` matrix is singular at this point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Singular {
    pub what: &'static str,
}

/// Where Lagrange's equations are formed: time, coordinates and velocities.
#[derive(Debug, Clone, Copy)]
pub struct Point<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub qd: &'a [f64],
}

/// A padded system: the leading n x n block is used.
pub type Mat = SMatrix<f64, MAX_N, MAX_N>;
pub type Vector = SVector<f64, MAX_N>;

/// Solves `A x = b` for the leading `n` unknowns by Gaussian elimination with partial (row)
/// pivoting, in place: nothing allocates. Written out because nalgebra's generic LU on these
/// 1x1 .. 8x8 systems, with the copies into fixed-size matrices, took 12 % of a lab 5 run
/// (perf); this is the same algorithm. A pivot at or below 1e-14 of the largest entry of A means
/// the equations do not determine the unknowns.
///
/// Dispatched to a copy of the matrix of the system's own size ([`solve_sized`]), whose loops the
/// compiler unrolls without bounds checks: on the padded 8x8 matrix the elimination was 2.4 % of
/// a suite run (perf). The operations and their order are those of [`solve_generic`] (kept as
/// the test's reference), so the results are bit-identical.
pub fn solve(a: Mat, b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), Singular> {
    const _: () = assert!(MAX_N == 8, "the dispatch below lists every size up to MAX_N");
    match n {
        1 => solve_sized::<1>(&a, &b, what, out),
        2 => solve_sized::<2>(&a, &b, what, out),
        3 => solve_sized::<3>(&a, &b, what, out),
        4 => solve_sized::<4>(&a, &b, what, out),
        5 => solve_sized::<5>(&a, &b, what, out),
        6 => solve_sized::<6>(&a, &b, what, out),
        7 => solve_sized::<7>(&a, &b, what, out),
        _ => solve_sized::<8>(&a, &b, what, out),
    }
}

#[allow(clippy::needless_range_loop)] // rows and columns of one matrix are indexed together
fn solve_sized<const N: usize>(a0: &Mat, b0: &Vector, what: &'static str, out: &mut [f64]) -> Result<(), Singular> {
    let mut a = [[0.0; N]; N];
    let mut b = [0.0; N];
    let mut scale = 0.0f64;
    for j in 0..N {
        for i in 0..N {
            a[i][j] = a0[(i, j)];
            scale = scale.max(a[i][j].abs());
        }
    }
    for i in 0..N {
        b[i] = b0[i];
    }
    let tiny = 1e-14 * scale.max(f64::MIN_POSITIVE);
    for k in 0..N {
        let mut p = k;
        for i in k + 1..N {
            if a[i][k].abs() > a[p][k].abs() {
                p = i;
            }
        }
        // `!(>)` also catches a NaN pivot.
        if !(a[p][k].abs() > tiny) {
            return Err(Singular { what });
        }
        if p != k {
            a.swap(k, p); // columns before k are not read again
            b.swap(k, p);
        }
        let inv = 1.0 / a[k][k];
        for i in k + 1..N {
            let f = a[i][k] * inv;
            if f != 0.0 {
                for j in k + 1..N {
                    a[i][j] -= f * a[k][j];
                }
                b[i] -= f * b[k];
            }
        }
    }
    let out = &mut out[..N];
    for k in (0..N).rev() {
        let mut x = b[k];
        for j in k + 1..N {
            x -= a[k][j] * out[j];
        }
        out[k] = x / a[k][k];
    }
    Ok(())
}

/// The unspecialised elimination on the padded matrix: [`solve`]'s reference in the tests.
/// An eigenvalue `[re, im]`.
/// An eigenvalue `[re, im]` as a complex number.
pub fn c(e: [f64; 2]) -> Complex<f64> {
    Complex::new(e[0], e[1])
}

/// Eigenvalues of a row-major n x n real matrix, sorted by real part (largest first), then
/// imaginary part.
pub fn eigenvalues(a: &[f64], n: usize) -> Vec<[f64; 2]> {
    if n == 0 {
        return vec![];
    }
    let m = DMatrix::from_row_slice(n, n, a);
    let mut v: Vec<[f64; 2]> = m.complex_eigenvalues().iter().map(|z| [z.re, z.im]).collect();
    sort(&mut v);
    v
}

fn sort(v: &mut [[f64; 2]]) {
    v.sort_by(|a, b| b[0].total_cmp(&a[0]).then(b[1].total_cmp(&a[1])));
}

/// lambda_c = ln(lambda_d) / h for each discrete eigenvalue.
pub fn to_continuous(d: &[[f64; 2]], h: f64) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = d
        .iter()
        .map(|z| {
            let l = c(*z).ln() / h;
            [l.re, l.im]
        })
        .collect();
    sort(&mut v);
    v
}

/// One-to-one matching of `hand` to `engine` (L5's module doc: greedy on the global nearest pair): pairs (index into hand, index into
/// engine), in hand order. Unmatched hand eigenvalues (more hand than engine) are left out.
pub fn match_eigenvalues(hand: &[[f64; 2]], engine: &[[f64; 2]]) -> Vec<(usize, usize)> {
    let mut pairs: Vec<(f64, usize, usize)> = Vec::with_capacity(hand.len() * engine.len());
    for (i, h) in hand.iter().enumerate() {
        for (j, e) in engine.iter().enumerate() {
            pairs.push(((c(*h) - c(*e)).norm(), i, j));
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
    let (mut hu, mut eu) = (vec![false; hand.len()], vec![false; engine.len()]);
    let mut out = vec![];
    for (_, i, j) in pairs {
        if !hu[i] && !eu[j] {
            hu[i] = true;
            eu[j] = true;
            out.push((i, j));
        }
    }
    out.sort();
    out
}

#[cfg(test)]
#[allow(clippy::needless_range_loop)]
fn solve_generic(mut a: Mat, mut b: Vector, n: usize, what: &'static str, out: &mut [f64]) -> Result<(), Singular> {
    let mut scale = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            scale = scale.max(a[(i, j)].abs());
        }
    }
    let tiny = 1e-14 * scale.max(f64::MIN_POSITIVE);
    for k in 0..n {
        let mut p = k;
        for i in k + 1..n {
            if a[(i, k)].abs() > a[(p, k)].abs() {
                p = i;
            }
        }
        // `!(>)` also catches a NaN pivot.
        if !(a[(p, k)].abs() > tiny) {
            return Err(Singular { what });
        }
        if p != k {
            for j in k..n {
                a.swap((k, j), (p, j));
            }
            b.swap_rows(k, p);
        }
        let inv = 1.0 / a[(k, k)];
        for i in k + 1..n {
            let f = a[(i, k)] * inv;
            if f != 0.0 {
                for j in k + 1..n {
                    a[(i, j)] -= f * a[(k, j)];
                }
                b[i] -= f * b[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut x = b[k];
        for j in k + 1..n {
            x -= a[(k, j)] * out[j];
        }
        out[k] = x / a[(k, k)];
    }
    Ok(())
}

/// What Lagrange's equations read at a seed: T alone, or L = T - V.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    Kinetic,
    Lagrangian,
}

fn hd(re: f64, e1: f64, e2: f64) -> HyperDual64 {
    HyperDual64::new(re, e1, e2, 0.0)
}

/// Lagrange's equations d/dt(dL/dq') - dL/dq = Q at `at`, solved for q'': expanded as
/// M q'' = Q + dL/dq - (d2L/dq'dq) q' - d2L/dq'dt with M = d2L/dq'2. Each second derivative is
/// the eps1*eps2 part of one hyper-dual evaluation `eval(t, q, q', part)` (of T alone where
/// the eps1 seed is on q', which V cannot see). The seeds come in a fixed order, so a caller
/// may evaluate them from stored sweeps (the diagnosis does).
#[allow(clippy::needless_range_loop)] // q, qd and the seeds are indexed together
pub fn lagrange_accel(
    at: &Point,
    qf: &[f64],
    mut eval: impl FnMut(HyperDual64, &[HyperDual64], &[HyperDual64], Part) -> HyperDual64,
    qdd: &mut [f64],
) -> Result<(), Singular> {
    let n = at.q.len();
    let mut q = [HyperDual64::from(0.0); MAX_N];
    let mut qd = [HyperDual64::from(0.0); MAX_N];
    let reset = |q: &mut [HyperDual64], qd: &mut [HyperDual64]| {
        for k in 0..n {
            q[k] = hd(at.q[k], 0.0, 0.0);
            qd[k] = hd(at.qd[k], 0.0, 0.0);
        }
    };
    let t0 = hd(at.t, 0.0, 0.0);
    let mut m = Mat::zeros();
    for i in 0..n {
        for j in i..n {
            reset(&mut q, &mut qd);
            qd[i].eps1 = 1.0;
            qd[j].eps2 += 1.0;
            // V has no q' dependence: d2L/dq'2 is d2T/dq'2 exactly (V's eps1 part is 0).
            let v = eval(t0, &q[..n], &qd[..n], Part::Kinetic).eps1eps2;
            m[(i, j)] = v;
            m[(j, i)] = v;
        }
    }
    let mut rhs = Vector::zeros();
    for i in 0..n {
        // Mixed term along the motion: q -> q + q' eps2, t -> t + eps2.
        reset(&mut q, &mut qd);
        qd[i].eps1 = 1.0;
        for k in 0..n {
            q[k].eps2 = at.qd[k];
        }
        // As for M: the eps1 (q') part of V is 0, so L's mixed term is T's.
        let mixed = eval(hd(at.t, 0.0, 1.0), &q[..n], &qd[..n], Part::Kinetic).eps1eps2;
        rhs[i] = qf[i] - mixed;
    }
    for i in (0..n).step_by(2) {
        reset(&mut q, &mut qd);
        q[i].eps1 = 1.0;
        if i + 1 < n {
            q[i + 1].eps2 = 1.0;
        }
        let l = eval(t0, &q[..n], &qd[..n], Part::Lagrangian);
        rhs[i] += l.eps1;
        if i + 1 < n {
            rhs[i + 1] += l.eps2;
        }
    }
    solve(m, rhs, n, "Lagrangian mass", qdd)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The elimination against nalgebra's LU on every size, a row swap forced by a zero leading
    /// entry, and a singular matrix refused.
    #[test]
    fn solve_matches_lu_and_refuses_singular_systems() {
        for n in 1..=MAX_N {
            let mut a = Mat::identity();
            let mut b = Vector::zeros();
            for i in 0..n {
                b[i] = 1.0 + i as f64;
                for j in 0..n {
                    a[(i, j)] = ((i * 3 + j * 5) as f64).cos() + if i == j { 10.0 } else { 0.0 };
                }
            }
            if n > 1 {
                a[(0, 0)] = 0.0;
            }
            let mut x = [0.0; MAX_N];
            solve(a, b, n, "test", &mut x).unwrap();
            let lu = a.lu().solve(&b).unwrap();
            for i in 0..n {
                assert!((x[i] - lu[i]).abs() < 1e-13 * (1.0 + lu[i].abs()), "n = {n}: {x:?} vs {lu}");
            }
        }
        let mut a = Mat::zeros();
        a[(0, 0)] = 1.0;
        a[(0, 1)] = 2.0;
        a[(1, 0)] = 2.0;
        a[(1, 1)] = 4.0;
        assert!(matches!(solve(a, Vector::zeros(), 2, "test", &mut [0.0; 2]), Err(Singular { .. })));
    }

    /// The size-specialised elimination is the generic one, bit for bit, on pivoting systems of
    /// every size (zero diagonal entries force row swaps).
    #[test]
    fn sized_solve_is_bit_identical_to_the_generic_one() {
        for n in 1..=MAX_N {
            for seed in 0..50u32 {
                let mut a = Mat::zeros();
                let mut b = Vector::zeros();
                for i in 0..n {
                    b[i] = ((seed * 7 + i as u32) as f64 * 0.37).sin();
                    for j in 0..n {
                        let v = ((seed * 13 + (i * 11 + j * 3) as u32) as f64 * 0.91).sin();
                        a[(i, j)] = if (i + j + seed as usize).is_multiple_of(5) { 0.0 } else { v };
                    }
                }
                let (mut x, mut y) = ([0.0; MAX_N], [0.0; MAX_N]);
                let r1 = solve(a, b, n, "test", &mut x);
                let r2 = solve_generic(a, b, n, "test", &mut y);
                assert_eq!(r1, r2, "n = {n}, seed {seed}");
                for i in 0..n {
                    assert_eq!(x[i].to_bits(), y[i].to_bits(), "n = {n}, seed {seed}: {x:?} vs {y:?}");
                }
            }
        }
    }
}
