//! Multirotors of N = 4 to 12 rotors: the airframe with per-rotor limits, fitness and failure, the
//! iterative mixer of section IV for N rotors, and Algorithm 1 generalized to N rotors with strict
//! priorities. See `docs/multirotor.md`.
//!
//! The paper's quadrotor path ([`crate::mixer`], [`crate::saturation`]) is untouched; this module is
//! the general one, for any N (four included) and for rotors that fail.
//!
//! # Eqs. (1)–(2) for N rotors
//! A rotor at `(x_i, y_i)` (m, body frame) with thrust `f_i` (N) along body +z and drag-torque sign
//! `s_i = ±1` adds `(y_i f_i, −x_i f_i, s_i κ_i f_i)` to the body torque η and `f_i` to the
//! collective thrust F = m c:
//!
//! `[η_x, η_y, F, η_z]ᵀ = B(κ) f`, rows of B(κ): (y_i), (−x_i), (1), (s_i κ_i) (eq. 1N),
//!
//! in this order, which is the priority order of Algorithm 1 (roll and pitch, then collective
//! thrust, then yaw). κ_i = κ(f_i / γ_i) (eq. 5 with the rotor fitness γ_i, as [`crate::rotor::RotorSet`]
//! defines it), and rotor i's thrust range is `[γ_i f_min,i, γ_i f_max,i]`.
//!
//! # Allocation ([`MultirotorAllocator::allocate`])
//! 1. **Iterative mixer** (section IV, eq. 13 for N rotors): equal thrusts F / N_active for the first
//!    κ, then κ_i = κ(f_i) and the solve of (1N), iterated. The solve is the minimum-norm solution of
//!    (1N) over the working rotors, which among all thrusts that achieve the wrench is the one of
//!    least thrust spread Σ (f_i − F/N_active)² (since Σ f_i² = Σ (f_i − F/N)² + F²/N at fixed F).
//!    The rows are orthonormalized in priority order (Gram–Schmidt, rank-revealing: a row whose
//!    part orthogonal to the rows before it is below [`rank_tolerance`] times its norm is dependent
//!    and dropped, never inverted), so an axis that the working rotors cannot reach independently
//!    is dropped lowest priority first, yaw first, and reported in [`Axes`] `unreachable`.
//! 2. If that solution is within every rotor's limits, it is the allocation (nothing gave way but
//!    the unreachable axes), unless roll or pitch is unreachable: they form one level, so step 3
//!    then finds their least-squares best.
//! 3. Else (as in the paper, κ is kept from the last mix) **prioritized saturation**: strict
//!    lexicographic optimization, each level the best achievable given the levels above it and the
//!    per-rotor limits:
//!    * level 1: minimize ‖(η_x, η_y) − (η_x, η_y)_des‖² over the thrust box;
//!    * level 2: minimize (F − F_des)² with roll and pitch kept at level 1's values;
//!    * level 3: minimize (η_z − η_z,des)² with roll, pitch and F kept;
//!    * level 4 (the null-space criterion): minimize Σ f_i² (least thrust spread) with all four kept.
//!
//!    Each level is a convex quadratic program over the box with equality constraints, solved by a
//!    primal active-set method from the previous level's solution (the first from the clipped
//!    minimum-norm thrusts of the roll, pitch and thrust rows alone; when those are within the
//!    limits, they meet levels 1 and 2 and the method starts at level 3 there).
//!    Where the desired roll and pitch lie outside what the box can produce, level 1 is solved in
//!    closed form instead (the nearest edge of the roll/pitch zonotope), and a level whose optimum
//!    is a single point ends the saturation there.
//!    Every iterate is within the limits, so even when the iteration budget
//!    ([`MultirotorAllocator::with_budget`]) runs out the thrusts are feasible; the allocation then
//!    says it did not converge.
//! 4. Motor commands u_i = u(f_i / γ_i) (eq. 3 inverted); a failed rotor gets `u_min`.
//!
//! The result reports the allocated and the unallocated wrench (desired − allocated, for
//! anti-windup) and which axes gave way.

// Several per-rotor arrays are indexed side by side over 0..N with N provably at most 12, so
// no index check (and no panic path, which the firmware's link test forbids) remains.
#![allow(clippy::needless_range_loop)]

mod active_set;
mod lanes;

use crate::airframe::Wrench;
use crate::error::{check_finite, Error};
use crate::rotor::RotorModel;
use crate::scalar::lanes::Lanes;
use crate::scalar::max;
use crate::Real;
use active_set::{orthonormalize, FixedBasis, Levels, Rows};
use lanes::{GROUPS, V};

/// All rotor slots in lanes.
type W<T> = V<T, GROUPS>;
use nalgebra::Vector3;

/// The most rotors an airframe holds (storage is sized for it: no heap).
pub const MAX_ROTORS: usize = 12;

/// The fewest rotors of an airframe (four independent axes need four rotors).
pub const MIN_ROTORS: usize = 4;

