//! Reading a CSV log by header name.
//!
//! Required columns (any order, extra columns ignored): see [`REQUIRED_COLUMNS`].

use crate::error::{FitError, Location};
use std::io::Read;
use std::path::Path;

/// The required columns, by header name.
///
/// | column | unit | meaning |
/// |---|---|---|
/// | `time` | s | time stamp, strictly increasing |
/// | `com_x`, `com_y` | m | CoM position in the support-foot frame (x forward, y left) |
/// | `com_vx`, `com_vy` | m/s | CoM velocity in the support-foot frame |
/// | `support` | 1 | +1 right foot, −1 left foot (the paper's λ) |
/// | `cmd_x`, `cmd_y`, `cmd_yaw` | 1 | the walking command V̌ ∈ [−1, 1]³ |
pub const REQUIRED_COLUMNS: [&str; 9] = [
    "time", "com_x", "com_vx", "com_y", "com_vy", "support", "cmd_x", "cmd_y", "cmd_yaw",
];

const REQUIRED_LIST: &str = "time, com_x, com_vx, com_y, com_vy, support, cmd_x, cmd_y, cmd_yaw";

/// Optional columns for the realised footstep (issue item 4), each group all or none:
///
/// | columns | unit | meaning |
/// |---|---|---|
/// | `foot_x`, `foot_y` (`foot_yaw` optional) | m, m, rad | the swing (non-support) foot's sole centre and heading in the support-foot frame |
/// | `amp_x`, `amp_y`, `amp_yaw` | 1 | the swing amplitude A given to the motion generator (absent: A = V̌, the open loop) |
pub const OPTIONAL_COLUMNS: [&str; 6] =
    ["foot_x", "foot_y", "foot_yaw", "amp_x", "amp_y", "amp_yaw"];

/// One row of a log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// The row's 1-based line in the file (the header is line 1).
    pub line: u64,
    /// Time stamp, s.
    pub time: f64,
    /// CoM state in the support-foot frame: x (m), ẋ (m/s), y (m), ẏ (m/s).
    pub com: [f64; 4],
    /// λ: +1 right, −1 left.
    pub support: i8,
    /// V̌ = (V̌_x, V̌_y, V̌_ψ).
    pub command: [f64; 3],
    /// The swing foot (x m, y m, yaw rad) in the support-foot frame, if logged
    /// (yaw 0 when only `foot_x`, `foot_y` are).
    pub foot: Option<[f64; 3]>,
    /// The swing amplitude A, if logged.
    pub amplitude: Option<[f64; 3]>,
}

/// A parsed log: its name and its rows in file order.
#[derive(Clone, Debug, PartialEq)]
pub struct Log {
    /// The path or name, as used in error messages and the report.
    pub name: String,
    /// The rows.
    pub samples: Vec<Sample>,
}

/// Reads and checks the log at `path` (see [`read_log_from_reader`]).
pub fn read_log(path: &Path) -> Result<Log, FitError> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|source| FitError::Io {
        file: name.clone(),
        source,
    })?;
    read_log_from_reader(&name, file)
}

fn csv_error(name: &str, e: &csv::Error) -> FitError {
    let line = e.position().map(|p| p.line());
    FitError::Csv {
        at: Location::new(name, line, None),
        message: e.to_string(),
    }
}

