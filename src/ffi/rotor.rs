//! Rotor model (eqs. 3-5), thrust-stand fit (Figs. 3-4) and rotor set (fitness factors, section II).

use super::*;
use crate::rotor as ro;
use core::mem::{align_of, size_of};

/// A quadratic polynomial p(u) = k2 u^2 + k1 u + k0: the thrust map f(u) of eq. (3) in N, or the
/// drag-torque map tau(u) of eq. (4) in N m.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Quadratic {
    /// Coefficient of u^2.
    pub k2: f32,
    /// Coefficient of u.
    pub k1: f32,
    /// Constant term.
    pub k0: f32,
}

/// How a rotor's drag torque depends on its command (the `torque_model` field of
/// `rotormix_rotor_params`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TorqueModel {
    /// tau(u) = k2 u^2 + k1 u + k0 in N m (eq. 4); kappa varies with thrust (eq. 5, Fig. 4).
    Polynomial = 0,
    /// tau = kappa f(u) with a constant kappa in m (the earlier literature).
    ConstantKappa = 1,
}

/// The parameters of one motor with propeller as identified on a load cell (eqs. 3-5).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorParams {
    /// Thrust map f(u) of eq. (3), N; must be strictly increasing on [u_min, u_max].
    pub thrust: Quadratic,
    /// A `rotormix_torque_model` value.
    pub torque_model: u32,
    /// Drag-torque map tau(u) of eq. (4), N m (used when torque_model is POLYNOMIAL).
    pub torque: Quadratic,
    /// Constant kappa, m (used when torque_model is CONSTANT_KAPPA).
    pub kappa: f32,
    /// Lowest motor command (dimensionless; the paper's normalized ESC input is [-1, 1]).
    pub u_min: f32,
    /// Highest motor command.
    pub u_max: f32,
}

/// The hot-path form of kappa(f) (the `form` field of `rotormix_kappa_fit`; see
/// `rotormix::rotor::kappa`).
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KappaFitForm {
    /// The constant-kappa model.
    Constant = 0,
    /// One polynomial in f over the thrust range (eq. 5f).
    Polynomial = 1,
    /// Degree-4 polynomials on intervals graded towards the thrust map's vertex (eq. 5s).
    Segmented = 2,
    /// Eq. (5) itself: no fit met the tolerance of 1e-6.
    Exact = 3,
}

/// The hot-path form of kappa(f) of a rotor model and its stated error.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct KappaFit {
    /// A `rotormix_kappa_fit_form` value.
    pub form: u32,
    /// The polynomial's degree (POLYNOMIAL) or the number of intervals (SEGMENTED); else 0.
    pub pieces: u32,
    /// The stated maximum relative error |kappa_fit(f) - kappa(f)| / kappa(f) against eq. (5) over
    /// the thrust range (0 for CONSTANT and EXACT).
    pub max_error: f32,
}

/// The command range and thrust limits of a rotor model.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorLimits {
    /// Lowest motor command.
    pub u_min: f32,
    /// Highest motor command.
    pub u_max: f32,
    /// Lower thrust limit f_min, N (max(f(u_min), 0) unless narrowed).
    pub f_min: f32,
    /// Upper thrust limit f_max, N (f(u_max) unless narrowed).
    pub f_max: f32,
}

/// One thrust-stand measurement (the paper's Figs. 3-4).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct StandSample {
    /// Motor command u.
    pub command: f32,
    /// Measured thrust, N.
    pub thrust: f32,
    /// Measured drag-torque magnitude, N m.
    pub torque: f32,
}

/// A least-squares polynomial fit and its residuals (measured minus fitted).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PolynomialFit {
    /// The fitted polynomial.
    pub poly: Quadratic,
    /// Root-mean-square residual, in the measured quantity's unit.
    pub rms: f32,
    /// Largest absolute residual.
    pub max_abs: f32,
    /// Number of samples used.
    pub samples: u32,
}

/// The fit of both rotor polynomials, eqs. (3) and (4).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct RotorFit {
    /// f(u) of eq. (3), N.
    pub thrust: PolynomialFit,
    /// tau(u) of eq. (4), N m.
    pub torque: PolynomialFit,
}