/// The relative tolerance of the rank-revealing orthonormalization: a row of (1N) whose part
/// orthogonal to the higher-priority rows is at most this times its norm is dependent on them.
/// √ε of the scalar type (3.5·10⁻⁴ in `f32`, 1.5·10⁻⁸ in `f64`).
pub fn rank_tolerance<T: Real>() -> T {
    T::default_epsilon().sqrt()
}

/// Per-rotor arrays of the fixed capacity.
pub type PerRotor<T> = [T; MAX_ROTORS];

/// Axes of the wrench as bit flags (stable values, shared with the C ABI).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Hash)]
pub struct Axes(pub u8);

impl Axes {
    /// Roll torque η_x.
    pub const ROLL: u8 = 1;
    /// Pitch torque η_y.
    pub const PITCH: u8 = 2;
    /// Collective thrust F.
    pub const COLLECTIVE_THRUST: u8 = 4;
    /// Yaw torque η_z.
    pub const YAW: u8 = 8;

    /// `true` when no flag is set.
    pub fn none(self) -> bool {
        self.0 == 0
    }

    /// `true` when the given flag is set.
    pub fn has(self, flag: u8) -> bool {
        self.0 & flag != 0
    }
}

/// The standard airframes. Rotors are numbered clockwise seen from above, starting with the first
/// rotor clockwise from straight ahead (rotor 1 of eq. (1) for the quad X); drag-torque signs
/// alternate `+1, −1, …` starting at rotor 1 unless stated. Angles are measured from body +x
/// towards body +y (counter-clockwise seen from above), so clockwise numbering means decreasing
/// angle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Preset {
    /// The paper's quad X (eq. 1): rotors at 45°, −45°, −135°, 135°.
    QuadX,
    /// Quad +: rotors at 0° (front), −90°, 180°, 90°.
    QuadPlus,
    /// Hexa X: rotors at 30°, −30°, −90°, −150°, 150°, 90°.
    HexaX,
    /// Hexa +: rotors at 0°, −60°, −120°, 180°, 120°, 60°.
    HexaPlus,
    /// The hexa X positions with the non-alternating signs `+ + − − + −` (the "PPNNPN" hexacopter
    /// of Schneider et al., 2012, which keeps yaw authority after some single-rotor failures that
    /// the alternating hexa does not survive with yaw).
    HexaPpnnpn,
    /// Octo X: rotors at 22.5° − k 45°, k = 0..7.
    OctoX,
    /// Coaxial X8: the quad X arms, each with an upper rotor (1–4, the quad X's signs) and a lower
    /// rotor (5–8, under rotors 1–4, opposite signs), at the same (x, y).
    CoaxialX8,
}

impl Preset {
    /// Every preset.
    pub const ALL: [Preset; 7] = [
        Preset::QuadX,
        Preset::QuadPlus,
        Preset::HexaX,
        Preset::HexaPlus,
        Preset::HexaPpnnpn,
        Preset::OctoX,
        Preset::CoaxialX8,
    ];

    /// The number of rotors.
    pub const fn rotors(self) -> usize {
        match self {
            Preset::QuadX | Preset::QuadPlus => 4,
            Preset::HexaX | Preset::HexaPlus | Preset::HexaPpnnpn => 6,
            Preset::OctoX | Preset::CoaxialX8 => 8,
        }
    }

    /// Rotor i's arm angle in degrees and drag-torque sign.
    fn rotor(self, i: usize) -> (f64, f64) {
        let alternating = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
        let k = i as f64;
        match self {
            Preset::QuadX => (45.0 - 90.0 * k, alternating),
            Preset::QuadPlus => (-90.0 * k, alternating),
            Preset::HexaX => (30.0 - 60.0 * k, alternating),
            Preset::HexaPlus => (-60.0 * k, alternating),
            Preset::HexaPpnnpn => (30.0 - 60.0 * k, if matches!(i, 2 | 3 | 5) { -1.0 } else { 1.0 }),
            Preset::OctoX => (22.5 - 45.0 * k, alternating),
            Preset::CoaxialX8 => {
                let (angle, s) = Preset::QuadX.rotor(i % 4);
                (angle, if i < 4 { s } else { -s })
            }
        }
    }
}

