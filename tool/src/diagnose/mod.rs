//! The diagnosis engine: where a recording departs from its vehicle model, which physical effect
//! the model left out, the fitted effect and how much better the corrected model explains the data.
//!
//! A pipeline of plain data, one module per stage:
//!
//! | stage | module | produces |
//! |---|---|---|
//! | prepare | [`samples`] | typed rows, segments between logging gaps, the zero-phase derivative |
//! | residuals | [`predict`], [`residuals`] | measured − predicted in `acc_x..z`, `dw_x..z`, noise floors |
//! | locate | [`locate`] | windows where a channel departs, the regressor it follows |
//! | explain | [`hypotheses`], [`engine`], [`lsq`], [`select`] | one fit per hypothesis, forward selection |
//! | conclude | [`conclude`] | findings, unexplained, confounded, held-out improvement |
//! | discover | [`discover`] | structure the catalogue does not name, as sparse feature terms |
//! | re-simulate | [`resim`] | short open-loop windows with nominal and corrected model |
//!
//! Frames and units as in the crate docs and the spec: body x forward, y left, z up; world z up;
//! SI units. The entry point is [`diagnose`]; `docs/diagnosis.md` describes the method.

pub mod conclude;
pub mod conclude_text;
pub mod discover;
pub mod engine;
pub mod html;
pub mod hypotheses;
pub mod locate;
pub mod lsq;
pub mod plots;
pub mod predict;
pub mod report;
pub mod residuals;
pub mod resim;
pub mod samples;
pub mod select;
pub mod signal;

use crate::model::VehicleModel;
use crate::physics::effects::{Effect, EffectKind, ParamValue, Window};
use crate::recording::Recording;
use std::collections::BTreeMap;
use std::fmt;

pub use conclude::diagnose_samples;
pub use locate::Located;
pub use resim::Resimulation;
pub use select::Score;

pub use crate::physics::features::Channel;

/// Tuning of the diagnosis. The defaults are the documented method (`docs/diagnosis.md`).
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    /// An interval longer than this multiple of the median interval is a logging gap.
    pub gap_factor: f64,
    /// Half-width of the local-quadratic derivative, s.
    pub derivative_half_window_s: f64,
    /// At least this many samples on each side of the derivative window.
    pub derivative_min_side: usize,
    /// Extra time after a segment start before rows are trusted (beyond 3 α + delay), s.
    pub settle_extra_s: f64,
    /// Width of the moving average removed before the noise floor is measured, s.
    pub noise_window_s: f64,
    /// At most this many rows enter the fits (valid rows are thinned evenly).
    pub max_fit_rows: usize,
    /// A prediction at the fit rows evaluates the plant on about this many rows at most: on a
    /// longer recording the fit rows lie in blocks of [`Options::fit_block_s`] spread evenly over
    /// its covered time, so that a fit costs what it costs on a recording of this length.
    pub max_predicted_rows: usize,
    /// Length of those blocks, s.
    pub fit_block_s: f64,
    /// Number of contiguous time folds of the cross-validation (fewer on a short flight, see
    /// `min_fold_s`).
    pub folds: usize,
    /// Each fold spans at least this much recording time, s: a shorter flight gets fewer folds
    /// (at least 2), and then every fold must improve.
    pub min_fold_s: f64,
    /// The shortest recording diagnosed, s (with at least [`MIN_ROWS`] rows).
    pub min_duration_s: f64,
    /// Most effects in a combination.
    pub max_effects: usize,
    /// Candidates tried per forward-selection round before giving up.
    pub tries_per_round: usize,
    /// Levenberg–Marquardt iterations of a joint refit.
    pub refine_iterations: usize,
    /// Held-out gain must exceed this × p × ln(n_eff) (p added parameters).
    pub significance: f64,
    /// Folds allowed not to improve (time-limited effects are exempt).
    pub folds_allowed_worse: usize,
    /// An alternative with at least this fraction of the winner's gain that adds nothing after it
    /// is reported as confounded.
    pub confound_ratio: f64,
    /// Width of the smoothing used to locate departures, s.
    pub locate_window_s: f64,
    /// A smoothed residual departs above this many of its own standard deviations …
    pub locate_sigmas: f64,
    /// … and above this fraction of the noise floor.
    pub locate_floor: f64,
    /// After the fit, remaining departures above this fraction of the noise floor are unexplained …
    pub unexplained_floor: f64,
    /// … if their mean square exceeds the noise variance by at least (this × σ)².
    pub unexplained_excess: f64,
    /// Windows closer than this are merged, s.
    pub merge_gap_s: f64,
    /// Shorter windows are dropped, s.
    pub min_window_s: f64,
    /// Window of the gyro-bias drift fit, s.
    pub drift_window_s: f64,
    /// Re-simulation window, s.
    pub resim_window_s: f64,
    /// At most this many re-simulation windows.
    pub resim_windows: usize,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            gap_factor: 3.0,
            derivative_half_window_s: 0.03,
            derivative_min_side: 2,
            settle_extra_s: 0.05,
            noise_window_s: 0.2,
            max_fit_rows: 24_000,
            max_predicted_rows: 32_000,
            fit_block_s: 0.25,
            folds: 5,
            min_fold_s: 1.0,
            min_duration_s: 2.0,
            max_effects: 4,
            tries_per_round: 2,
            refine_iterations: 4,
            significance: 2.0,
            folds_allowed_worse: 1,
            confound_ratio: 0.8,
            locate_window_s: 0.3,
            locate_sigmas: 5.0,
            locate_floor: 0.5,
            unexplained_floor: 1.0,
            unexplained_excess: 1.0,
            merge_gap_s: 0.5,
            min_window_s: 0.1,
            drift_window_s: 1.0,
            resim_window_s: 0.5,
            resim_windows: 200,
        }
    }
}

