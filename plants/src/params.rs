//! Parameter parsing shared by the plants: TOML tables from a scenario's `[plant_params]` into a
//! plant's `Copy + Default` parameter struct, with errors that name the field and its range.

use hilbench_core::blocks::BlockError;

/// Why a plant's parameters were refused.
#[derive(Debug, thiserror::Error)]
pub enum ParamError {
    /// The table does not match the parameter struct (unknown field, wrong type).
    #[error("plant_params: {0}")]
    Schema(String),
    /// A field is out of range.
    #[error("plant_params.{field} = {value}: allowed {allowed}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
        /// Allowed range.
        allowed: &'static str,
    },
    /// A block refused its parameters.
    #[error(transparent)]
    Block(#[from] BlockError),
}

/// Parses `table` into `T`, keeping `T::default()` for absent fields.
pub fn from_table<T: serde::de::DeserializeOwned>(table: &toml::Table) -> Result<T, ParamError> {
    T::deserialize(toml::Value::Table(table.clone()))
        .map_err(|e| ParamError::Schema(e.to_string().trim_end().to_string()))
}

/// `Ok(x)` when `range` contains `x` (so NaN fails), else the error naming `field`.
pub fn check(
    field: &'static str,
    x: f64,
    range: std::ops::RangeInclusive<f64>,
    allowed: &'static str,
) -> Result<f64, ParamError> {
    if range.contains(&x) {
        Ok(x)
    } else {
        Err(ParamError::OutOfRange {
            field,
            value: x,
            allowed,
        })
    }
}
