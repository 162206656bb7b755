//! Which impulse levels one curve of a push sweep scans: coarse steps upwards until one
//! fails, then the fine steps between the last passing coarse level and the failing one.
//!
//! Levels are indices `1..=last` of the fine grid (level `i` is `i · resolution` N·s);
//! coarse levels are the multiples of `coarse_step`. Survival need not be monotonic in
//! the impulse, so the result is stated over the levels *scanned*: the threshold is the
//! largest scanned level below which every scanned level passed, and the level above it
//! (if within the grid) was scanned and failed. With `coarse_step = 1` every level up to
//! the first failing one is scanned (a plain upward scan). A scan visits at most
//! `last / coarse_step + coarse_step − 1` levels instead of up to `last`.
//!
//! Pure bookkeeping, no simulation: the sweep asks [`LevelScan::next`] which level to
//! run, runs every phase of it, and tells [`LevelScan::record`] whether it passed.

/// Where a scan is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// Coarse levels (multiples of the coarse step).
    Coarse,
    /// Fine levels up to and including this index.
    Fine { until: u64 },
    /// Finished.
    Done,
}

/// The scan of one curve (fine-grid indices, 1-based).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LevelScan {
    /// Fine levels per coarse level (≥ 1).
    coarse_step: u64,
    /// The highest fine level of the grid.
    last: u64,
    /// The level to run next (meaningless once done).
    next: u64,
    /// The largest level below which (and at which) every scanned level passed; 0: none.
    passed: u64,
    stage: Stage,
}

impl LevelScan {
    /// A scan of fine levels `1..=last` in coarse steps of `coarse_step` fine levels
    /// (`coarse_step` 0 is taken as 1).
    pub fn new(coarse_step: u64, last: u64) -> Self {
        let coarse_step = coarse_step.max(1);
        let (next, stage) = if last == 0 {
            (0, Stage::Done)
        } else if coarse_step <= last {
            (coarse_step, Stage::Coarse)
        } else {
            (1, Stage::Fine { until: last })
        };
        Self {
            coarse_step,
            last,
            next,
            passed: 0,
            stage,
        }
    }

    /// The fine level to run next, or `None` when the scan is finished.
    pub fn next(&self) -> Option<u64> {
        (self.stage != Stage::Done).then_some(self.next)
    }

    /// Records whether the level [`Self::next`] returned passed.
    pub fn record(&mut self, passed: bool) {
        let i = self.next;
        match (self.stage, passed) {
            (Stage::Done, _) => {}
            (Stage::Coarse, true) => {
                self.passed = i;
                if i + self.coarse_step <= self.last {
                    self.next = i + self.coarse_step;
                } else if i < self.last {
                    // Above the last coarse level the grid goes on in fine steps.
                    self.stage = Stage::Fine { until: self.last };
                    self.next = i + 1;
                } else {
                    self.stage = Stage::Done;
                }
            }
            (Stage::Coarse, false) => {
                // The fine levels between the last passing coarse level and this one.
                if self.passed + 1 < i {
                    self.stage = Stage::Fine { until: i - 1 };
                    self.next = self.passed + 1;
                } else {
                    self.stage = Stage::Done;
                }
            }
            (Stage::Fine { until }, true) => {
                self.passed = i;
                if i < until {
                    self.next = i + 1;
                } else {
                    self.stage = Stage::Done;
                }
            }
            (Stage::Fine { .. }, false) => self.stage = Stage::Done,
        }
    }

    /// The threshold level: the largest scanned level below which every scanned level
    /// passed (0: the lowest scanned level failed). Final once [`Self::next`] is `None`.
    pub fn threshold(&self) -> u64 {
        self.passed
    }

    /// The most levels a scan of this grid can visit.
    pub fn max_levels(&self) -> u64 {
        if self.coarse_step > self.last {
            self.last
        } else {
            self.last / self.coarse_step + self.coarse_step - 1
        }
    }
}

/// The impulse of scan level `level` on a grid of `resolution` N·s: `level·resolution`
/// rounded to 1e-9 N·s, so that a decimal grid gives decimal impulses (level 3 of 0.1 is
/// 0.3, not 0.30000000000000004) in the pushes, the JSON and the plots. The rounding
/// moves an impulse by at most 5e-10 N·s.
pub fn level_impulse(level: u64, resolution: f64) -> f64 {
    libm::round(level as f64 * resolution * 1e9) / 1e9
}

#[cfg(test)]
mod tests {
    use super::{LevelScan, level_impulse};