/// A validated rotor model (eqs. 3-5). Opaque storage: initialize with
/// `rotormix_rotor_model_init`.
#[repr(C)]
pub struct RotorModel {
    _tag: u64,
    _data: [u64; 127],
}

/// Four rotors of one model with fitness factors gamma_i (section II). Opaque storage: initialize
/// with `rotormix_rotor_set_init` or `rotormix_rotor_set_init_uniform`.
#[repr(C)]
pub struct RotorSet {
    _tag: u64,
    _data: [u64; 159],
}

opaque!(RotorModel, ro::RotorModel<f32>, 0x524d_524f_544f_5201);
opaque!(RotorSet, ro::RotorSet<f32>, 0x524d_5345_5452_5302);

pub(super) fn to_core_quadratic(q: &Quadratic) -> ro::Quadratic<f32> {
    ro::Quadratic::new(q.k2, q.k1, q.k0)
}

pub(super) fn from_core_quadratic(q: ro::Quadratic<f32>) -> Quadratic {
    Quadratic { k2: q.k2, k1: q.k1, k0: q.k0 }
}

// ---------------------------------------------------------------------------------------------
// Rotor model (eqs. 3-5).
// ---------------------------------------------------------------------------------------------

/// Builds and validates a rotor model from `params` into `model`. As for a model file, a thrust map
/// that falls only below its vertex u* = -k1 / (2 k2) inside [u_min, u_max] (as real thrust-stand
/// fits do near idle) is accepted on its increasing part: the command range starts just above u*
/// (`rotormix_rotor_model_limits` reports it).
///
/// Errors: NULL_POINTER; INVALID_ARGUMENT (unknown torque_model); NON_FINITE_PARAMETER;
/// INVALID_COMMAND_RANGE (u_min >= u_max); THRUST_NOT_MONOTONIC (f(u) not strictly increasing at
/// u_max, or falling at u_min with no vertex inside the range, eq. 3); INVALID_THRUST_RANGE
/// (f(u_max) <= 0, or f_min >= f_max after rounding); INVALID_DRAG_TORQUE (tau or kappa not
/// positive where the thrust is, eqs. 4-5).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_init(model: *mut RotorModel, params: *const RotorParams) -> Status {
    let Ok(p) = read(params) else {
        return Status::NullPointer;
    };
    init(model, || {
        let torque = match p.torque_model {
            0 => ro::DragTorqueMap::Polynomial(to_core_quadratic(&p.torque)),
            1 => ro::DragTorqueMap::ConstantKappa(p.kappa),
            _ => return Err(Status::InvalidArgument),
        };
        ro::RotorModel::on_increasing_part(to_core_quadratic(&p.thrust), torque, p.u_min, p.u_max).map_err(core_err)
    })
}

/// Narrows the usable thrust of an initialized model to [f_min, f_max] N (e.g. the paper's Fig. 9:
/// 0.8 N and 1.6 N). On error the model is left unchanged.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_PARAMETER; INVALID_THRUST_RANGE (limits
/// outside what the rotor produces, or f_min >= f_max).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_set_thrust_limits(
    model: *mut RotorModel,
    f_min: f32,
    f_max: f32,
) -> Status {
    run(|| {
        let m = get_mut(model)?;
        *m = m.with_thrust_limits(f_min, f_max).map_err(core_err)?;
        Ok(())
    })
}

/// The command range and thrust limits of the model.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_limits(model: *const RotorModel, limits: *mut RotorLimits) -> Status {
    run(|| {
        let m = get(model)?;
        let (u_min, u_max) = m.command_range();
        out(limits)?.write(RotorLimits { u_min, u_max, f_min: m.thrust_min(), f_max: m.thrust_max() });
        Ok(())
    })
}

