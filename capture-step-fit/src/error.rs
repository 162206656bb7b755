//! The errors of reading and fitting, each naming the file, the line and the column.

use std::fmt;

/// Where in the input an error was found.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The log's path (or the name given to [`crate::read_log_from_reader`]).
    pub file: String,
    /// The 1-based line of the CSV file (the header is line 1), if known.
    pub line: Option<u64>,
    /// The column's header name, if the error concerns one column.
    pub column: Option<String>,
}

impl Location {
    /// A location in `file` at `line`, column `column`.
    pub fn new(file: &str, line: Option<u64>, column: Option<&str>) -> Self {
        Location {
            file: file.to_string(),
            line,
            column: column.map(str::to_string),
        }
    }
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file)?;
        if let Some(line) = self.line {
            write!(f, ", line {line}")?;
        }
        if let Some(column) = &self.column {
            write!(f, ", column `{column}`")?;
        }
        Ok(())
    }
}

/// Everything that can go wrong between a CSV log and a fitted configuration.
///
/// Every variant that concerns the input carries a [`Location`]: the file, the line
/// (1-based, the header is line 1) and the column by its header name.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The file could not be opened or read.
    #[error("{file}: cannot read: {source}")]
    Io {
        /// The path.
        file: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The CSV parser rejected the file (e.g. a row with a different number of fields).
    #[error("{at}: malformed CSV: {message}")]
    Csv {
        /// Where.
        at: Location,
        /// The parser's message.
        message: String,
    },
    /// The file has no header, or a header but no data row.
    #[error("{at}: empty log: {what}")]
    Empty {
        /// Where.
        at: Location,
        /// What is missing.
        what: &'static str,
    },
    /// A required column is absent from the header.
    #[error("{at}: missing required column (required: {required})")]
    MissingColumn {
        /// Where (line 1, the missing column's name).
        at: Location,
        /// All required columns, comma-separated.
        required: &'static str,
    },
    /// A cell is not a number.
    #[error("{at}: not a number: {cell:?}")]
    NotNumeric {
        /// Where.
        at: Location,
        /// The cell's text.
        cell: String,
    },
    /// A cell is NaN or infinite.
    #[error("{at}: not finite: {cell:?}")]
    NotFinite {
        /// Where.
        at: Location,
        /// The cell's text.
        cell: String,
    },
    /// `support` is neither +1 (right) nor −1 (left).
    #[error("{at}: support must be +1 (right) or -1 (left), got {cell:?}")]
    BadSupport {
        /// Where.
        at: Location,
        /// The cell's text.
        cell: String,
    },
    /// `time` does not strictly increase.
    #[error("{at}: time must strictly increase: {time} s after {previous} s")]
    NonMonotonicTime {
        /// Where.
        at: Location,
        /// The previous row's time, s.
        previous: f64,
        /// This row's time, s.
        time: f64,
    },
    /// The CoM does not move: the lateral sway, which every walking gait has, is constant.
    #[error("{at}: the CoM is constant over the whole log (no walking motion to fit)")]
    ConstantCom {
        /// Where (the first data line, the constant column).
        at: Location,
    },
    /// Too few complete steps to fit (all logs together, or for one command).
    #[error("{at}: too few steps: {found} usable, at least {needed} needed ({what})")]
    TooFewSteps {
        /// Where (for a command: the first line with that command, column `cmd_x`).
        at: Location,
        /// Usable steps found.
        found: usize,
        /// Steps needed.
        needed: usize,
        /// What the steps were needed for.
        what: String,
    },
    /// The logs do not excite a parameter (e.g. no sideways walking for ω).
    #[error("parameter {parameter} cannot be fitted from these logs: {reason}")]
    NotIdentifiable {
        /// The parameter's name (`omega`, `sigma`, …).
        parameter: &'static str,
        /// Why, and which logs would help.
        reason: String,
    },
    /// The solver did not reach a finite solution.
    #[error("the fit failed numerically: {0}")]
    Numerical(String),
    /// The fitted configuration could not be written.
    #[error("cannot write the output: {0}")]
    Output(String),
}
