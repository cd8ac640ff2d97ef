//! Property tests of the N-rotor allocation (`rotormix::multirotor`) over every preset, with no
//! failure, every single-rotor failure and every opposite-pair failure, against an independent
//! solver written here: vertex enumeration of the polytope {f in the thrust box, B_kept f = b}
//! (every basic solution: as many rotors free as there are independent equations, the others at a
//! bound) for the linear programs of levels 2 and 3, and the distance to the convex hull of the
//! roll/pitch images of the box's corners for level 1 when the desired roll and pitch cannot be met.
//!
//! Checked for every allocation: finite thrusts and commands, every thrust within its limits, a
//! failed rotor at zero thrust and `u_min`; roll and pitch met whenever they can be met, and else no
//! farther off than the best box point; the collective thrust then the best achievable with roll and
//! pitch met, and the yaw torque the best achievable with both. At zero demand with motors whose idle
//! thrust is zero, no motor leaves idle.

use nalgebra::Vector3;
use proptest::prelude::*;
use rotormix::airframe::Wrench;
use rotormix::multirotor::{Multirotor, MultirotorAllocation, MultirotorAllocator, Preset};
use rotormix::rotor::{DragTorqueMap, Quadratic, RotorModel};

const ARM: f64 = 0.17;

/// The paper's reference rotor (idle thrust 0.6 N, 2.8 N at full command).
fn paper_model() -> RotorModel<f64> {
    rotormix::reference::paper_rotor_model().unwrap()
}

/// A rotor with zero thrust at idle: f(u) = 2u² + 2u N on [0, 1], τ(u) = 0.04u² + 0.03u N m.
fn zero_idle_model() -> RotorModel<f64> {
    let torque = DragTorqueMap::Polynomial(Quadratic::new(0.04, 0.03, 0.0));
    RotorModel::new(Quadratic::new(2.0, 2.0, 0.0), torque, 0.0, 1.0).unwrap()
}

/// No failure, each single failure, each pair of rotors at opposite positions.
fn failure_patterns(frame: &Multirotor<f64>) -> Vec<Vec<usize>> {
    let n = frame.len();
    let mut out = vec![vec![]];
    out.extend((0..n).map(|i| vec![i]));
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (frame.position(i).unwrap(), frame.position(j).unwrap());
            if (a[0] + b[0]).hypot(a[1] + b[1]) < 1e-9 {
                out.push(vec![i, j]);
            }
        }
    }
    out
}

/// The allocation problem as the oracle sees it: per working rotor its column of eq. (1N) (roll,
/// pitch, thrust, yaw with the κ the allocation used) and its thrust range.
struct Problem {
    columns: Vec<[f64; 4]>,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

impl Problem {
    fn new(frame: &Multirotor<f64>, out: &MultirotorAllocation<f64>) -> Self {
        let mut p = Problem { columns: vec![], lo: vec![], hi: vec![] };
        for i in (0..frame.len()).filter(|&i| frame.working(i)) {
            let [x, y] = frame.position(i).unwrap();
            p.columns.push([y, -x, 1.0, frame.directions()[i] * out.kappa[i]]);
            p.lo.push(frame.lower()[i]);
            p.hi.push(frame.upper()[i]);
        }
        p
    }

    fn rows(&self, axes: &[usize]) -> Vec<Vec<f64>> {
        axes.iter().map(|&k| self.columns.iter().map(|c| c[k]).collect()).collect()
    }

    /// Every vertex of {lo ≤ f ≤ hi, A f = b} (A the rows of `axes`).
    fn vertices(&self, axes: &[usize], b: &[f64]) -> Vec<Vec<f64>> {
        let n = self.columns.len();
        let Some((a, b)) = independent_rows(&self.rows(axes), b) else { return vec![] };
        let m = a.len();
        let mut out = vec![];
        for basic in subsets(n, m) {
            let rest: Vec<usize> = (0..n).filter(|i| !basic.contains(i)).collect();
            for corner in 0..1usize << rest.len() {
                let mut f = vec![0.0; n];
                for (bit, &i) in rest.iter().enumerate() {
                    f[i] = if corner >> bit & 1 == 1 { self.hi[i] } else { self.lo[i] };
                }
                let square: Vec<Vec<f64>> = a.iter().map(|row| basic.iter().map(|&j| row[j]).collect()).collect();
                let rhs: Vec<f64> =
                    a.iter().zip(&b).map(|(row, &bk)| bk - rest.iter().map(|&i| row[i] * f[i]).sum::<f64>()).collect();
                let Some(x) = solve(square, rhs) else { continue };
                for (&j, &xj) in basic.iter().zip(&x) {
                    f[j] = xj;
                }
                let tol = 1e-9 * (1.0 + self.hi.iter().cloned().fold(0.0, f64::max));
                if (0..n).all(|i| f[i] >= self.lo[i] - tol && f[i] <= self.hi[i] + tol) {
                    out.push(f);
                }
            }
        }
        out
    }