/// The thrust and drag-torque polynomials of the model (eqs. 3-4; for the constant-kappa model,
/// `torque` is kappa times the thrust polynomial).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_params(model: *const RotorModel, params: *mut RotorParams) -> Status {
    run(|| {
        let m = get(model)?;
        let thrust = from_core_quadratic(m.thrust_map());
        let (u_min, u_max) = m.command_range();
        let (torque_model, torque, kappa) = match m.drag_torque_map() {
            ro::DragTorqueMap::Polynomial(p) => (TorqueModel::Polynomial as u32, from_core_quadratic(p), 0.0),
            ro::DragTorqueMap::ConstantKappa(k) => (
                TorqueModel::ConstantKappa as u32,
                Quadratic { k2: k * thrust.k2, k1: k * thrust.k1, k0: k * thrust.k0 },
                k,
            ),
        };
        out(params)?.write(RotorParams { thrust, torque_model, torque, kappa, u_min, u_max });
        Ok(())
    })
}

/// Evaluates one scalar function of the rotor model (f(u), τ(u), u(f), κ(f)) behind the checks all
/// four share: pointers, initialization, a finite input.
unsafe fn rotor_scalar(
    model: *const RotorModel,
    x: f32,
    result: *mut f32,
    f: fn(&ro::RotorModel<f32>, f32) -> f32,
) -> Status {
    run(|| {
        let m = get(model)?;
        let o = out(result)?;
        input_finite(&[x])?;
        o.write(f(m, x));
        Ok(())
    })
}

/// Thrust f(u) of eq. (3), N, for the command `u` (not clamped).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT (u is NaN or infinite).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_thrust(model: *const RotorModel, u: f32, thrust: *mut f32) -> Status {
    rotor_scalar(model, u, thrust, ro::RotorModel::thrust)
}

/// Drag torque tau(u) of eq. (4), N m, for the command `u` (not clamped).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_drag_torque(model: *const RotorModel, u: f32, torque: *mut f32) -> Status {
    rotor_scalar(model, u, torque, ro::RotorModel::drag_torque)
}

/// The command u(f) producing thrust `f` N: eq. (3) inverted, clamped to [u_min, u_max].
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_command(model: *const RotorModel, f: f32, u: *mut f32) -> Status {
    rotor_scalar(model, f, u, ro::RotorModel::command)
}

/// The drag-torque coefficient kappa(f) of eq. (5), m (held constant below max(f_min, 2 % f_max)).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_kappa(model: *const RotorModel, f: f32, kappa: *mut f32) -> Status {
    rotor_scalar(model, f, kappa, ro::RotorModel::kappa)
}

/// kappa(f) as the mixer evaluates it, m: the model's fit (within its stated error of eq. 5, see
/// `rotormix_rotor_model_kappa_fit`), held constant below max(f_min, 2 % f_max) and above f_max.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_fitted_kappa(model: *const RotorModel, f: f32, kappa: *mut f32) -> Status {
    rotor_scalar(model, f, kappa, ro::RotorModel::fitted_kappa)
}

/// Which form of kappa(f) the mixer uses for this model, and its stated error against eq. (5).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_model_kappa_fit(model: *const RotorModel, fit: *mut KappaFit) -> Status {
    run(|| {
        let m = get(model)?;
        let f = m.kappa_fit();
        let (form, pieces) = match f.form() {
            ro::kappa::KappaForm::Constant => (KappaFitForm::Constant, 0),
            ro::kappa::KappaForm::Polynomial { degree } => (KappaFitForm::Polynomial, degree as u32),
            ro::kappa::KappaForm::Segmented { segments, .. } => (KappaFitForm::Segmented, segments as u32),
            ro::kappa::KappaForm::Exact => (KappaFitForm::Exact, 0),
        };
        out(fit)?.write(KappaFit { form: form as u32, pieces, max_error: f.max_error() });
        Ok(())
    })
}

/// Fits f(u) (eq. 3) and tau(u) (eq. 4) to `count` thrust-stand samples by least squares (the
/// paper's Figs. 3-4). Build a model from the result with `rotormix_rotor_model_init`.
///
/// Errors: NULL_POINTER; NOT_ENOUGH_SAMPLES (fewer than three distinct commands, or count = 0);
/// NON_FINITE_PARAMETER (a sample is NaN or infinite).
#[no_mangle]
pub unsafe extern "C" fn rotormix_fit_rotor(samples: *const StandSample, count: u32, fit: *mut RotorFit) -> Status {
    run(|| {
        let s = nonnull(samples)?;
        let o = out(fit)?;
        // `StandSample` and the core's `StandSample<f32>` have the same layout (checked below).
        let samples = core::slice::from_raw_parts(s.cast::<ro::StandSample<f32>>(), count as usize);
        let r = ro::fit_rotor(samples).map_err(core_err)?;
        o.write(RotorFit { thrust: from_core_fit(&r.thrust), torque: from_core_fit(&r.torque) });
        Ok(())
    })
}