/// Reads a log from any reader; `name` names it in errors.
///
/// Checks: every required column present; every required cell a finite number;
/// `support` ±1; `time` strictly increasing; at least one data row; the lateral CoM
/// (`com_y`, `com_vy`) not constant.
pub fn read_log_from_reader<R: Read>(name: &str, reader: R) -> Result<Log, FitError> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .flexible(false)
        .from_reader(reader);
    let headers = rdr.headers().map_err(|e| csv_error(name, &e))?.clone();
    if headers.is_empty() || (headers.len() == 1 && headers.get(0) == Some("")) {
        return Err(FitError::Empty {
            at: Location::new(name, Some(1), None),
            what: "no header line",
        });
    }
    let mut index = [0usize; 9];
    for (slot, column) in index.iter_mut().zip(REQUIRED_COLUMNS) {
        *slot =
            headers
                .iter()
                .position(|h| h == column)
                .ok_or_else(|| FitError::MissingColumn {
                    at: Location::new(name, Some(1), Some(column)),
                    required: REQUIRED_LIST,
                })?;
    }
    let find = |column: &str| headers.iter().position(|h| h == column);
    let group = |columns: &[&'static str]| -> Result<Option<Vec<usize>>, FitError> {
        let found: Vec<Option<usize>> = columns.iter().map(|c| find(c)).collect();
        if found.iter().all(Option::is_none) {
            return Ok(None);
        }
        match found.iter().position(Option::is_none) {
            Some(missing) => Err(FitError::MissingColumn {
                at: Location::new(name, Some(1), Some(columns[missing])),
                required: "the optional groups all or none: foot_x, foot_y; amp_x, amp_y, amp_yaw",
            }),
            None => Ok(Some(found.into_iter().flatten().collect())),
        }
    };
    let foot_index = group(&["foot_x", "foot_y"])?;
    let foot_yaw_index = find("foot_yaw");
    let amp_index = group(&["amp_x", "amp_y", "amp_yaw"])?;
    let mut samples: Vec<Sample> = Vec::new();
    let mut record = csv::StringRecord::new();
    loop {
        match rdr.read_record(&mut record) {
            Ok(true) => {}
            Ok(false) => break,
            Err(e) => return Err(csv_error(name, &e)),
        }
        let line = record.position().map(|p| p.line()).unwrap_or(0);
        let mut values = [0.0f64; 9];
        for ((value, &col), column) in values.iter_mut().zip(&index).zip(REQUIRED_COLUMNS) {
            let cell = record.get(col).unwrap_or("");
            let at = || Location::new(name, Some(line), Some(column));
            let parsed: f64 = cell.parse().map_err(|_| FitError::NotNumeric {
                at: at(),
                cell: cell.to_string(),
            })?;
            if !parsed.is_finite() {
                return Err(FitError::NotFinite {
                    at: at(),
                    cell: cell.to_string(),
                });
            }
            *value = parsed;
        }
        let optional = |col: usize, column: &str| -> Result<f64, FitError> {
            let cell = record.get(col).unwrap_or("");
            let at = || Location::new(name, Some(line), Some(column));
            let v: f64 = cell.parse().map_err(|_| FitError::NotNumeric {
                at: at(),
                cell: cell.to_string(),
            })?;
            if v.is_finite() {
                Ok(v)
            } else {
                Err(FitError::NotFinite {
                    at: at(),
                    cell: cell.to_string(),
                })
            }
        };
        let foot = match &foot_index {
            Some(ix) => Some([
                optional(ix[0], "foot_x")?,
                optional(ix[1], "foot_y")?,
                match foot_yaw_index {
                    Some(col) => optional(col, "foot_yaw")?,
                    None => 0.0,
                },
            ]),
            None => None,
        };
        let amplitude = match &amp_index {
            Some(ix) => Some([
                optional(ix[0], "amp_x")?,
                optional(ix[1], "amp_y")?,
                optional(ix[2], "amp_yaw")?,
            ]),
            None => None,
        };
        let [time, x, vx, y, vy, support, cx, cy, cyaw] = values;
        let support = if support == 1.0 {
            1
        } else if support == -1.0 {
            -1
        } else {
            return Err(FitError::BadSupport {
                at: Location::new(name, Some(line), Some("support")),
                cell: record.get(index[5]).unwrap_or("").to_string(),
            });
        };
        if let Some(prev) = samples.last() {
            if time <= prev.time {
                return Err(FitError::NonMonotonicTime {
                    at: Location::new(name, Some(line), Some("time")),
                    previous: prev.time,
                    time,
                });
            }
        }
        samples.push(Sample {
            line,
            time,
            com: [x, vx, y, vy],
            support,
            command: [cx, cy, cyaw],
            foot,
            amplitude,
        });
    }
    let Some(first) = samples.first() else {
        return Err(FitError::Empty {
            at: Location::new(name, Some(2), None),
            what: "a header but no data row",
        });
    };
    let first_line = first.line;
    for (axis, column) in [(2usize, "com_y"), (3, "com_vy")] {
        let (lo, hi) = samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |acc, s| {
                (acc.0.min(s.com[axis]), acc.1.max(s.com[axis]))
            });
        if hi - lo <= 1e-9 {
            return Err(FitError::ConstantCom {
                at: Location::new(name, Some(first_line), Some(column)),
            });
        }
    }
    Ok(Log {
        name: name.to_string(),
        samples,
    })
}
