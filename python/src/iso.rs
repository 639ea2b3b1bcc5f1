//! ISO/TS 15066 speed limits from the core (`rmplan::iso15066`), as dicts with the command line's JSON keys.

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use rmplan::iso15066::{self, BodyRegion, BODY_REGIONS};

fn region_dict<'py>(py: Python<'py>, r: &BodyRegion) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("region", r.name)?;
    d.set_item("effective_mass_kg", r.effective_mass_kg)?;
    d.set_item("spring_constant_n_per_mm", r.spring_constant_n_per_mm)?;
    d.set_item("max_quasi_static_force_n", r.max_quasi_static_force_n)?;
    d.set_item("max_transient_force_n", r.max_transient_force_n)?;
    d.set_item("contact_discouraged", r.contact_discouraged)?;
    Ok(d)
}

fn check_mass(rm: f64) -> PyResult<()> {
    if rm > 0.0 && !rm.is_nan() {
        Ok(())
    } else {
        Err(PyValueError::new_err(format!("reflected mass must be a positive number of kg, got {rm}")))
    }
}

fn region(name: &str) -> PyResult<&'static BodyRegion> {
    BODY_REGIONS.iter().find(|r| r.name == name).ok_or_else(|| {
        let known: Vec<&str> = BODY_REGIONS.iter().map(|r| r.name).collect();
        PyValueError::new_err(format!("unknown body region '{name}' (regions: {})", known.join(", ")))
    })
}

/// The body regions of ISO/TS 15066:2016 Annex A (Tables A.2 and A.3).
#[pyfunction]
fn iso15066_body_regions(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    BODY_REGIONS.iter().map(|r| region_dict(py, r)).collect()
}

/// Speed limits of every body region for a robot of reflected mass `rm` (kg).
#[pyfunction]
fn iso15066_speed_limits(py: Python<'_>, rm: f64) -> PyResult<Vec<Bound<'_, PyDict>>> {
    check_mass(rm)?;
    iso15066::speed_limits(rm)
        .iter()
        .map(|l| {
            let d = region_dict(py, &l.region)?;
            d.set_item("reduced_mass_kg", l.reduced_mass_kg)?;
            d.set_item("max_speed_m_s", l.max_speed_m_s)?;
            Ok(d)
        })
        .collect()
}

/// Largest permissible transient-contact speed (m/s) with body region `region` for reflected mass `rm` (kg).
#[pyfunction]
fn iso15066_max_transient_speed(region_name: &str, rm: f64) -> PyResult<f64> {
    check_mass(rm)?;
    Ok(iso15066::max_transient_speed(region(region_name)?, rm))
}

/// Reduced mass `(1/m_H + 1/m_R)⁻¹` (kg) of a contact between a body region of mass `human_kg` and the robot.
#[pyfunction]
fn iso15066_reduced_mass(human_kg: f64, robot_kg: f64) -> PyResult<f64> {
    check_mass(human_kg)?;
    check_mass(robot_kg)?;
    Ok(iso15066::reduced_mass(human_kg, robot_kg))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(iso15066_body_regions, m)?)?;
    m.add_function(wrap_pyfunction!(iso15066_speed_limits, m)?)?;
    m.add_function(wrap_pyfunction!(iso15066_max_transient_speed, m)?)?;
    m.add_function(wrap_pyfunction!(iso15066_reduced_mass, m)?)?;
    Ok(())
}