    /// The range of row `axis` · f over the vertices.
    fn range(&self, axis: usize, vertices: &[Vec<f64>]) -> (f64, f64) {
        let values = vertices.iter().map(|f| f.iter().zip(&self.columns).map(|(fi, c)| fi * c[axis]).sum::<f64>());
        values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
    }

    /// The distance from `d` to the set of roll/pitch torques the box can produce (a zonotope: the
    /// convex hull of its corners' images).
    fn roll_pitch_distance(&self, d: [f64; 2]) -> f64 {
        let n = self.columns.len();
        let points: Vec<[f64; 2]> = (0..1usize << n)
            .map(|corner| {
                (0..n).fold([0.0, 0.0], |acc, i| {
                    let f = if corner >> i & 1 == 1 { self.hi[i] } else { self.lo[i] };
                    [acc[0] + self.columns[i][0] * f, acc[1] + self.columns[i][1] * f]
                })
            })
            .collect();
        distance_to_hull(&convex_hull(points), d)
    }
}

/// The rows of `a` (with `b`) reduced to independent ones by Gaussian elimination with partial
/// pivoting; `None` when a dependent row's right-hand side disagrees (no solution).
fn independent_rows(a: &[Vec<f64>], b: &[f64]) -> Option<(Vec<Vec<f64>>, Vec<f64>)> {
    let mut rows: Vec<(Vec<f64>, f64)> = a.iter().cloned().zip(b.iter().cloned()).collect();
    let n = a.first().map_or(0, |r| r.len());
    let scale = a.iter().flatten().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    let mut rank = 0;
    for col in 0..n {
        let Some(p) = (rank..rows.len()).max_by(|&i, &j| rows[i].0[col].abs().total_cmp(&rows[j].0[col].abs())) else {
            break;
        };
        if rows[p].0[col].abs() <= 1e-10 * scale {
            continue;
        }
        rows.swap(rank, p);
        for r in 0..rows.len() {
            if r != rank {
                let factor = rows[r].0[col] / rows[rank].0[col];
                let pivot = rows[rank].clone();
                for (x, y) in rows[r].0.iter_mut().zip(&pivot.0) {
                    *x -= factor * y;
                }
                rows[r].1 -= factor * pivot.1;
            }
        }
        rank += 1;
    }
    let bscale = b.iter().fold(1e-12f64, |m, x| m.max(x.abs()));
    if rows[rank..].iter().any(|(_, bk)| bk.abs() > 1e-8 * bscale) {
        return None;
    }
    rows.truncate(rank);
    Some(rows.into_iter().unzip())
}

fn subsets(n: usize, m: usize) -> Vec<Vec<usize>> {
    if m == 0 {
        return vec![vec![]];
    }
    (0..n)
        .flat_map(|first| {
            subsets(n, m - 1).into_iter().filter(move |s| s.iter().all(|&j| j > first)).map(move |mut s| {
                s.insert(0, first);
                s
            })
        })
        .collect()
}

/// Gaussian elimination with partial pivoting; `None` for a (near-)singular matrix.
fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<f64>) -> Option<Vec<f64>> {
    let m = b.len();
    let scale = a.iter().flatten().fold(0.0f64, |s, x| s.max(x.abs()));
    for col in 0..m {
        let p = (col..m).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[p][col].abs() <= 1e-9 * scale {
            return None;
        }
        a.swap(col, p);
        b.swap(col, p);
        let pivot = a[col].clone();
        for r in col + 1..m {
            let factor = a[r][col] / pivot[col];
            for (x, &p) in a[r].iter_mut().zip(&pivot).skip(col) {
                *x -= factor * p;
            }
            b[r] -= factor * b[col];
        }
    }
    let mut x = vec![0.0; m];
    for r in (0..m).rev() {
        x[r] = (b[r] - (r + 1..m).map(|c| a[r][c] * x[c]).sum::<f64>()) / a[r][r];
    }
    Some(x)
}

