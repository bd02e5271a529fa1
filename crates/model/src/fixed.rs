//! Reading fixed-length number lists (`window = [5.0, 7.0]`) from scenario
//! files exactly: serde's array support takes the first `N` elements of a
//! longer list and drops the rest, which would run a scenario other than
//! the one written. Every `[f64; N]` field of a scenario or study reads
//! through [`exactly`], which refuses a list of any other length with an
//! error naming the key (the TOML parser adds the line).

use serde::Deserialize;
use serde::de::{Deserializer, Error};

/// Reads a list of exactly `N` numbers for the field `key` (its path in a
/// scenario file, such as `run.window`), described as `shape` (such as
/// `[start, end] in m`).
///
/// # Errors
/// A deserialisation error "`key` needs exactly N numbers `shape`, got M"
/// for a list of another length, or the parser's own error for a value that
/// is not a list of numbers.
pub fn exactly<'de, D, const N: usize>(
    deserializer: D,
    key: &str,
    shape: &str,
) -> Result<[f64; N], D::Error>
where
    D: Deserializer<'de>,
{
    let values = Vec::<f64>::deserialize(deserializer)?;
    <[f64; N]>::try_from(values.as_slice()).map_err(|_| {
        D::Error::custom(format!(
            "`{key}` needs exactly {N} numbers {shape}, got {}",
            values.len()
        ))
    })
}

/// [`exactly`] for an optional field (absent stays `None`).
///
/// # Errors
/// As [`exactly`].
pub fn exactly_optional<'de, D, const N: usize>(
    deserializer: D,
    key: &str,
    shape: &str,
) -> Result<Option<[f64; N]>, D::Error>
where
    D: Deserializer<'de>,
{
    let values = Option::<Vec<f64>>::deserialize(deserializer)?;
    values
        .map(|v| {
            <[f64; N]>::try_from(v.as_slice()).map_err(|_| {
                D::Error::custom(format!(
                    "`{key}` needs exactly {N} numbers {shape}, got {}",
                    v.len()
                ))
            })
        })
        .transpose()
}
