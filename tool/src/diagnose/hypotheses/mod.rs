//! Every catalogue effect as a hypothesis: a parametrisation θ → [`Effect`], its no-effect point,
//! hard bounds for the fit, and a plausibility check (the typical ranges of
//! `../shared/physics/effects.md` widened about three-fold, and a lower limit below which the
//! effect is negligible). The fits themselves are shared ([`super::engine`], [`super::lsq`]): a
//! hypothesis only says what its parameters mean.
//!
//! Families: [`aero`] (rotor and body drag, external force, ground effect), [`rotors`] (thrust and
//! drag-torque maps, fitness, fault, battery sag, CoM offset, rotor inertia), [`motors`] (time
//! constants, delay), [`body`] (mass, inertia), [`sensors`] (accelerometer bias); the gyro bias
//! is fitted on attitude drift in [`gyro_bias`].

pub mod aero;
pub mod body;
pub mod gyro_bias;
pub mod motors;
pub mod rotors;
pub mod sensors;

use super::lsq::Bounds;
use super::samples::Samples;
use crate::model::VehicleModel;
use crate::physics::effects::{Effect, EffectKind, ParamValue, Window};
use std::sync::Arc;

/// θ → effect.
pub type Build = Arc<dyn Fn(&[f64]) -> Effect + Send + Sync>;
/// θ → `Ok` when physically plausible and not negligible, else why not.
pub type Check = Arc<dyn Fn(&[f64]) -> Result<(), String> + Send + Sync>;
/// (θ, σ_θ) → why θ cannot be told from an artefact of the recording, if it cannot.
pub type Indistinct = Arc<dyn Fn(&[f64], &[f64]) -> Option<String> + Send + Sync>;

/// A fitted parameter within this many one-sigma uncertainties of a region is consistent with it.
pub const INDISTINCT_SIGMAS: f64 = 2.0;

/// One hypothesis: an effect of the catalogue with its parametrisation.
#[derive(Clone)]
pub struct Hypothesis {
    /// The effect.
    pub kind: EffectKind,
    /// Name in reports (the id, or the id with its variant).
    pub label: String,
    /// Parameters at which the effect is absent (or equals the nominal model).
    pub theta0: Vec<f64>,
    /// Finite-difference steps.
    pub step: Vec<f64>,
    /// Hard bounds of the fit (physical limits and search limits).
    pub bounds: Bounds,
    /// Which parameters' hard bounds are physical limits (a fit may land there); the others are
    /// search limits. Missing entries: search limits.
    pub physical: Vec<bool>,
    /// θ → effect.
    pub build: Build,
    /// Plausibility.
    pub check: Check,
    /// Parameters the recording cannot tell from its own artefacts: (θ, one-sigma uncertainty of
    /// θ) → the reason, when θ is consistent within [`INDISTINCT_SIGMAS`] with such a region.
    pub indistinct: Option<Indistinct>,
    /// `true` when the effect is nonlinear in θ (searched from several starts).
    pub nonlinear: bool,
    /// `true` when its Jacobian changes with θ (or with the other effects) enough to recompute.
    pub relinearise: bool,
    /// Starting points of the nonlinear search besides `theta0`.
    pub starts: Vec<Vec<f64>>,
    /// The time windows a time-limited variant acts in.
    pub windows: Option<Vec<Window>>,
}

impl Hypothesis {
    /// A hypothesis of effect `kind` with the given no-effect point, steps and bounds (all
    /// search limits until [`Hypothesis::physical_bounds`] says otherwise).
    pub fn new(kind: EffectKind, theta0: Vec<f64>, step: Vec<f64>, lo: Vec<f64>, hi: Vec<f64>) -> Hypothesis {
        Hypothesis {
            kind,
            label: kind.id().to_string(),
            theta0,
            step,
            bounds: Bounds { lo, hi },
            physical: Vec::new(),
            build: Arc::new(|_| Effect::MotorDelay { delay: 0.0 }),
            check: Arc::new(|_| Ok(())),
            indistinct: None,
            nonlinear: false,
            relinearise: false,
            starts: Vec::new(),
            windows: None,
        }
    }

    /// Sets the parametrisation.
    pub fn build(mut self, f: impl Fn(&[f64]) -> Effect + Send + Sync + 'static) -> Hypothesis {
        self.build = Arc::new(f);
        self
    }

    /// Sets the plausibility check.
    pub fn check(mut self, f: impl Fn(&[f64]) -> Result<(), String> + Send + Sync + 'static) -> Hypothesis {
        self.check = Arc::new(f);
        self
    }

    /// Sets the test against the recording's own artefacts ([`Hypothesis::indistinct`]).
    pub fn indistinct(mut self, f: impl Fn(&[f64], &[f64]) -> Option<String> + Send + Sync + 'static) -> Hypothesis {
        self.indistinct = Some(Arc::new(f));
        self
    }

    /// Sets the label of reports.
    pub fn labelled(mut self, label: String) -> Hypothesis {
        self.label = label;
        self
    }

