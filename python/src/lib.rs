//! Python bindings of the rotormix tool, kept thin: each function takes paths and options, calls the
//! tool's own command code and returns text (a JSON report, a recording CSV, a fit as JSON) that the
//! Python package (`python/rotormix/__init__.py`) turns into dicts and tables. Errors become
//! `ValueError` with the tool's message (file, line, column where known).
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use rotormix_tool::cli::{convert, diagnose, fit_rotor};
use std::path::PathBuf;

fn err(e: String) -> PyErr {
    PyValueError::new_err(e)
}

/// The diagnosis report (spec section 3) of a recording (CSV with `model`, or a PX4 ULog with or
/// without it), as JSON text.
#[pyfunction]
#[pyo3(signature = (path, model=None))]
fn diagnose_json(py: Python<'_>, path: PathBuf, model: Option<PathBuf>) -> PyResult<String> {
    py.detach(|| diagnose::report_of(&diagnose::DiagnoseArgs::new(path, model))?.to_json_string()).map_err(err)
}

/// A PX4 ULog converted to a recording (spec section 1: FLU body frame, z-up world, SI units), as
/// CSV text.
#[pyfunction]
fn convert_csv(py: Python<'_>, ulg: PathBuf) -> PyResult<String> {
    py.detach(|| {
        let args = convert::ConvertArgs::airborne(ulg);
        let (converted, _, _) = convert::convert_file(&args)?;
        Ok(rotormix_tool::recording::csv::to_csv_string(&converted.recording, &[]))
    })
    .map_err(err)
}

/// The thrust-stand fit (eqs. 3-5) and the autopilot settings of a stand file, as JSON text.
#[pyfunction]
#[pyo3(signature = (path, columns=None, u_range=None, rotors=1.0))]
fn fit_rotor_json(
    py: Python<'_>,
    path: PathBuf,
    columns: Option<String>,
    u_range: Option<String>,
    rotors: f64,
) -> PyResult<String> {
    py.detach(|| {
        let args = fit_rotor::FitRotorArgs {
            stand: path,
            columns,
            u_range,
            rotors,
            min_thrust: 0.02,
            plot: None,
            model_out: None,
            params_out: None,
            spin: None,
        };
        let (_, fit) = fit_rotor::fit_file(&args)?;
        Ok(fit_rotor::fit_json(&fit))
    })
    .map_err(err)
}

/// The native part of the `rotormix` Python package.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(diagnose_json, m)?)?;
    m.add_function(wrap_pyfunction!(convert_csv, m)?)?;
    m.add_function(wrap_pyfunction!(fit_rotor_json, m)?)?;
    Ok(())
}
