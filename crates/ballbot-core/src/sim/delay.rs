//! The delay stage: a command applied a whole number of control periods
//! after the controller gave it, as on a robot whose firmware sends each
//! command a sample late. A fixed ring buffer; no allocation.

use core::fmt;

/// Most control periods a [`Delay`] holds by default.
pub const MAX_DELAY: usize = 256;

/// A delay of a whole number of control periods for values of type `V`
/// (a command and its saturation flags, say), holding at most `CAP`.
#[derive(Clone, Copy, Debug)]
pub struct Delay<V, const CAP: usize = MAX_DELAY> {
    ring: [V; CAP],
    periods: usize,
    /// The slot of the oldest value, which [`Self::pass`] gives next.
    next: usize,
}

/// A delay longer than its buffer holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DelayError {
    /// The periods asked for.
    pub periods: usize,
    /// The most the buffer holds.
    pub max: usize,
}

impl fmt::Display for DelayError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "a delay of {} control periods: at most {}", self.periods, self.max)
    }
}

impl core::error::Error for DelayError {}

impl<V: Copy, const CAP: usize> Delay<V, CAP> {
    /// A delay of `periods` periods whose first `periods` outputs are
    /// `initial` (what is applied before the first command arrives).
    pub fn new(periods: usize, initial: V) -> Result<Self, DelayError> {
        if periods > CAP {
            return Err(DelayError { periods, max: CAP });
        }
        Ok(Self { ring: [initial; CAP], periods, next: 0 })
    }

    /// The delay (control periods).
    pub fn periods(&self) -> usize {
        self.periods
    }

    /// Takes the value of this period and gives the one of `periods`
    /// periods ago (the value itself with no delay).
    #[inline]
    pub fn pass(&mut self, value: V) -> V {
        if self.periods == 0 {
            return value;
        }
        let out = core::mem::replace(&mut self.ring[self.next], value);
        self.next = if self.next + 1 == self.periods { 0 } else { self.next + 1 };
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_come_out_the_given_periods_later() {
        for periods in 0..5 {
            let mut delay = Delay::<i32, 8>::new(periods, -1).unwrap();
            let out: [i32; 12] = core::array::from_fn(|k| delay.pass(k as i32));
            let want: [i32; 12] = core::array::from_fn(|k| k as i32 - periods as i32);
            assert_eq!(out, want.map(|v| v.max(-1)), "delay {periods}");
        }
        assert_eq!(Delay::<i32, 8>::new(8, 0).map(|d| d.periods()), Ok(8));
        assert_eq!(Delay::<i32, 8>::new(9, 0).unwrap_err(), DelayError { periods: 9, max: 8 });
    }
}