/// Andrew's monotone chain (collinear points dropped).
fn convex_hull(mut p: Vec<[f64; 2]>) -> Vec<[f64; 2]> {
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() < 3 {
        return p;
    }
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    let mut hull: Vec<[f64; 2]> = vec![];
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> =
            if pass == 0 { Box::new(p.iter()) } else { Box::new(p.iter().rev()) };
        for &q in iter {
            while hull.len() >= start + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0 {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    hull
}

fn distance_to_hull(hull: &[[f64; 2]], d: [f64; 2]) -> f64 {
    let seg = |a: [f64; 2], b: [f64; 2]| {
        let (vx, vy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = vx * vx + vy * vy;
        let t = if len2 > 0.0 { (((d[0] - a[0]) * vx + (d[1] - a[1]) * vy) / len2).clamp(0.0, 1.0) } else { 0.0 };
        (d[0] - a[0] - t * vx).hypot(d[1] - a[1] - t * vy)
    };
    let k = hull.len();
    if k >= 3 {
        let inside = (0..k).all(|i| {
            let (a, b) = (hull[i], hull[(i + 1) % k]);
            (b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]) >= 0.0
        });
        if inside {
            return 0.0;
        }
    }
    (0..k).map(|i| seg(hull[i], hull[(i + 1) % k])).fold(f64::INFINITY, f64::min)
}

/// Which level the oracle found to give way first (0: roll/pitch, 1: thrust, 2: yaw, 3: none).
type FirstGiven = usize;

/// Checks one allocation against the oracle (see the module documentation).
fn check(frame: &Multirotor<f64>, desired: &Wrench<f64>) -> Result<FirstGiven, TestCaseError> {
    let out =
        MultirotorAllocator::default().allocate(frame, desired).map_err(|e| TestCaseError::fail(format!("{e}")))?;
    let (u_min, u_max) = frame.model().command_range();
    prop_assert!(out.converged, "budget ran out: {out:?}");
    for i in 0..frame.len() {
        let (f, u) = (out.thrusts[i], out.commands[i]);
        prop_assert!(f.is_finite() && u.is_finite());
        prop_assert!(f >= frame.lower()[i] && f <= frame.upper()[i], "rotor {i}: {f} outside limits");
        prop_assert!((u_min..=u_max).contains(&u));
        if !frame.working(i) {
            prop_assert!(f == 0.0 && u == u_min);
        }
    }
    let p = Problem::new(frame, &out);
    let a = out.allocated;
    let fmax: f64 = p.hi.iter().sum();
    let tol = 1e-7 * fmax;
    let d = [desired.torque.x, desired.torque.y];
    let miss = (a.torque.x - d[0]).hypot(a.torque.y - d[1]);
    let roll_pitch = p.vertices(&[0, 1], &d);
    if roll_pitch.is_empty() {
        let best = p.roll_pitch_distance(d);
        prop_assert!(
            miss <= best + tol * ARM,
            "roll/pitch miss {miss}, best possible {best}: n {} working {:?} {out:?}",
            frame.len(),
            (0..frame.len()).map(|i| frame.working(i)).collect::<Vec<_>>()
        );
        return Ok(0);
    }
    prop_assert!(miss <= tol * ARM, "roll/pitch feasible but missed by {miss}: {out:?}");
    let (f_lo, f_hi) = p.range(2, &roll_pitch);
    let thrust = desired.collective_thrust.clamp(f_lo, f_hi);
    prop_assert!(
        (a.collective_thrust - thrust).abs() <= tol,
        "F {} vs best {thrust}: n {} working {:?} {out:?}",
        a.collective_thrust,
        frame.len(),
        (0..frame.len()).map(|i| frame.working(i)).collect::<Vec<_>>()
    );
    let both = p.vertices(&[0, 1, 2], &[d[0], d[1], thrust]);
    prop_assert!(!both.is_empty());
    let (y_lo, y_hi) = p.range(3, &both);
    let yaw = desired.torque.z.clamp(y_lo, y_hi);
    prop_assert!((a.torque.z - yaw).abs() <= tol * 0.02, "yaw {} vs best {yaw} in [{y_lo}, {y_hi}]", a.torque.z);
    Ok(if thrust != desired.collective_thrust {
        1
    } else if yaw != desired.torque.z {
        2
    } else {
        3
    })
}

/// The oracle is not vacuous: on a grid of demands every case occurs (roll/pitch unreachable,
/// thrust given way, yaw given way, everything met), for frames with and without failures.
#[test]
fn every_priority_case_occurs() {
    let mut seen = [[0usize; 4]; 2];
    for frame in frames(paper_model()) {
        let failed = (0..frame.len()).any(|i| !frame.working(i)) as usize;
        let n = frame.len() as f64;
        for (roll, yaw, thrust) in
            [(0.0, 0.0, 0.3), (0.9, 0.0, 0.3), (0.2, 0.0, 0.9), (0.0, 0.9, 0.3), (0.0, 0.05, 0.35)]
        {
            let desired = Wrench::new(
                Vector3::new(roll * ARM * 2.8 * n / 4.0, 0.0, yaw * 0.017 * 2.8 * n / 4.0),
                thrust * 2.8 * n,
            );
            seen[failed][check(&frame, &desired).unwrap()] += 1;
        }
    }
    println!("first level given way (roll/pitch, thrust, yaw, none), healthy then failed: {seen:?}");
    assert!(seen.iter().flatten().all(|&k| k > 0), "{seen:?}");
}

/// Every preset with every failure pattern (the failed rotors marked failed, or for odd patterns
/// given fitness 0, which must act the same).
fn frames(model: RotorModel<f64>) -> Vec<Multirotor<f64>> {
    let mut out = vec![];
    for preset in Preset::ALL {
        let healthy = Multirotor::preset(preset, ARM, model).unwrap();
        for (k, pattern) in failure_patterns(&healthy).into_iter().enumerate() {
            let mut f = healthy;
            for i in pattern {
                if k % 2 == 0 {
                    f.set_failed(i, true).unwrap();
                } else {
                    f.set_fitness(i, 0.0).unwrap();
                }
            }
            out.push(f);
        }
    }
    out
}

#[test]
fn zero_demand_leaves_every_motor_idle() {
    let zero = Wrench::new(Vector3::zeros(), 0.0);
    for frame in frames(zero_idle_model()) {
        let out = MultirotorAllocator::default().allocate(&frame, &zero).unwrap();
        for i in 0..frame.len() {
            assert_eq!(out.thrusts[i], 0.0, "{:?}", out);
            assert_eq!(out.commands[i], 0.0);
        }
    }
    // With idle thrust above zero the healthy frames stay at idle too; with failures roll and pitch
    // may need some rotors above idle, and the oracle checks that no more thrust is used than that.
    for frame in frames(paper_model()) {
        check(&frame, &zero).unwrap();
        if (0..frame.len()).all(|i| frame.working(i)) {
            let out = MultirotorAllocator::default().allocate(&frame, &zero).unwrap();
            assert!((0..frame.len()).all(|i| out.commands[i] == -1.0), "{out:?}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Random demands, from hover to far beyond the limits, for every preset and failure pattern.
    #[test]
    fn priorities_hold_for_every_preset_and_failure(
        roll in -1.0f64..1.0, pitch in -1.0f64..1.0, yaw in -1.0f64..1.0, thrust in 0.0f64..1.2,
        zero_idle in proptest::bool::ANY,
    ) {
        let model = if zero_idle { zero_idle_model() } else { paper_model() };
        for frame in frames(model) {
            let n = frame.len() as f64;
            let f_max = model.thrust_max();
            // Scales: each axis' authority at half the thrust range.
            let torque = ARM * f_max * n / 4.0;
            let desired = Wrench::new(
                Vector3::new(roll * torque, pitch * torque, yaw * 0.017 * f_max * n / 4.0),
                thrust * f_max * n,
            );
            check(&frame, &desired)?;
        }
    }

    /// The same in f32: finite commands within their range and thrusts within their limits.
    #[test]
    fn f32_allocations_stay_finite_and_within_limits(
        roll in -1.0f32..1.0, pitch in -1.0f32..1.0, yaw in -1.0f32..1.0, thrust in 0.0f32..1.2,
    ) {
        let model = rotormix::reference::paper_rotor_model::<f32>().unwrap();
        for preset in Preset::ALL {
            let healthy = Multirotor::preset(preset, 0.17f32, model).unwrap();
            for i in 0..healthy.len() {
                let mut frame = healthy;
                frame.set_failed(i, true).unwrap();
                let n = frame.len() as f32;
                let desired = Wrench::new(Vector3::new(roll * 0.3, pitch * 0.3, yaw * 0.03), thrust * 2.8 * n);
                let out = MultirotorAllocator::default().allocate(&frame, &desired).unwrap();
                for k in 0..frame.len() {
                    prop_assert!(out.thrusts[k] >= frame.lower()[k] && out.thrusts[k] <= frame.upper()[k]);
                    prop_assert!(out.commands[k].is_finite() && (-1.0..=1.0).contains(&out.commands[k]));
                }
            }
        }
    }
}
