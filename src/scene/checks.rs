//! The checks of single values that validation ([`super::validate`]) and the primitives'
//! checks (`primitive.rs`) share: each names the value's path and field in its error.

use glam::DVec3;

use super::{Result, SceneError};

/// The error of a bad value at `path.field` (`field` empty: the node itself).
pub(super) fn bad(path: &str, field: &str, message: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        path: if field.is_empty() {
            path.to_string()
        } else {
            format!("{path}.{field}")
        },
        message: message.into(),
    }
}

pub(super) fn finite(path: &str, field: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(path, field, "must be finite"))
    }
}

pub(super) fn positive(path: &str, field: &str, v: f64) -> Result<f64> {
    finite(path, field, v)?;
    if v > 0.0 {
        Ok(v)
    } else {
        Err(bad(path, field, format!("must be > 0 (got {v})")))
    }
}

pub(super) fn non_negative(path: &str, field: &str, v: f64) -> Result<f64> {
    finite(path, field, v)?;
    if v >= 0.0 {
        Ok(v)
    } else {
        Err(bad(path, field, format!("must be >= 0 (got {v})")))
    }
}

pub(super) fn finite3(path: &str, field: &str, v: DVec3) -> Result<DVec3> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(bad(path, field, "must be finite"))
    }
}

pub(super) fn nonzero3(path: &str, field: &str, v: DVec3) -> Result<DVec3> {
    finite3(path, field, v)?;
    if v.length() > 1e-12 {
        Ok(v)
    } else {
        Err(bad(
            path,
            field,
            format!(
                "must be longer than 1e-12 (its length is {:e}): a direction needs a length",
                v.length()
            ),
        ))
    }
}