/// An airframe of N rotors (4 ≤ N ≤ [`MAX_ROTORS`]) sharing one motor type: per rotor the position,
/// the drag-torque sign, the thrust limits, the fitness factor and whether it failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multirotor<T: Real> {
    count: usize,
    x: PerRotor<T>,
    y: PerRotor<T>,
    directions: PerRotor<T>,
    model: RotorModel<T>,
    /// Load-cell thrust limits per rotor (γ = 1), N.
    limits: [[T; 2]; MAX_ROTORS],
    fitness: PerRotor<T>,
    failed: [bool; MAX_ROTORS],
    /// Derived: the thrust ranges γ_i [f_min,i, f_max,i] of the working rotors (not failed, γ > 0;
    /// 0 for the others).
    lower: PerRotor<T>,
    upper: PerRotor<T>,
    /// Derived: the orthonormal basis of the roll, pitch and collective thrust rows of (1N) on the
    /// working rotors (independent of κ).
    fixed: FixedBasis<T>,
    /// Derived: γ_i f_max,i with γ_i taken as at least 1 (the healthy frame's reach), N, and the
    /// first three entries of [`Multirotor::authority`].
    reach: PerRotor<T>,
    authority: [T; 3],
    /// Derived: for each working rotor j, how far the desired roll and pitch torques must lie on
    /// either side of the roll/pitch zonotope's edges normal to rotor j's column to be clearly
    /// outside them, in units of that column's length (see `active_set::nearest_edge`).
    edge_reach: PerRotor<T>,
    /// Derived: 1 for the working rotors, 0 for the others, and the same as bits.
    on: PerRotor<T>,
    on_bits: u16,
    /// Derived: every rotor has the same fitness γ_0 > 0 (κ at equal thrusts is one evaluation).
    shared_fitness: bool,
    /// Derived: whether the yaw row at one κ on every working rotor is independent of the roll,
    /// pitch and thrust rows there ([`active_set::FixedBasis::yaw_at_equal_kappa`]: 1 yes, 0 no, 2
    /// too close to the rank tolerance to decide for every κ).
    yaw_at_equal_kappa: u8,
    /// Derived: the working rotors without which that yaw row stays clearly independent
    /// ([`active_set::yaw_without`]).
    yaw_without: u16,
}

impl<T: Real> Multirotor<T> {
    /// A preset with arm length `arm` m (centre to rotor axis), every rotor of `model`, healthy.
    pub fn preset(preset: Preset, arm: T, model: RotorModel<T>) -> Result<Self, Error> {
        check_finite(&[arm])?;
        if arm <= T::zero() {
            return Err(Error::InvalidGeometry);
        }
        let n = preset.rotors();
        let mut positions = [[T::zero(); 2]; MAX_ROTORS];
        let mut directions = [T::zero(); MAX_ROTORS];
        for (i, (p, d)) in positions.iter_mut().zip(directions.iter_mut()).take(n).enumerate() {
            let (deg, s) = preset.rotor(i);
            let (sin, cos) = <f64 as nalgebra::ComplexField>::sin_cos(deg.to_radians());
            *p = [arm * T::lit(cos), arm * T::lit(sin)];
            *d = T::lit(s);
        }
        Self::new(positions.get(..n).unwrap_or(&[]), directions.get(..n).unwrap_or(&[]), model)
    }

    /// Any airframe: rotor positions `(x_i, y_i)` in m (body frame, relative to the centre of mass)
    /// and drag-torque signs `s_i` (±1) about body z, all rotors of `model` with its thrust limits,
    /// fitness 1, healthy.
    ///
    /// Refused with [`Error::InvalidRotor`] unless 4 ≤ N ≤ 12 and the lengths agree, and with
    /// [`Error::InvalidGeometry`] unless every sign is ±1,
    /// the healthy rotors reach all four axes independently (rank 4 of (1N) at κ = κ(f_max / 2),
    /// by the rank-revealing orthonormalization) and raising the collective thrust alone raises every
    /// rotor's thrust (so hovering needs no rotor at zero). Non-finite values give
    /// [`Error::NonFiniteParameter`].
    pub fn new(positions: &[[T; 2]], directions: &[T], model: RotorModel<T>) -> Result<Self, Error> {
        let n = positions.len();
        if !(MIN_ROTORS..=MAX_ROTORS).contains(&n) || directions.len() != n {
            return Err(Error::InvalidRotor);
        }
        check_finite(positions.as_flattened())?;
        check_finite(directions)?;
        if directions.iter().any(|&s| s != T::one() && s != -T::one()) {
            return Err(Error::InvalidGeometry);
        }
        let mut frame = Self {
            count: n,
            x: [T::zero(); MAX_ROTORS],
            y: [T::zero(); MAX_ROTORS],
            directions: [T::zero(); MAX_ROTORS],
            model,
            limits: [[model.thrust_min(), model.thrust_max()]; MAX_ROTORS],
            fitness: [T::one(); MAX_ROTORS],
            failed: [false; MAX_ROTORS],
            lower: [T::zero(); MAX_ROTORS],
            upper: [T::zero(); MAX_ROTORS],
            fixed: FixedBasis::empty(),
            reach: [T::zero(); MAX_ROTORS],
            authority: [T::zero(); 3],
            edge_reach: [T::zero(); MAX_ROTORS],
            on: [T::zero(); MAX_ROTORS],
            on_bits: 0,
            shared_fitness: false,
            yaw_at_equal_kappa: 2,
            yaw_without: 0,
        };
        let slots = frame.x.iter_mut().zip(frame.y.iter_mut()).zip(frame.directions.iter_mut());
        for (((x, y), d), (p, &s)) in slots.zip(positions.iter().zip(directions)) {
            (*x, *y, *d) = (p[0], p[1], s);
        }
        frame.derive();
        let rows = Rows::new(&frame, &[model.fitted_kappa(model.thrust_max() * T::lit(0.5)); MAX_ROTORS]);
        let basis = orthonormalize(&rows, 4, W::load(&frame.on));
        if basis.independent != [true; 4] {
            return Err(Error::InvalidGeometry);
        }
        // The thrust of the minimum-norm solution for F = 1 N, roll, pitch and yaw 0.
        let per_newton = basis.solve(&[T::zero(), T::zero(), T::one(), T::zero()]).store();
        if per_newton.iter().take(n).any(|&h| h <= T::zero()) {
            return Err(Error::InvalidGeometry);
        }
        Ok(frame)
    }

