//! Errors of the core. Each names what happened, to which particle and when,
//! so that the front-end can report it in one line.

use std::fmt;

#[derive(Clone, Debug, PartialEq)]
pub enum Error {
    /// Bad parameter or input array (name, value, why).
    Input { field: String, message: String },
    /// A NaN or infinity appeared in a particle field.
    NonFinite { field: &'static str, particle: u32, time: f64, step: u64 },
    /// A particle left the computational domain (through a wall).
    LeftDomain { particle: u32, position: Vec<f64>, time: f64, step: u64 },
    /// Fixed time step too large for the current speed.
    Courant { courant: f64, limit: f64, max_speed: f64, particle: u32, time: f64, step: u64 },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input { field, message } => write!(f, "{field}: {message}"),
            Error::NonFinite { field, particle, time, step } => write!(
                f,
                "non-finite {field} at particle {particle}, t = {time:.6e} s (step {step})"
            ),
            Error::LeftDomain { particle, position, time, step } => write!(
                f,
                "particle {particle} left the domain at {position:?}, t = {time:.6e} s (step {step}): it passed through a wall"
            ),
            Error::Courant { courant, limit, max_speed, particle, time, step } => write!(
                f,
                "Courant number {courant:.3} exceeds the limit {limit} (max speed {max_speed:.3} m/s at particle {particle}), t = {time:.6e} s (step {step}); reduce time.dt or set time.adaptive = true"
            ),
        }
    }
}

impl std::error::Error for Error {}

pub type Result<T> = std::result::Result<T, Error>;

pub(crate) fn input_err<T>(field: &str, message: impl Into<String>) -> Result<T> {
    Err(Error::Input { field: field.to_string(), message: message.into() })
}

/// Every per-particle array has as many entries as there are positions.
pub(crate) fn check_lengths(prefix: &str, n: usize, fields: &[(&str, usize)]) -> Result<()> {
    match fields.iter().find(|(_, len)| *len != n) {
        Some((name, len)) => input_err(&format!("{prefix}{name}"), format!("has {len} entries, positions has {n}")),
        None => Ok(()),
    }
}