/// Why a diagnosis could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum DiagnoseError {
    /// The model is physically impossible.
    InvalidModel(rotormix::Error),
    /// The recording does not fit the model or the spec (message says how).
    InvalidRecording(String),
    /// Too few rows or too short to say anything.
    TooShort(String),
}

impl fmt::Display for DiagnoseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DiagnoseError::InvalidModel(e) => write!(f, "invalid model: {}", e.describe()),
            DiagnoseError::InvalidRecording(m) => write!(f, "invalid recording: {m}"),
            DiagnoseError::TooShort(m) => write!(f, "recording too short: {m}"),
        }
    }
}

impl std::error::Error for DiagnoseError {}

/// The stages reported to a [`Progress`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading the recording into samples.
    Prepare,
    /// Nominal residuals and noise floors.
    Residuals,
    /// Locating departures.
    Locate,
    /// Fitting and selecting hypotheses.
    Explain,
    /// Held-out scores, findings, unexplained departures.
    Conclude,
    /// Re-simulation.
    Resimulate,
}

/// Receives stage progress (fraction 0..1 within the stage); the library never prints.
pub trait Progress {
    /// Called as a stage advances.
    fn update(&mut self, stage: Stage, fraction: f64);
}

impl<F: FnMut(Stage, f64)> Progress for F {
    fn update(&mut self, stage: Stage, fraction: f64) {
        self(stage, fraction)
    }
}

/// A [`Progress`] that ignores everything.
pub struct NoProgress;

impl Progress for NoProgress {
    fn update(&mut self, _: Stage, _: f64) {}
}

/// The verdict of the spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// No significant finding and no unexplained departure.
    Consistent,
    /// At least one finding or unexplained departure.
    Mismatch,
}

impl Verdict {
    /// `consistent` or `mismatch`.
    pub fn as_str(self) -> &'static str {
        match self {
            Verdict::Consistent => "consistent",
            Verdict::Mismatch => "mismatch",
        }
    }
}

/// Per-channel statistics of the report.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChannelReport {
    /// The channel.
    pub channel: Channel,
    /// Noise floor of the nominal residual, channel unit.
    pub noise: f64,
    /// RMS of the nominal residual (no fitted parameters, so every row is held out).
    pub rms_before: f64,
    /// RMS of the corrected model's residual on held-out folds.
    pub rms_after: f64,
}