    /// Recomputes the working rotors and their thrust ranges.
    fn derive(&mut self) {
        for i in 0..MAX_ROTORS {
            let g = self.fitness[i];
            let working = i < self.count && !self.failed[i] && g > T::zero();
            let on = if working { g } else { T::zero() };
            self.lower[i] = on * self.limits[i][0];
            self.upper[i] = on * self.limits[i][1];
            self.on[i] = if working { T::one() } else { T::zero() };
            self.on_bits = (self.on_bits & !(1 << i)) | ((working as u16) << i);
        }

        let gamma = self.fitness[0];
        self.shared_fitness = gamma > T::zero() && (0..self.n()).all(|i| self.fitness[i] == gamma);
        let mut authority = [T::zero(); 3];
        for i in 0..self.n() {
            let hi = self.limits[i][1] * max(self.fitness[i], T::one());
            self.reach[i] = hi;
            authority[0] += self.y[i].abs() * hi;
            authority[1] += self.x[i].abs() * hi;
            authority[2] += hi;
        }
        self.authority = authority;
        let rows = Rows::new(self, &[T::zero(); MAX_ROTORS]);
        self.fixed = FixedBasis::new(&rows, W::load(&self.on));
        let at_one = Rows::new(self, &[T::one(); MAX_ROTORS]);
        self.yaw_at_equal_kappa = self.fixed.yaw_at_equal_kappa(&at_one, W::load(&self.on));
        self.yaw_without = active_set::yaw_without(&at_one, self.on_bits);
        self.edge_reach = active_set::edge_reach(&rows, W::load(&self.lower), W::load(&self.upper), &authority).store();
    }

    /// N, provably at most [`MAX_ROTORS`] (so that loops up to it index the arrays without checks).
    fn n(&self) -> usize {
        self.count.min(MAX_ROTORS)
    }

    /// The groups of four lanes that hold rotors, ⌈N / 4⌉.
    fn groups(&self) -> usize {
        self.n().div_ceil(4)
    }

    fn check_index(&self, rotor: usize) -> Result<(), Error> {
        if rotor < self.n() {
            Ok(())
        } else {
            Err(Error::InvalidRotor)
        }
    }

    /// Sets rotor `rotor`'s (index 0..N) fitness γ in [0, 2] ([`Error::InvalidFitness`] outside,
    /// [`Error::InvalidRotor`] for an index ≥ N). γ = 0 removes the rotor as a failure does.
    pub fn set_fitness(&mut self, rotor: usize, fitness: T) -> Result<(), Error> {
        self.check_index(rotor)?;
        check_finite(&[fitness])?;
        if fitness < T::zero() || fitness > T::lit(2.0) {
            return Err(Error::InvalidFitness);
        }
        self.fitness[rotor] = fitness;
        self.derive();
        Ok(())
    }

    /// Marks rotor `rotor` (index 0..N) failed (removed from the allocation, commanded `u_min`) or
    /// working again.
    pub fn set_failed(&mut self, rotor: usize, failed: bool) -> Result<(), Error> {
        self.check_index(rotor)?;
        self.failed[rotor] = failed;
        self.derive();
        Ok(())
    }

    /// Narrows rotor `rotor`'s load-cell thrust limits to `[f_min, f_max]` N, which must lie within
    /// the model's ([`Error::InvalidThrustRange`]).
    pub fn set_thrust_limits(&mut self, rotor: usize, f_min: T, f_max: T) -> Result<(), Error> {
        self.check_index(rotor)?;
        check_finite(&[f_min, f_max])?;
        if f_min < self.model.thrust_min() || f_max > self.model.thrust_max() || f_min >= f_max {
            return Err(Error::InvalidThrustRange);
        }
        self.limits[rotor] = [f_min, f_max];
        self.derive();
        Ok(())
    }

    /// N, the number of rotors.
    pub fn len(&self) -> usize {
        self.count
    }

    /// Always `false` (an airframe has at least four rotors).
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// The shared motor model.
    pub fn model(&self) -> &RotorModel<T> {
        &self.model
    }

    /// Rotor i's position (x_i, y_i), m (`None` for an index ≥ N).
    pub fn position(&self, rotor: usize) -> Option<[T; 2]> {
        (rotor < self.n()).then(|| [self.x[rotor], self.y[rotor]])
    }

