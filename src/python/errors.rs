//! Maps [`crate::StylewarpError`] variant by variant to Python exceptions, all subclasses of
//! `stylewarp.StylewarpError` (itself a `ValueError`), through `impl From<StylewarpError> for PyErr`.

use pyo3::create_exception;
use pyo3::exceptions::{PyKeyboardInterrupt, PyOSError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyList;

use crate::StylewarpError as CoreError;

create_exception!(
    stylewarp,
    StylewarpError,
    PyValueError,
    "Base class of stylewarp's errors (a ValueError, so `except ValueError` catches it too)."
);
create_exception!(
    stylewarp,
    InvalidInputError,
    StylewarpError,
    "The input is empty, non-finite, of the wrong type or shape, or a parameter is out of range."
);
create_exception!(
    stylewarp,
    InfeasibleAlignmentError,
    StylewarpError,
    "The window or step rule admits no warping path."
);
create_exception!(
    stylewarp,
    NotConvergedError,
    StylewarpError,
    "An iterative estimate (e.g. a joint's Karcher mean rotation) did not converge."
);
create_exception!(
    stylewarp,
    MalformedFileError,
    StylewarpError,
    "A motion file (BVH, npz) does not follow its format; the message names the line and the problem."
);

impl From<CoreError> for PyErr {
    fn from(err: CoreError) -> PyErr {
        let message = err.to_string();
        match err {
            CoreError::Infeasible(_) => InfeasibleAlignmentError::new_err(message),
            CoreError::EmptyInput { .. }
            | CoreError::NonFinite { .. }
            | CoreError::ShapeMismatch(_)
            | CoreError::InvalidParameter { .. }
            | CoreError::InvalidWindow(_)
            | CoreError::InvalidQuaternion { .. }
            | CoreError::MemoryLimit { .. }
            | CoreError::OutOfMemory { .. }
            | CoreError::Overflow(_)
            | CoreError::Unrepresentable { .. } => InvalidInputError::new_err(message),
            CoreError::Interrupted => PyKeyboardInterrupt::new_err(message),
            CoreError::NotConverged { .. } => NotConvergedError::new_err(message),
            CoreError::MalformedFile { .. } => MalformedFileError::new_err(message),
            CoreError::Io { .. } => PyOSError::new_err(message),
            // `StylewarpError` is non-exhaustive only for downstream crates; inside the crate the match is
            // complete, so a new variant does not compile until it is mapped here.
        }
    }
}

/// Converts a core error into the matching Python exception (the `From` impl, as a function for `map_err`).
pub(crate) fn to_py(err: CoreError) -> PyErr {
    err.into()
}

/// One sample of every core error variant, by variant name, as the Python exception it becomes (for the test
/// that checks the mapping from Python).
#[pyfunction]
fn _sample_errors(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let samples: Vec<(&str, CoreError)> = vec![
        ("EmptyInput", CoreError::EmptyInput { what: "x" }),
        (
            "NonFinite",
            CoreError::NonFinite {
                what: "x",
                row: 0,
                col: 0,
            },
        ),
        ("ShapeMismatch", CoreError::ShapeMismatch("sample".into())),
        (
            "InvalidParameter",
            CoreError::InvalidParameter {
                name: "radius",
                reason: "sample".into(),
            },
        ),
        ("InvalidWindow", CoreError::InvalidWindow("sample".into())),
        (
            "InvalidQuaternion",
            CoreError::InvalidQuaternion {
                what: "q",
                frame: 0,
                joint: 0,
                problem: "sample".into(),
            },
        ),
        (
            "NotConverged",
            CoreError::NotConverged {
                what: "sample".into(),
                iterations: 1,
                last_step: 1.0,
            },
        ),
        (
            "MalformedFile",
            CoreError::MalformedFile {
                line: 1,
                problem: "sample".into(),
            },
        ),
        (
            "Io",
            CoreError::Io {
                path: "sample".into(),
                problem: "sample".into(),
            },
        ),
        ("Infeasible", CoreError::Infeasible("sample".into())),
        (
            "MemoryLimit",
            CoreError::MemoryLimit {
                what: "sample".into(),
                needed: 2,
                limit: 1,
            },
        ),
        (
            "OutOfMemory",
            CoreError::OutOfMemory {
                what: "sample".into(),
                needed: 2,
            },
        ),
        ("Overflow", CoreError::Overflow("sample".into())),
        ("Interrupted", CoreError::Interrupted),
        (
            "Unrepresentable",
            CoreError::Unrepresentable {
                joint: "sample".into(),
                frame: 0,
                problem: "sample".into(),
            },
        ),
    ];
    let items = samples
        .into_iter()
        .map(|(name, err)| (name, PyErr::from(err).into_value(py)))
        .collect::<Vec<_>>();
    PyList::new(py, items)
}

/// Adds the exception classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("StylewarpError", py.get_type::<StylewarpError>())?;
    m.add("InvalidInputError", py.get_type::<InvalidInputError>())?;
    m.add("NotConvergedError", py.get_type::<NotConvergedError>())?;
    m.add("MalformedFileError", py.get_type::<MalformedFileError>())?;
    m.add(
        "InfeasibleAlignmentError",
        py.get_type::<InfeasibleAlignmentError>(),
    )?;
    m.add_function(wrap_pyfunction!(_sample_errors, m)?)?;
    Ok(())
}
