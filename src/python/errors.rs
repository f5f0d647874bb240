//! Maps [`crate::StylewarpError`] variant by variant to Python exceptions, all subclasses of `ValueError`.

use pyo3::create_exception;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::StylewarpError as CoreError;

create_exception!(
    _core,
    StylewarpError,
    PyValueError,
    "Base class of stylewarp's errors (a ValueError)."
);
create_exception!(
    _core,
    InvalidInputError,
    StylewarpError,
    "The input arrays are empty, non-finite, of the wrong shape or out of range."
);
create_exception!(
    _core,
    InfeasibleAlignmentError,
    StylewarpError,
    "The window or step rule admits no warping path."
);

create_exception!(
    _core,
    NotConvergedError,
    StylewarpError,
    "An iterative estimate (e.g. a joint's Karcher mean rotation) did not converge."
);

create_exception!(
    _core,
    MalformedFileError,
    StylewarpError,
    "A motion file (BVH, npz) does not follow its format; the message names the line and the problem."
);

/// Converts a core error into the matching Python exception.
pub(crate) fn to_py(err: CoreError) -> PyErr {
    let message = err.to_string();
    match err {
        CoreError::Infeasible(_) => InfeasibleAlignmentError::new_err(message),
        CoreError::EmptyInput { .. }
        | CoreError::NonFinite { .. }
        | CoreError::ShapeMismatch(_)
        | CoreError::InvalidParameter { .. }
        | CoreError::InvalidWindow(_)
        | CoreError::InvalidQuaternion { .. }
        | CoreError::Unrepresentable { .. } => InvalidInputError::new_err(message),
        CoreError::NotConverged { .. } => NotConvergedError::new_err(message),
        CoreError::MalformedFile { .. } => MalformedFileError::new_err(message),
        // `StylewarpError` is non-exhaustive only for downstream crates; inside the crate the match is complete.
    }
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
    Ok(())
}