    /// Drag-torque signs s_i (entries ≥ N are 0).
    pub fn directions(&self) -> &PerRotor<T> {
        &self.directions
    }

    /// Fitness factors γ_i.
    pub fn fitness(&self) -> &PerRotor<T> {
        &self.fitness
    }

    /// `true` for a rotor that takes part in the allocation (not failed, γ > 0; `false` for an
    /// index ≥ N).
    pub fn working(&self, rotor: usize) -> bool {
        rotor < MAX_ROTORS && self.on_bits >> rotor & 1 != 0
    }

    /// Lower thrust limits γ_i f_min,i, N (0 for failed rotors).
    pub fn lower(&self) -> &PerRotor<T> {
        &self.lower
    }

    /// Upper thrust limits γ_i f_max,i, N (0 for failed rotors).
    pub fn upper(&self) -> &PerRotor<T> {
        &self.upper
    }

    /// κ_i(f_i) = κ(f_i / γ_i) (the model's hot-path κ fit, eq. 5) for the working rotors, 0 for the
    /// others, m.
    pub fn kappa(&self, thrusts: &PerRotor<T>) -> PerRotor<T> {
        self.kappa_on(W::load(thrusts)).store()
    }

    /// [`Multirotor::kappa`] on the first G groups of four lanes (which hold every rotor).
    fn kappa_on<const G: usize>(&self, thrusts: V<T, G>) -> V<T, G> {
        // (A rotor of fitness 0 does not work: its quotient, 0 / 0, is not used.)
        let f = thrusts.div(V::load(&self.fitness));
        let k = f.map_groups(self.groups(), |x| self.model.fitted_kappa_lanes(x));
        V::load(&self.on).select_gt(V::zero(), k, V::zero())
    }

    /// [`Multirotor::kappa`] for every working rotor at thrust `f`, N (one evaluation when the
    /// working rotors share their fitness).
    fn kappa_equal<const G: usize>(&self, f: T) -> PerRotor<T> {
        let on = V::<T, G>::load(&self.on);
        if self.shared_fitness {
            on.scale(self.model.fitted_kappa(f / self.fitness[0])).store()
        } else {
            self.kappa_on(on.scale(f)).store()
        }
    }

    /// The wrench of eq. (1N) for thrusts f_i (N) and coefficients κ_i (m).
    pub fn wrench(&self, thrusts: &PerRotor<T>, kappa: &PerRotor<T>) -> Wrench<T> {
        self.wrench_on(W::load(thrusts), W::load(kappa))
    }

    /// [`Multirotor::wrench`] on the first G groups of four lanes (which hold every rotor).
    fn wrench_on<const G: usize>(&self, f: V<T, G>, kappa: V<T, G>) -> Wrench<T> {
        let yaw = V::load(&self.directions).mul(kappa);
        let torque = Vector3::new(V::load(&self.y).dot(f), -V::load(&self.x).dot(f), yaw.dot(f));
        Wrench::new(torque, V::splat(T::one()).dot(f))
    }

    /// Motor commands u_i = u(f_i / γ_i) (eq. 3 inverted, clamped to the command range) for the
    /// working rotors, `u_min` for the others (and entries ≥ N).
    pub fn commands(&self, thrusts: &PerRotor<T>) -> PerRotor<T> {
        self.commands_on(W::load(thrusts)).store()
    }

    /// [`Multirotor::commands`] on the first G groups of four lanes (which hold every rotor).
    fn commands_on<const G: usize>(&self, thrusts: V<T, G>) -> V<T, G> {
        let u_min = self.model.command_range().0;
        let f = thrusts.div(V::load(&self.fitness));
        let u = f.map_groups(self.groups(), |x| self.model.command_lanes(x));
        V::load(&self.on).select_gt(V::zero(), u, V::splat(u_min))
    }

    /// A scale of each axis' authority, used for the tolerances: Σ |y_i| f_max,i, Σ |x_i| f_max,i,
    /// Σ f_max,i, Σ κ_i f_max,i over the healthy frame (roll, pitch, thrust, yaw order).
    /// (On the first G groups of four lanes, which hold every rotor.)
    fn authority<const G: usize>(&self, kappa: &PerRotor<T>) -> [T; 4] {
        let [a0, a1, a2] = self.authority;
        [a0, a1, a2, V::<T, G>::load(kappa).dot(V::load(&self.reach))]
    }
}

/// The N-rotor allocator: the iterative mixer and the prioritized saturation (see the module
/// documentation).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct MultirotorAllocator {
    iterations: u8,
    budget: u8,
    prioritizing: bool,
}

/// Default active-set iteration budget per allocation (all levels together). The benchmark tables
/// (`benches/multirotor.rs`) need at most 9 for six rotors and 13 for twelve.
pub const DEFAULT_BUDGET: u8 = 96;

impl Default for MultirotorAllocator {
    fn default() -> Self {
        Self { iterations: crate::mixer::DEFAULT_ITERATIONS, budget: DEFAULT_BUDGET, prioritizing: true }
    }
}