    /// Marks the hypothesis nonlinear with extra starting points.
    pub fn nonlinear(mut self, starts: Vec<Vec<f64>>) -> Hypothesis {
        self.nonlinear = true;
        self.relinearise = true;
        self.starts = starts;
        self
    }

    /// Marks the hard bounds of every parameter as physical limits (e.g. a drag coefficient of 0).
    pub fn physical_bounds(mut self) -> Hypothesis {
        self.physical = vec![true; self.theta0.len()];
        self
    }

    /// Marks the Jacobian as state-dependent (recomputed at every refinement step).
    pub fn relinearised(mut self) -> Hypothesis {
        self.relinearise = true;
        self
    }

    /// `true` when θ sits on one of the hard bounds that are search limits (within 0.5 % of the
    /// range); landing on a [`Hypothesis::physical`] bound is allowed.
    pub fn pinned(&self, theta: &[f64]) -> bool {
        theta.iter().enumerate().any(|(j, &v)| {
            let (lo, hi) = (self.bounds.lo[j], self.bounds.hi[j]);
            let tol = 0.005 * (hi - lo).abs().min(1e12);
            !self.physical.get(j).copied().unwrap_or(false) && ((v - lo).abs() <= tol || (hi - v).abs() <= tol)
        })
    }
}

/// The numbers of an effect's spec parameters, flattened in `parameters()` order (windows left
/// out), with the name and array index of each.
pub fn flatten(e: &Effect) -> Vec<(&'static str, Option<usize>, f64)> {
    let mut out = Vec::new();
    for (name, v) in e.parameters() {
        match v {
            ParamValue::Number(x) => out.push((name, None, x)),
            ParamValue::Array(a) => out.extend(a.iter().enumerate().map(|(i, &x)| (name, Some(i), x))),
            ParamValue::Windows(_) | ParamValue::Terms(_) => {}
        }
    }
    out
}

/// What the recording offers to the hypotheses, and the scales of the vehicle.
pub struct Context<'a> {
    /// The nominal model (parameter effects applied).
    pub model: &'a VehicleModel,
    /// The recording.
    pub samples: &'a Samples<'a>,
    /// Flown command range (1st and 99th percentile over all rotors).
    pub u_range: (f64, f64),
    /// Largest rotor distance from the centre of mass, m.
    pub arm: f64,
    /// Largest speed, m/s (0 without velocity).
    pub max_speed: f64,
    /// Lowest height, m (∞ without position).
    pub min_height: f64,
    /// Range of the battery voltage (min, median, max), V, if recorded.
    pub vbat: Option<(f64, f64, f64)>,
}

impl<'a> Context<'a> {
    /// Gathers the context of a recording and its nominal model.
    pub fn new(model: &'a VehicleModel, samples: &'a Samples<'a>, arm: f64) -> Context<'a> {
        let mut all_u: Vec<f64> = samples.u.iter().flatten().copied().collect();
        let pct = |v: &mut Vec<f64>, q: f64| {
            if v.is_empty() {
                return 0.0;
            }
            let k = ((v.len() - 1) as f64 * q) as usize;
            *v.select_nth_unstable_by(k, f64::total_cmp).1
        };
        let u_range = (pct(&mut all_u, 0.01), pct(&mut all_u, 0.99));
        let max_speed = if samples.vel.is_some() {
            (0..samples.len()).map(|k| samples.velocity(k).norm()).fold(0.0, f64::max)
        } else {
            0.0
        };
        let min_height = samples.height.as_ref().map_or(f64::INFINITY, |h| {
            let mut h = h.to_vec();
            pct(&mut h, 0.005)
        });
        let vbat = samples.vbat.as_ref().map(|v| {
            let mut v = v.to_vec();
            (pct(&mut v, 0.01), pct(&mut v, 0.5), pct(&mut v, 0.99))
        });
        Context { model, samples, u_range, arm, max_speed, min_height, vbat }
    }

    /// `n` commands evenly spread over the flown range.
    pub fn flown_commands(&self, n: usize) -> Vec<f64> {
        let (a, b) = self.u_range;
        (0..n).map(|k| a + (b - a) * k as f64 / (n - 1).max(1) as f64).collect()
    }
}

/// The hypotheses the recording can test, and notes on those it cannot.
pub fn catalogue(ctx: &Context<'_>) -> (Vec<Hypothesis>, Vec<String>) {
    let mut hyps = Vec::new();
    let mut notes = Vec::new();
    aero::add(ctx, &mut hyps, &mut notes);
    rotors::add(ctx, &mut hyps, &mut notes);
    motors::add(ctx, &mut hyps);
    body::add(ctx, &mut hyps);
    sensors::add(ctx, &mut hyps);
    (hyps, notes)
}

/// `Err` with a message when `v` lies outside [lo, hi].
pub fn within(what: &str, v: f64, lo: f64, hi: f64) -> Result<(), String> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(())
    } else if v.is_finite() && v.abs() < lo.abs() && lo >= 0.0 {
        Err(format!("{what} = {v:.4} is negligible (below {lo:.4})"))
    } else {
        Err(format!("{what} = {v:.4} is outside the plausible range [{lo:.4}, {hi:.4}]"))
    }
}
