//! Errors of model loading, validation and solving. Each says what is wrong, where (file,
//! line:column, element, parameter) and how to fix it.

use std::path::PathBuf;

/// Everything that can go wrong between a model file and a solution.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// The file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// RON syntax or schema error, with its position.
    #[error("{path}:{line}:{column}: {message}")]
    Parse {
        /// The file.
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// RON's message (unknown field, expected type, ...).
        message: String,
    },
    /// A validation error after parsing: names the item and says how to fix it.
    #[error("{path}: {location}: {message}")]
    Invalid {
        /// The file.
        path: String,
        /// The item: `element "k3" field stiffness`, `parameter "E"`, `node "W2"`.
        location: String,
        /// What is wrong and how to fix it.
        message: String,
    },
    /// An unknown parameter in `--set` or a study.
    #[error("unknown parameter `{name}`; known parameters: {}", known.join(", "))]
    UnknownParameter {
        /// The name given.
        name: String,
        /// The names the model defines.
        known: Vec<String>,
    },
    /// A malformed `--set` argument.
    #[error("`--set {text}`: {message}; write it as NAME=VALUE, e.g. --set k3=1e6")]
    BadOverride {
        /// The argument.
        text: String,
        /// What is wrong.
        message: String,
    },
    /// One parameter given twice by repeated `--set` options (only one value could hold).
    #[error("`--set {first}` and `--set {second}` both set parameter `{name}`; give each parameter once")]
    RepeatedOverride {
        /// The parameter.
        name: String,
        /// The first option's text.
        first: String,
        /// The repeated option's text.
        second: String,
    },
    /// The model has a mechanism: the DOFs named can move without resistance.
    #[error(
        "{path}: the model is singular: a mechanism moves {}; constrain one of these DOFs or connect it with a \
         spring or beam of non-zero stiffness",
        dofs.join(", ")
    )]
    Singular {
        /// The file.
        path: String,
        /// The DOFs, as "node kind" (e.g. "G5 Uy").
        dofs: Vec<String>,
    },
    /// Any other failure of the FEM core (reported with its own message).
    #[error("{path}: {source}")]
    Core {
        /// The file.
        path: String,
        /// The core error.
        source: fem_core::CoreError,
    },
}

impl ModelError {
    /// This error of a file that `referrer`'s field `field` names: a file that cannot be read
    /// is reported at the referring field (the other errors already name their own file).
    pub fn referred_from(self, referrer: &str, field: &str) -> Self {
        match self {
            ModelError::Io { path, source } => ModelError::Invalid {
                path: referrer.to_string(),
                location: format!("field {field}"),
                message: format!(
                    "cannot read `{}`: {source}; check the path (relative to this file's folder)",
                    path.display()
                ),
            },
            other => other,
        }
    }
}