/// What one N-rotor allocation produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MultirotorAllocation<T: Real> {
    /// Rotor thrusts, N, each within its rotor's limits (0 for failed rotors and entries ≥ N).
    pub thrusts: PerRotor<T>,
    /// Motor commands u_i in the command range (`u_min` for failed rotors), finite.
    pub commands: PerRotor<T>,
    /// The κ_i used for the yaw row, m (0 for failed rotors).
    pub kappa: PerRotor<T>,
    /// The allocated wrench: eq. (1N) at `thrusts` with `kappa`, N m and N.
    pub allocated: Wrench<T>,
    /// Desired minus allocated, N m and N (for anti-windup).
    pub unallocated: Wrench<T>,
    /// Axes whose desired value was not met (beyond [`GIVE_WAY_TOLERANCE`] of the axis' authority).
    pub gave_way: Axes,
    /// Axes the working rotors cannot reach independently of the higher-priority ones (dropped by
    /// the rank-revealing solve, yaw first).
    pub unreachable: Axes,
    /// Mixer iterations run.
    pub mixer_iterations: u8,
    /// Active-set iterations run by the prioritized saturation, level 1 in closed form counting as
    /// one (0 when the mix was within limits).
    pub saturation_iterations: u8,
    /// `false` when the active-set budget ran out before every level was optimal (the thrusts are
    /// still within their limits).
    pub converged: bool,
}

/// An axis counts as given way when it misses its desired value by more than this fraction of its
/// authority (the axis' largest possible magnitude, e.g. Σ f_max,i for the collective thrust).
pub const GIVE_WAY_TOLERANCE: f64 = 1e-5;

impl MultirotorAllocator {
    /// An allocator running `iterations` (1 to [`crate::mixer::MAX_ITERATIONS`]) κ/solve steps, and
    /// the default active-set budget.
    pub fn new(iterations: u8) -> Result<Self, Error> {
        if iterations == 0 || iterations > crate::mixer::MAX_ITERATIONS {
            return Err(Error::InvalidIterations);
        }
        Ok(Self { iterations, ..Self::default() })
    }

    /// The same allocator without priorities: the mix clipped to the limits (thrust clipping, the
    /// paper's comparison in Fig. 9, section V-C).
    pub fn clipping(self) -> Self {
        Self { prioritizing: false, ..self }
    }

    /// The same allocator with an active-set budget of `budget` iterations (1 to 255) per
    /// allocation.
    pub fn with_budget(self, budget: u8) -> Result<Self, Error> {
        if budget == 0 {
            return Err(Error::InvalidIterations);
        }
        Ok(Self { budget, ..self })
    }

    /// Allocates the desired wrench (η_des N m, collective thrust F_des N). A non-finite wrench is
    /// refused with [`Error::NonFiniteInput`]; so is a result that is not finite (never expected).
    pub fn allocate<T: Real>(
        &self,
        frame: &Multirotor<T>,
        desired: &Wrench<T>,
    ) -> Result<MultirotorAllocation<T>, Error> {
        if !desired.is_finite() {
            return Err(Error::NonFiniteInput);
        }
        // The vector work runs on the ⌈N / 4⌉ groups of four lanes that hold rotors.
        match frame.groups() {
            1 => self.allocate_on::<T, 1>(frame, desired),
            2 => self.allocate_on::<T, 2>(frame, desired),
            _ => self.allocate_on::<T, 3>(frame, desired),
        }
    }

    /// [`MultirotorAllocator::allocate`] on G groups of four lanes (G = ⌈N / 4⌉).
    fn allocate_on<T: Real, const G: usize>(
        &self,
        frame: &Multirotor<T>,
        desired: &Wrench<T>,
    ) -> Result<MultirotorAllocation<T>, Error> {
        let target = [desired.torque.x, desired.torque.y, desired.collective_thrust, desired.torque.z];
        let solved = self.solve::<T, G>(frame, &target);
        let Solved { thrusts, kappa, unreachable, mixer_iterations, saturation_iterations, converged } = solved;
        let clamped = V::<T, G>::load(&thrusts).clamp(V::load(&frame.lower), V::load(&frame.upper));
        let thrusts = clamped.store();
        let allocated = frame.wrench_on(clamped, V::load(&kappa));
        let commands = frame.commands_on(clamped);
        if !clamped.all_finite() || !commands.all_finite() || !allocated.is_finite() {
            return Err(Error::NonFiniteInput);
        }
        let commands = commands.store_filled(frame.model.command_range().0);
        let unallocated =
            Wrench::new(desired.torque - allocated.torque, desired.collective_thrust - allocated.collective_thrust);
        let missed = [unallocated.torque.x, unallocated.torque.y, unallocated.collective_thrust, unallocated.torque.z];
        let authority = T::X4::load(&frame.authority::<G>(&kappa));
        // One lane per axis in row order, whose flags are the bits 1, 2, 4, 8 ([`AXIS_FLAGS`]).
        let limit = T::X4::splat(T::lit(GIVE_WAY_TOLERANCE)) * authority;
        let gave_way = T::X4::load(&missed).abs().gt_bits(limit) as u8;
        Ok(MultirotorAllocation {
            thrusts,
            commands,
            kappa,
            allocated,
            unallocated,
            gave_way: Axes(gave_way),
            unreachable,
            mixer_iterations,
            saturation_iterations,
            converged,
        })
    }