    /// Decimal grids give decimal impulses: `level_impulse` printed equals the decimal
    /// product computed in integers, and it lies within 5e-10 N·s of `level·resolution`.
    #[test]
    fn a_decimal_grid_gives_decimal_impulses() {
        // (mantissa, decimals): 0.1, 0.25, 0.05, 0.3, 0.125, 1.5 N·s.
        for (mantissa, decimals) in [(1u64, 1u32), (25, 2), (5, 2), (3, 1), (125, 3), (15, 1)] {
            let scale = 10u64.pow(decimals);
            let resolution = mantissa as f64 / scale as f64;
            for level in 1..=10_000u64 {
                let product = level * mantissa;
                let fraction = format!("{:0width$}", product % scale, width = decimals as usize);
                let fraction = fraction.trim_end_matches('0');
                let expected = if fraction.is_empty() {
                    format!("{}", product / scale)
                } else {
                    format!("{}.{}", product / scale, fraction)
                };
                let impulse = level_impulse(level, resolution);
                assert_eq!(
                    format!("{impulse}"),
                    expected,
                    "level {level} of {resolution}"
                );
                assert!((impulse - level as f64 * resolution).abs() <= 5e-10);
            }
        }
        assert_eq!(level_impulse(0, 0.25), 0.0);
    }

    /// Runs a scan against a pass/fail table (`table[i - 1]`: level i passes).
    fn scan(coarse_step: u64, table: &[bool]) -> (Vec<u64>, u64, LevelScan) {
        let mut s = LevelScan::new(coarse_step, table.len() as u64);
        let mut visited = Vec::new();
        while let Some(i) = s.next() {
            assert!(
                visited.len() as u64 <= s.max_levels(),
                "more than {} levels",
                s.max_levels()
            );
            visited.push(i);
            s.record(table[(i - 1) as usize]);
        }
        let t = s.threshold();
        (visited, t, s)
    }

    /// Every pass/fail table of up to 10 levels, coarse steps 1 to 5: the threshold
    /// has the documented property over the visited levels, no level is visited twice,
    /// the visits stay within the bound, and with monotonic survival (pass … pass fail …
    /// fail) the threshold is the plain scan's: the last passing level.
    #[test]
    fn every_table_gets_the_documented_threshold() {
        for last in 0..=10u64 {
            for bits in 0..(1u32 << last) {
                let table: Vec<bool> = (0..last).map(|i| bits & (1 << i) != 0).collect();
                for m in 1..=5u64 {
                    let (visited, t, s) = scan(m, &table);
                    let mut sorted = visited.clone();
                    sorted.sort_unstable();
                    sorted.dedup();
                    assert_eq!(sorted.len(), visited.len(), "{table:?} m {m}: revisits");
                    assert!(visited.len() as u64 <= s.max_levels(), "{table:?} m {m}");
                    assert!(visited.iter().all(|i| (1..=last).contains(i)));
                    // Every visited level at or below the threshold passed.
                    for &i in &visited {
                        if i <= t {
                            assert!(table[(i - 1) as usize], "{table:?} m {m}: {i} ≤ {t}");
                        }
                    }
                    // The level above the threshold was visited and failed, or the
                    // threshold is the top of the grid.
                    if t < last {
                        assert!(visited.contains(&(t + 1)), "{table:?} m {m}: {visited:?}");
                        assert!(!table[t as usize], "{table:?} m {m}");
                    }
                    // Every coarse level at or below the threshold was visited.
                    for c in (1..=t).filter(|c| c % m == 0) {
                        assert!(visited.contains(&c), "{table:?} m {m}: coarse {c}");
                    }
                    // The plain scan (m = 1): every level up to the first failing one.
                    if m == 1 {
                        let first_fail = table.iter().position(|p| !p);
                        let want: Vec<u64> = match first_fail {
                            Some(f) => (1..=f as u64 + 1).collect(),
                            None => (1..=last).collect(),
                        };
                        assert_eq!(visited, want, "{table:?}");
                    }
                    let monotonic = table.windows(2).all(|w| w[0] || !w[1]);
                    if monotonic {
                        let want = table.iter().filter(|p| **p).count() as u64;
                        assert_eq!(t, want, "{table:?} m {m}");
                    }
                }
            }
        }
    }

    #[test]
    fn the_shipped_grid_visits_far_fewer_levels() {
        // 0.25 N·s resolution, 1 N·s coarse step, up to 20 N·s; the in-place NimbRo
        // back push passes up to 8.5 N·s and fails 8.75: 9 coarse + 3 fine levels (8.25,
        // 8.5, 8.75) instead of 35.
        let table: Vec<bool> = (1..=80).map(|i| i <= 34).collect();
        let (visited, t, s) = scan(4, &table);
        assert_eq!(t, 34);
        assert_eq!(visited.len(), 9 + 3, "{visited:?}");
        assert_eq!(s.max_levels(), 23);
        let (plain, t1, _) = scan(1, &table);
        assert_eq!((plain.len(), t1), (35, 34));
    }
}