const _: () = assert!(
    size_of::<StandSample>() == size_of::<ro::StandSample<f32>>()
        && align_of::<StandSample>() == align_of::<ro::StandSample<f32>>()
        && core::mem::offset_of!(StandSample, command) == core::mem::offset_of!(ro::StandSample<f32>, command)
        && core::mem::offset_of!(StandSample, thrust) == core::mem::offset_of!(ro::StandSample<f32>, thrust)
        && core::mem::offset_of!(StandSample, torque) == core::mem::offset_of!(ro::StandSample<f32>, torque)
);

fn from_core_fit(p: &ro::PolynomialFit<f32>) -> PolynomialFit {
    PolynomialFit { poly: from_core_quadratic(p.poly), rms: p.rms, max_abs: p.max_abs, samples: p.samples as u32 }
}

// ---------------------------------------------------------------------------------------------

// ---------------------------------------------------------------------------------------------
// Rotor set (fitness factors, section II).
// ---------------------------------------------------------------------------------------------

/// Four rotors of `model` with fitness factors gamma_i (4 values, each in (0, 2]): f_i = gamma_i
/// f(u_i), limits [gamma_i f_min, gamma_i f_max].
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model); NON_FINITE_PARAMETER; INVALID_FITNESS.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_init(
    set: *mut RotorSet,
    model: *const RotorModel,
    fitness: *const f32,
) -> Status {
    if fitness.is_null() {
        return Status::NullPointer;
    }
    init(set, || ro::RotorSet::new(*get(model)?, read_array(fitness)?).map_err(core_err))
}

/// Four identical rotors of `model` (gamma_i = 1).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED (model).
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_init_uniform(set: *mut RotorSet, model: *const RotorModel) -> Status {
    init(set, || Ok(ro::RotorSet::uniform(*get(model)?)))
}

/// The per-rotor thrust limits gamma_i f_min and gamma_i f_max (4 values each), N.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_limits(set: *const RotorSet, lower: *mut f32, upper: *mut f32) -> Status {
    run(|| {
        let s = get(set)?;
        let (lo, hi) = (out(lower)?, out(upper)?);
        lo.cast::<[f32; 4]>().write(*s.lower());
        hi.cast::<[f32; 4]>().write(*s.upper());
        Ok(())
    })
}

/// Motor commands u_i = u(f_i / gamma_i) (eq. 3 inverted, clamped) for 4 thrusts (N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_commands(
    set: *const RotorSet,
    thrusts: *const f32,
    commands: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let f = read_array::<4>(thrusts)?;
        let o = out(commands)?;
        input_finite(&f)?;
        o.cast::<[f32; 4]>().write(s.commands(&f));
        Ok(())
    })
}

/// True thrusts f_i = gamma_i f(u_i), N, for 4 motor commands.
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_thrusts(
    set: *const RotorSet,
    commands: *const f32,
    thrusts: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let u = read_array::<4>(commands)?;
        let o = out(thrusts)?;
        input_finite(&u)?;
        o.cast::<[f32; 4]>().write(s.thrusts(&u));
        Ok(())
    })
}

/// kappa_i(f_i) = kappa(f_i / gamma_i) (eq. 5), m, for 4 thrusts (N).
///
/// Errors: NULL_POINTER; NOT_INITIALIZED; NON_FINITE_INPUT.
#[no_mangle]
pub unsafe extern "C" fn rotormix_rotor_set_kappa(
    set: *const RotorSet,
    thrusts: *const f32,
    kappa: *mut f32,
) -> Status {
    run(|| {
        let s = get(set)?;
        let f = read_array::<4>(thrusts)?;
        let o = out(kappa)?;
        input_finite(&f)?;
        o.cast::<[f32; 4]>().write(s.kappa_exact(&f));
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------------
