//! The monotonic time source every bus transaction is bounded by.

/// A monotonic clock in microseconds (any epoch; it must never go backwards).
pub trait Clock {
    /// The current time in µs.
    fn now_us(&self) -> u64;
}

impl<C: Clock + ?Sized> Clock for &C {
    fn now_us(&self) -> u64 {
        (**self).now_us()
    }
}