    /// Steps 1–3 on G groups of four lanes (G = ⌈N / 4⌉).
    ///
    /// Where the prioritized saturation takes level 1 in closed form and that point is the only
    /// optimum of levels 1–4 ([`active_set::nearest_edge`]), and the desired roll and pitch
    /// torques are so far outside the zonotope that the mix cannot be within the limits, that
    /// point is the allocation: the mixer's first solve would stop the mixer and start the
    /// saturation, and of it only κ at the equal thrusts of eq. (13) and the yaw row's
    /// independence (for the unreachable axes) are kept, so only those are computed.
    fn solve<T: Real, const G: usize>(&self, frame: &Multirotor<T>, target: &[T; 4]) -> Solved<T> {
        let mut rows = Rows::new(frame, &frame.kappa_equal::<G>(equal_thrust(frame, target)));
        let tested = self.prioritizing && frame.fixed.roll_pitch_independent();
        let outside = if tested { Some(active_set::outside(frame, &rows, target)) } else { None };
        let outside = outside.filter(|outside| outside.violated != 0);
        if let Some(outside) = &outside {
            if let Some(settled) = settled_on_edge(frame, &rows, target, outside) {
                return settled;
            }
        }
        let Mix { thrusts, partial, unreachable, iterations: mixer_iterations, within } =
            self.mix::<T, G>(frame, target, &mut rows);
        let kappa = rows.kappa();
        let mut solved =
            Solved { thrusts, kappa, unreachable, mixer_iterations, saturation_iterations: 0, converged: true };
        // Roll and pitch are one level (least squares together): when one of them is dependent on
        // the other, the minimum-norm mix meets roll and drops pitch, which is not that optimum.
        let roll_pitch_dependent = unreachable.0 & (Axes::ROLL | Axes::PITCH) != 0;
        if self.prioritizing && (roll_pitch_dependent || !within) {
            let independent = AXIS_FLAGS.map(|flag| !unreachable.has(flag));
            let mix = (partial, &thrusts);
            let saturated = self.saturate::<T, G>(frame, &rows, mix, independent, outside.as_ref(), target);
            (solved.thrusts, solved.saturation_iterations, solved.converged) = saturated;
        }
        solved
    }

    /// Step 3, the prioritized saturation from the mixer's thrusts `mix` and the minimum-norm
    /// thrusts `partial` of roll, pitch and collective thrust alone (the mix without its yaw part):
    /// the thrusts, the iterations and whether they converged.
    ///
    /// When roll, pitch and collective thrust are independent and `partial` is within the limits,
    /// it is an optimum of levels 1 and 2 (both objectives met): the saturation starts at level 3
    /// there. Else, where the desired roll and pitch are clearly outside what the limits allow,
    /// level 1 is the nearest edge of the roll/pitch zonotope, which on most airframes is also the
    /// optimum of levels 2–4 (no active-set method runs then). Else level 1 starts from `partial`
    /// clipped, which is nearer to its optimum than the clipped mix on the saturating hexa tables
    /// (not on every frame: see docs/performance.md).
    ///
    /// `outside`: the test of the demand against the zonotope's edges ([`active_set::outside`],
    /// with the same roll and pitch rows) when it found the demand outside an edge, so that the
    /// nearest edge is taken here only then, from that test.
    ///
    /// (Out of line: the allocation without saturation stays small enough to be inlined.)
    #[inline(never)]
    fn saturate<T: Real, const G: usize>(
        &self,
        frame: &Multirotor<T>,
        rows: &Rows<T, G>,
        (partial, mix): (V<T, G>, &PerRotor<T>),
        independent: [bool; 4],
        outside: Option<&active_set::Outside<T, G>>,
        target: &[T; 4],
    ) -> (PerRotor<T>, u8, bool) {
        let kept = independent[..3] == [true; 3];
        let at_yaw = kept && partial.all_within(V::load(&frame.lower), V::load(&frame.upper));
        let edge = match outside {
            Some(outside) if !at_yaw => active_set::edge_outside(frame, rows, target, outside),
            _ => None,
        };
        if let Some(edge) = edge.as_ref().filter(|edge| edge.free == 0) {
            // The closed form counts as one iteration.
            return (edge.thrusts(), 1, true);
        }
        let start = if kept { partial.store() } else { *mix };
        let mut levels = Levels::new(frame, rows, &start, independent, self.budget);
        if at_yaw {
            levels.start_at_yaw(partial, V::load(mix), target);
        } else if let Some(edge) = &edge {
            levels.start_on_edge(edge);
        }
        let converged = levels.run(target);
        (levels.thrusts(), levels.iterations(), converged)
    }

