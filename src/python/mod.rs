//! PyO3 bindings: the `stylewarp._core` extension module. The only place in the crate that knows Python.
//! Each submodule wraps one part of the core with thin view-based functions that release the GIL.

use pyo3::prelude::*;

mod args;
mod bvh;
mod dtw;
mod errors;
mod interrupt;
mod kinematics;
mod linearize;
mod methods;
mod multilevel;
mod path;
mod repetitions;
mod search;
mod table;
mod velocity;
mod warp;

/// The `stylewarp._core` module.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    linearize::register(m)?;
    table::register(m)?;
    methods::register(m)?;
    path::register(m)?;
    dtw::register(m)?;
    multilevel::register(m)?;
    bvh::register(m)?;
    search::register(m)?;
    kinematics::register(m)?;
    velocity::register(m)?;
    repetitions::register(m)?;
    warp::register(m)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