/// One effect the diagnosis names and fits.
#[derive(Clone, Debug, PartialEq)]
pub struct Finding {
    /// The fitted effect (what the corrected model carries).
    pub effect: Effect,
    /// Parameters by spec name.
    pub parameters: BTreeMap<&'static str, ParamValue>,
    /// One-sigma uncertainty of each parameter, same shape.
    pub uncertainty: BTreeMap<&'static str, ParamValue>,
    /// Channels whose held-out error the finding reduces significantly (for `gyro_bias`: the gyro
    /// axes whose bias is significant, named by their `dw_*` channel).
    pub channels: Vec<Channel>,
    /// Where its signature is significant; `None` when it acts throughout.
    pub windows: Option<Vec<Window>>,
    /// Fraction of the residual variance in its channels it removes, on held-out data (for
    /// `gyro_bias`: of the attitude drift; in sample when `in_sample`).
    pub explains: f64,
    /// `true` when its signature lies in one cross-validation fold: tested, and `explains` and
    /// `channels` measured, in sample ([`select::CONFINED_SHARE`]).
    pub in_sample: bool,
    /// One sentence.
    pub summary: String,
}

/// A departure no hypothesis explains.
#[derive(Clone, Debug, PartialEq)]
pub struct Unexplained {
    /// Channels.
    pub channels: Vec<Channel>,
    /// Windows, s.
    pub windows: Vec<Window>,
    /// What it looks like.
    pub summary: String,
}

/// Hypotheses this recording cannot tell apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Confounded {
    /// The effects (the one kept first).
    pub effects: Vec<EffectKind>,
    /// Which manoeuvre would separate them.
    pub summary: String,
}

/// Residual time series before and after the correction, for plots.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Series {
    /// Times, s.
    pub t: Vec<f64>,
    /// Nominal residual per channel (NaN on untrusted rows).
    pub before: [Vec<f64>; 6],
    /// Corrected residual per channel.
    pub after: [Vec<f64>; 6],
    /// The regressors the locate stage correlates against, per row.
    pub regressors: Vec<(&'static str, Vec<f64>)>,
}

/// The result of a diagnosis: everything the report of the spec needs, and more.
#[derive(Clone, Debug, PartialEq)]
pub struct Diagnosis {
    /// `consistent` or `mismatch`.
    pub verdict: Verdict,
    /// Per channel, in spec order.
    pub channels: Vec<ChannelReport>,
    /// Findings ordered by `explains`, largest first.
    pub findings: Vec<Finding>,
    /// Departures no hypothesis explains.
    pub unexplained: Vec<Unexplained>,
    /// Hypotheses the data cannot separate.
    pub confounded: Vec<Confounded>,
    /// Structure outside the catalogue, fitted as feature terms (spec section 3 `discovered`).
    pub discovered: Vec<discover::Discovery>,
    /// The nominal model plus the findings' effects and the discovered terms.
    pub corrected: VehicleModel,
    /// Where the nominal residual departs and what it follows.
    pub located: Located,
    /// Every hypothesis's score against the nominal model (first selection round).
    pub hypotheses: Vec<Score>,
    /// Re-simulation with the nominal and the corrected model.
    pub resim: Option<Resimulation>,
    /// Residual series for plots.
    pub series: Series,
    /// What the diagnosis could not test or had to assume.
    pub notes: Vec<String>,
}

/// The fewest rows a recording needs.
pub const MIN_ROWS: usize = 100;

/// Diagnoses a recording against a vehicle model.
pub fn diagnose(
    rec: &Recording,
    model: &VehicleModel,
    opts: &Options,
    progress: &mut dyn Progress,
) -> Result<Diagnosis, DiagnoseError> {
    progress.update(Stage::Prepare, 0.0);
    if rec.len() < MIN_ROWS || rec.duration() < opts.min_duration_s {
        return Err(DiagnoseError::TooShort(format!(
            "{} rows over {:.1} s; the diagnosis needs at least {MIN_ROWS} rows and {:.0} s",
            rec.len(),
            rec.duration(),
            opts.min_duration_s
        )));
    }
    let samples = samples::Samples::new(rec, model.rotor_count(), opts)?;
    progress.update(Stage::Prepare, 1.0);
    let mut out = diagnose_samples(&samples, model, opts, progress)?;
    out.resim = Resimulation::run(rec, &samples, model, &out.corrected, opts.resim_window_s, opts.resim_windows).ok();
    progress.update(Stage::Resimulate, 1.0);
    Ok(out)
}
