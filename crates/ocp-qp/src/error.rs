//! Misuse errors (bad dimensions, data or settings). Non-convergence is not an error but a
//! [`SolveStatus`](crate::SolveStatus).

use alloc::string::String;
use core::fmt;

/// A problem, settings or file that cannot be used.
#[derive(Debug, Clone, PartialEq)]
pub enum OcpError {
    /// Shapes that do not match the dimensions.
    Dimension(String),
    /// Data that are not finite, not ordered, not symmetric...
    Data(String),
    /// Settings out of range.
    Settings(String),
    /// A QP file that cannot be read: the key and what is wrong with it.
    Format(String),
    /// The problem's dimensions differ from those the solver was built for.
    DimsMismatch,
}

impl fmt::Display for OcpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OcpError::Dimension(s) => write!(f, "dimension error: {s}"),
            OcpError::Data(s) => write!(f, "invalid data: {s}"),
            OcpError::Settings(s) => write!(f, "invalid settings: {s}"),
            OcpError::Format(s) => write!(f, "invalid QP file: {s}"),
            OcpError::DimsMismatch => {
                write!(f, "the problem's dimensions differ from the solver's")
            }
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for OcpError {}
