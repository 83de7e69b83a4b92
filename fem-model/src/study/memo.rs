//! A small memo of values derived from f64s, keyed by their bits: a study's grid axes repeat
//! their values (the slow axis one value over a whole row of the grid, the fast axis its list
//! once per row), so what is derived from a value (its text, its histogram bin) is worth
//! keeping. An open-addressing table of [`SLOTS`] entries, allocated at the first lookup: a value
//! is looked for in [`PROBES`] consecutive slots from its hash; one that is not there takes the
//! first empty slot of those, or the first of them when all are taken.

/// Values a memo keeps for certain: a grid axis of up to this many values is derived once per
/// run (checked for evenly and log-spaced axes in the tests of [`crate::study::numfmt`]), where
/// a direct-mapped table of this size lost 62 % of a 1000-value log axis to collisions at every
/// row of the grid.
pub const KEPT: usize = 1024;

/// Slots per memo: twice [`KEPT`], a power of two (the home slot is the top bits of a
/// multiplicative hash), so that the table is at most half full.
pub const SLOTS: usize = 2 * KEPT;

/// Slots searched per value: at a load of one half, runs of taken slots this long are rare.
pub const PROBES: usize = 16;

/// A memo of `T`s derived from f64 values (see the module's documentation).
#[derive(Debug, Clone)]
pub struct BitsMemo<T> {
    /// (bits of the value, what was derived from it); empty until the first lookup.
    slots: Vec<Option<(u64, T)>>,
    /// Lookups that missed (kept for the tests only).
    #[cfg(test)]
    misses: u64,
}

impl<T> Default for BitsMemo<T> {
    fn default() -> Self {
        Self {
            slots: Vec::new(),
            #[cfg(test)]
            misses: 0,
        }
    }
}

impl<T: Copy> BitsMemo<T> {
    /// What is kept for `x`, or the slot to [`BitsMemo::keep`] it in.
    pub fn find(&mut self, x: f64) -> Result<T, usize> {
        if self.slots.is_empty() {
            self.slots = vec![None; SLOTS];
        }
        let bits = x.to_bits();
        // Fibonacci hashing: consecutive grid values differ in their low mantissa bits.
        let home = (bits.wrapping_mul(0x9e37_79b9_7f4a_7c15) >> (64 - SLOTS.trailing_zeros())) as usize;
        let mut free = home;
        for k in 0..PROBES {
            let index = (home + k) & (SLOTS - 1);
            match self.slots[index] {
                None => {
                    free = index;
                    break;
                }
                Some((b, value)) if b == bits => return Ok(value),
                Some(_) => {}
            }
        }
        #[cfg(test)]
        {
            self.misses += 1;
        }
        Err(free)
    }

    /// Keeps `value` for `x` in `slot`, the one [`BitsMemo::find`] gave for `x` (a slot that
    /// is not one is ignored).
    pub fn keep(&mut self, slot: usize, x: f64, value: T) {
        if let Some(s) = self.slots.get_mut(slot) {
            *s = Some((x.to_bits(), value));
        }
    }

    /// Forgets every value (the table stays allocated).
    pub fn clear(&mut self) {
        self.slots.iter_mut().for_each(|s| *s = None);
    }

    /// Lookups that missed so far.
    #[cfg(test)]
    pub(crate) fn misses(&self) -> u64 {
        self.misses
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_kept_value_is_found_and_never_another_values() {
        let mut memo = BitsMemo::<u64>::default();
        // Four times as many values as slots: every slot is taken and replaced; whatever is
        // found for a value must be what was kept for that value (here its own bits).
        let values: Vec<f64> = (0..4 * SLOTS).map(|i| 1e-3 * 1.001f64.powi(i as i32)).collect();
        for _ in 0..2 {
            for &x in &values {
                match memo.find(x) {
                    Ok(kept) => assert_eq!(kept, x.to_bits()),
                    Err(slot) => memo.keep(slot, x, x.to_bits()),
                }
            }
        }
        // +0 and -0 are different values (different texts), and so is a NaN's payload.
        let mut memo = BitsMemo::<u8>::default();
        for (x, tag) in [(0.0, 1u8), (-0.0, 2), (f64::NAN, 3)] {
            let slot = memo.find(x).expect_err("not kept yet");
            memo.keep(slot, x, tag);
        }
        assert_eq!((memo.find(0.0), memo.find(-0.0), memo.find(f64::NAN)), (Ok(1), Ok(2), Ok(3)));
        memo.clear();
        assert!(memo.find(0.0).is_err());
    }
}
