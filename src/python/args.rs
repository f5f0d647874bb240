//! What the bindings share: Python values checked and turned into core parameters (counts, reals, choices)
//! with errors that name the argument, and a core [`Alignment`] turned into `stylewarp.Alignment`.

use ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyString};

use crate::{Alignment, SlopeMode, StylewarpError};

/// An argument that was given (`Some`) and is not `None`.
fn given<'a, 'py>(value: Option<&'a Bound<'py, PyAny>>) -> Option<&'a Bound<'py, PyAny>> {
    value.filter(|v| !v.is_none())
}

/// A non-negative whole number (`None` or absent stays `None`). Bools, floats and strings are refused, and
/// so are negative and too-large values, each with an error that names the argument and the value.
pub(crate) fn opt_count(
    value: Option<&Bound<'_, PyAny>>,
    name: &'static str,
) -> Result<Option<usize>, StylewarpError> {
    let Some(value) = given(value) else {
        return Ok(None);
    };
    let refuse = |why: &str| StylewarpError::InvalidParameter {
        name,
        reason: format!(
            "must be a non-negative whole number, got {} {why}",
            short_repr(value)
        ),
    };
    if value.is_instance_of::<PyBool>() || value.is_instance_of::<PyFloat>() {
        return Err(refuse(""));
    }
    let index = value.call_method0("__index__").map_err(|_| refuse(""))?;
    if index.lt(0).unwrap_or(true) {
        return Err(refuse("(negative)"));
    }
    index
        .extract::<usize>()
        .map(Some)
        .map_err(|_| refuse(&format!("(more than {})", usize::MAX)))
}

/// A real number (`None` or absent stays `None`); bools and non-numbers are refused, naming the argument.
pub(crate) fn opt_real(
    value: Option<&Bound<'_, PyAny>>,
    name: &'static str,
) -> Result<Option<f64>, StylewarpError> {
    let Some(value) = given(value) else {
        return Ok(None);
    };
    let refuse = || StylewarpError::InvalidParameter {
        name,
        reason: format!("must be a number, got {}", short_repr(value)),
    };
    if value.is_instance_of::<PyBool>() || value.is_instance_of::<PyString>() {
        return Err(refuse());
    }
    value.extract::<f64>().map(Some).map_err(|_| refuse())
}

/// A flag: `True` or `False` (numpy bools too); `None` or absent is `false`. Anything else is refused,
/// naming the argument.
pub(crate) fn opt_flag(
    value: Option<&Bound<'_, PyAny>>,
    name: &'static str,
) -> Result<bool, StylewarpError> {
    let Some(value) = given(value) else {
        return Ok(false);
    };
    let numpy_bool = value
        .py()
        .import("numpy")
        .and_then(|numpy| numpy.getattr("bool_"))
        .and_then(|bool_type| value.is_instance(&bool_type))
        .unwrap_or(false);
    if value.is_instance_of::<PyBool>() || numpy_bool {
        return value
            .is_truthy()
            .map_err(|_| StylewarpError::InvalidParameter {
                name,
                reason: "must be True or False".into(),
            });
    }
    Err(StylewarpError::InvalidParameter {
        name,
        reason: format!("must be True or False, got {}", short_repr(value)),
    })
}

/// One of `choices` (`None` or absent stays `None`).
pub(crate) fn opt_choice(
    value: Option<&Bound<'_, PyAny>>,
    name: &'static str,
    choices: &[&'static str],
) -> Result<Option<&'static str>, StylewarpError> {
    let Some(value) = given(value) else {
        return Ok(None);
    };
    let text = value.extract::<String>().ok();
    choices
        .iter()
        .find(|c| text.as_deref() == Some(**c))
        .copied()
        .map(Some)
        .ok_or_else(|| StylewarpError::InvalidParameter {
            name,
            reason: format!(
                "must be {}, got {}",
                choices
                    .iter()
                    .map(|c| format!("{c:?}"))
                    .collect::<Vec<_>>()
                    .join(" or "),
                short_repr(value)
            ),
        })
}

/// `repr(value)`, cut to 60 characters (a 5000-digit number must not flood the message).
pub(crate) fn short_repr(value: &Bound<'_, PyAny>) -> String {
    let text = value
        .repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "<unprintable>".to_string());
    if text.chars().count() > 60 {
        let head: String = text.chars().take(57).collect();
        format!("{head}...")
    } else {
        text
    }
}

/// A slope mode by its Python name.
pub(crate) fn slope_mode(name: &str) -> SlopeMode {
    match name {
        "accumulated" => SlopeMode::Accumulated,
        _ => SlopeMode::Local,
    }
}

/// The Python name of a slope mode.
pub(crate) fn slope_mode_name(mode: SlopeMode) -> &'static str {
    match mode {
        SlopeMode::Local => "local",
        SlopeMode::Accumulated => "accumulated",
    }
}

/// The accepted names of the slope modes.
pub(crate) const SLOPE_MODES: &[&str] = &["local", "accumulated"];

/// A series as the `(n, d)` float64 C-contiguous array the kernels read, converted once by
/// `stylewarp._arguments.as_series` (which refuses complex, masked, ragged and wrongly shaped input).
pub(crate) fn series<'py>(
    value: &Bound<'py, PyAny>,
    name: &str,
) -> PyResult<PyReadonlyArray2<'py, f64>> {
    let py = value.py();
    let converted = py
        .import("stylewarp._arguments")?
        .getattr("as_series")?
        .call1((value, name))?;
    converted.extract::<PyReadonlyArray2<'py, f64>>()
}

/// The `(K, 2)` int64 array of a warping path's cells; column 0 indexes the first series.
pub(crate) fn path_array(cells: &[(usize, usize)]) -> Array2<i64> {
    Array2::from_shape_fn(
        (cells.len(), 2),
        |(r, c)| if c == 0 { cells[r].0 } else { cells[r].1 } as i64,
    )
}

/// Cycle boundaries given as int64 frames, refusing a negative one.
pub(crate) fn boundary_frames(
    boundaries: ndarray::ArrayView1<'_, i64>,
) -> Result<Vec<usize>, StylewarpError> {
    boundaries
        .iter()
        .map(|&b| {
            usize::try_from(b).map_err(|_| StylewarpError::InvalidParameter {
                name: "boundaries",
                reason: format!("cycle boundaries are frames ≥ 0, got {b}"),
            })
        })
        .collect()
}

/// A core alignment as a `stylewarp.Alignment`.
pub(crate) fn to_alignment(py: Python<'_>, alignment: Alignment) -> PyResult<Bound<'_, PyAny>> {
    let path = path_array(&alignment.path).into_pyarray(py);
    py.import("stylewarp._alignment")?
        .getattr("Alignment")?
        .call1((path, alignment.cost, alignment.distance))
}

/// A crate [`Alignment`] and the time map its method reports (`stylewarp.Velocity`'s smoothed map) as a
/// `stylewarp.Alignment`, whose `time_map` is then that map.
pub(crate) fn to_alignment_with_map(
    py: Python<'_>,
    alignment: Alignment,
    time_map: Vec<f64>,
) -> PyResult<Bound<'_, PyAny>> {
    let path = path_array(&alignment.path).into_pyarray(py);
    py.import("stylewarp._alignment")?
        .getattr("Alignment")?
        .call1((
            path,
            alignment.cost,
            alignment.distance,
            time_map.into_pyarray(py),
        ))
}
