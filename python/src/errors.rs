//! Library errors as Python exceptions, with the library's messages: `OSError` (or its
//! `FileNotFoundError` / `PermissionError` subclasses) when a file cannot be read or written,
//! `ValueError` for bad input, including a file whose content is not what it should be.

use pyo3::PyErr;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyPermissionError, PyValueError};

/// An `OSError` of the subclass Python gives this kind of I/O error, with `message`.
pub(crate) fn os_error(kind: std::io::ErrorKind, message: String) -> PyErr {
    match kind {
        std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(message),
        std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(message),
        _ => PyOSError::new_err(message),
    }
}

/// A `ValueError` with `message`.
pub(crate) fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

pub(crate) fn mdp(e: casx_mdp::MdpError) -> PyErr {
    match &e {
        casx_mdp::MdpError::Io { error, .. } => os_error(error.kind(), e.to_string()),
        _ => value_error(e.to_string()),
    }
}

pub(crate) fn logics(e: casx_logics::LogicsError) -> PyErr {
    match &e {
        casx_logics::LogicsError::Io { source, .. } => os_error(source.kind(), e.to_string()),
        _ => value_error(e.to_string()),
    }
}

pub(crate) fn encounters(e: casx_encounters::EncounterError) -> PyErr {
    match &e {
        casx_encounters::EncounterError::Io { source, .. } => {
            os_error(source.kind(), e.to_string())
        }
        casx_encounters::EncounterError::ModelNotFound { .. } => {
            os_error(std::io::ErrorKind::NotFound, e.to_string())
        }
        _ => value_error(e.to_string()),
    }
}

pub(crate) fn sim(e: casx_sim::SimError) -> PyErr {
    match &e {
        casx_sim::SimError::Io { source, .. } => os_error(source.kind(), e.to_string()),
        _ => value_error(e.to_string()),
    }
}

/// An error chain from the study (or any `anyhow` caller): `OSError` when an I/O error is in
/// the chain, else `ValueError`; the message is the whole chain.
pub(crate) fn chain(e: &anyhow::Error) -> PyErr {
    let message = format!("{e:#}");
    for cause in e.chain() {
        let kind = if let Some(io) = cause.downcast_ref::<std::io::Error>() {
            Some(io.kind())
        } else if let Some(casx_mdp::MdpError::Io { error, .. }) = cause.downcast_ref() {
            Some(error.kind())
        } else if let Some(casx_encounters::EncounterError::Io { source, .. }) =
            cause.downcast_ref()
        {
            Some(source.kind())
        } else if let Some(casx_sim::SimError::Io { source, .. }) = cause.downcast_ref() {
            Some(source.kind())
        } else if let Some(casx_logics::LogicsError::Io { source, .. }) = cause.downcast_ref() {
            Some(source.kind())
        } else {
            None
        };
        if let Some(kind) = kind {
            return os_error(kind, message);
        }
    }
    value_error(message)
}