    /// Step 1: the iterative mixer for N rotors (eq. 13, then κ/solve).
    /// `rows`: those of (1N) at κ of the equal thrusts of eq. (13), left at the κ of the last solve.
    fn mix<T: Real, const G: usize>(&self, frame: &Multirotor<T>, target: &[T; 4], rows: &mut Rows<T, G>) -> Mix<T, G> {
        let mut thrusts = V::zero();
        // Roll, pitch and thrust rows do not depend on κ: their basis is the airframe's, and the
        // part of the minimum-norm solution along it is computed once per call.
        let basis = &frame.fixed;
        let mask = V::<T, G>::load(&frame.on);
        let y = basis.coordinates(target);
        let partial = basis.combine(&y);
        let mut done = 0;
        let mut unreachable = 0;
        let mut within = false;
        while done < self.iterations {
            let (solution, yaw) = basis.complete(rows, mask, partial, &y, target);
            thrusts = solution;
            unreachable = basis.dropped_axes(yaw);
            done += 1;
            within = within_limits::<T, G>(frame, thrusts);
            if done == self.iterations || !within {
                break;
            }
            rows.set_yaw(frame, &frame.kappa_on(thrusts).store());
        }
        let thrusts = thrusts.store();
        Mix { thrusts, partial, unreachable: Axes(unreachable), iterations: done, within }
    }
}

/// The allocation when level 1's closed form is the only optimum of levels 1–4 and the mix cannot
/// be within the limits ([`MultirotorAllocator::solve`]), else `None`. `rows`: those at κ of
/// eq. (13), the mixer's first; `outside`: the test of the desired torques against the zonotope's
/// edges on them.
///
/// (Out of line, as the saturation.)
#[inline(never)]
fn settled_on_edge<T: Real, const G: usize>(
    frame: &Multirotor<T>,
    rows: &Rows<T, G>,
    target: &[T; 4],
    outside: &active_set::Outside<T, G>,
) -> Option<Solved<T>> {
    let edge = active_set::edge_outside(frame, rows, target, outside)?;
    if edge.free != 0 || !edge.mix_outside {
        return None;
    }
    let kappa = rows.kappa();
    // The working rotors' κ, equal when they share their fitness (eq. 13's equal thrusts).
    let k = kappa[frame.on_bits.trailing_zeros() as usize % MAX_ROTORS];
    let yaw = match frame.yaw_at_equal_kappa {
        decided @ (0 | 1) if frame.shared_fitness && k >= T::lit(1e-6) && k <= T::lit(1e6) => decided == 1,
        _ => frame.fixed.yaw(rows, V::<T, G>::load(&frame.on)).independent,
    };
    let unreachable = Axes(frame.fixed.dropped_axes(yaw));
    // One mixer solve; the closed form counts as one saturation iteration.
    let thrusts = edge.thrusts();
    Some(Solved { thrusts, kappa, unreachable, mixer_iterations: 1, saturation_iterations: 1, converged: true })
}

/// Eq. (13): the equal thrusts of the working rotors that achieve the desired collective thrust
/// (`target[2]`, N), only used for κ.
fn equal_thrust<T: Real>(frame: &Multirotor<T>, target: &[T; 4]) -> T {
    let working = frame.on_bits.count_ones();
    if working > 0 {
        target[2] / T::lit(working as f64)
    } else {
        T::zero()
    }
}

/// What the iterative mixer produced.
struct Mix<T: Real, const G: usize> {
    /// The thrusts of the last solve, N.
    thrusts: PerRotor<T>,
    /// The minimum-norm thrusts of the roll, pitch and collective thrust rows alone, N.
    partial: V<T, G>,
    unreachable: Axes,
    iterations: u8,
    /// The thrusts are within the limits ([`within_limits`]).
    within: bool,
}

/// What steps 1–3 produced.
struct Solved<T> {
    thrusts: PerRotor<T>,
    kappa: PerRotor<T>,
    unreachable: Axes,
    mixer_iterations: u8,
    saturation_iterations: u8,
    converged: bool,
}

/// The [`Axes`] flag of each row of (1N), in row order.
const AXIS_FLAGS: [u8; 4] = [Axes::ROLL, Axes::PITCH, Axes::COLLECTIVE_THRUST, Axes::YAW];

/// `true` when every working rotor's thrust is within its limits up to rounding
/// ([`crate::rotor::LIMIT_TOLERANCE`] of its upper limit); a NaN thrust is not.
fn within_limits<T: Real, const G: usize>(frame: &Multirotor<T>, thrusts: V<T, G>) -> bool {
    let upper = V::<T, G>::load(&frame.upper);
    let tol = upper.scale(T::lit(crate::rotor::LIMIT_TOLERANCE));
    thrusts.all_within(V::load(&frame.lower).sub(tol), upper.add(tol))
}

#[cfg(test)]
mod tests;
