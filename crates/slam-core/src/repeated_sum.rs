//! The result of adding a step to a float n times, one rounding after each addition, in a few
//! operations instead of n.
//!
//! Grid traversals accumulate a ray's boundary parameters as `t += dt`; a closed form
//! `t + n * dt` rounds differently. Within one binade `[2^e, 2^(e+1))` every double is a multiple
//! of the same ulp `u`, so `t + dt` rounds to `t + D` with `D = dt` rounded to a multiple of `u`,
//! the same `D` for every `t` of the binade, except when `dt` lies exactly halfway between two
//! multiples (then round-half-even alternates). So while the sums stay in the binade, n additions
//! give exactly `t + n * D`, and that expression is exact in floating point. Crossing a binade, on
//! a tie, and outside the plain range (non-positive, tiny, huge or non-finite values), it falls back
//! to single additions.

const EXPONENT_MASK: u64 = 0x7FF0_0000_0000_0000;
/// One in the exponent field: multiplies a power of two by 2.
const EXPONENT_ONE: u64 = 1 << 52;

/// `start` with `step` added `n` times, rounding after each addition: bit-identical to
/// `for _ in 0..n { t += step }`.
#[inline]
pub fn repeated_sum(start: f64, step: f64, n: u32) -> f64 {
    let mut t = start;
    let mut n = n;
    while n > 0 {
        // Bounds keep 2^(e+1) finite and u / 2 normal; the negation also catches NaN.
        if !((1e-290..=1e290).contains(&t) && step > 0.0 && step <= 1e290) {
            t += step;
            n -= 1;
            continue;
        }
        let binade = t.to_bits() & EXPONENT_MASK;
        let next_binade = f64::from_bits(binade + EXPONENT_ONE);
        let half_ulp = f64::from_bits(binade - 53 * EXPONENT_ONE);
        let t1 = t + step;
        if t1 >= next_binade {
            t = t1;
            n -= 1;
            continue;
        }
        // Exact: t <= t1 < 2t (Sterbenz). D is `step` rounded to a multiple of the binade's ulp.
        let inc = t1 - t;
        // Exact as well (inc is within half an ulp of step); equality means a rounding tie.
        if (step - inc).abs() == half_ulp {
            t = t1;
            n -= 1;
            continue;
        }
        // The rounded products and sums are exact whenever the true value stays below
        // `next_binade`, and at or above it otherwise, so this test is exact too.
        let end = t + f64::from(n) * inc;
        if end < next_binade {
            return end;
        }
        // The sums leave the binade within n steps: go to the last one inside (k >= 1, since
        // t + inc = t1 is inside), then the next round takes the crossing addition alone.
        let mut k = (((next_binade - t) / inc) as u32).min(n);
        while k > 1 && t + f64::from(k) * inc >= next_binade {
            k -= 1;
        }
        while k < n && t + f64::from(k + 1) * inc < next_binade {
            k += 1;
        }
        t += f64::from(k) * inc;
        n -= k;
    }
    t
}

/// A running sum `value += step`, as a traversal accumulates one axis's boundaries, that can also
/// look n additions ahead in a multiply and an add: it keeps the increment of the current binade
/// (see the module comment) until the value leaves it.
#[derive(Debug, Clone, Copy)]
pub struct AdditionChain {
    /// The current sum.
    pub value: f64,
    step: f64,
    /// 1 / step, for estimates only.
    inv_step: f64,
    /// What one addition adds while the value stays below `binade_end`; NaN when unknown.
    inc: f64,
    /// Where the value's binade ends (`-inf` when `inc` is unknown, so the next look refreshes it).
    binade_end: f64,
}

impl AdditionChain {
    /// A chain at `start` adding `step`.
    #[inline]
    pub fn new(start: f64, step: f64) -> Self {
        Self { value: start, step, inv_step: 1.0 / step, inc: f64::NAN, binade_end: f64::NEG_INFINITY }
    }

    /// The step added each time.
    #[inline]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Adds the step once, as the traversal does.
    #[inline]
    pub fn add(&mut self) {
        self.value += self.step;
    }

    #[inline(never)]
    #[cold]
    fn refresh(&mut self) {
        let (t, step) = (self.value, self.step);
        self.inc = f64::NAN;
        self.binade_end = f64::NEG_INFINITY;
        if (1e-290..=1e290).contains(&t) && step > 0.0 && step <= 1e290 {
            let binade = t.to_bits() & EXPONENT_MASK;
            let next_binade = f64::from_bits(binade + EXPONENT_ONE);
            let t1 = t + step;
            let inc = t1 - t;
            if t1 < next_binade && (step - inc).abs() != f64::from_bits(binade - 53 * EXPONENT_ONE) {
                self.inc = inc;
                self.binade_end = next_binade;
            }
        }
    }

    /// The value after `n` more additions (the chain itself does not move), bit-identical to
    /// adding n times; `None` when that takes the sum out of its binade (or the value is one the
    /// closed form does not cover: below 1e-290, a tie, NaN): see [`Self::retry_at`].
    #[inline]
    pub fn ahead(&mut self, n: u32) -> Option<f64> {
        if !(self.value < self.binade_end) {
            if self.value == f64::INFINITY {
                // An axis the ray runs parallel to: its boundaries stay at infinity.
                return Some(f64::INFINITY);
            }
            self.refresh();
        }
        let v = self.value + f64::from(n) * self.inc;
        if v < self.binade_end { Some(v) } else { None }
    }

    /// After a failed [`Self::ahead`], the value at or above which it can succeed again: the end
    /// of the current binade (or of the range the closed form skips; never, for NaN).
    pub fn retry_at(&self) -> f64 {
        if self.value.is_nan() {
            f64::INFINITY
        } else if self.value < 1e-290 {
            1e-290
        } else {
            f64::from_bits((self.value.to_bits() & EXPONENT_MASK) + EXPONENT_ONE)
        }
    }

    /// How many of the next values (`ahead(0)`, `ahead(1)`, ...) come before `limit` (`<=` it when
    /// `ties_before`, else `<`), given that `ahead(last)` succeeded and does not; and the first
    /// value that does not. The count is estimated with a multiply, then checked and corrected
    /// against the exact values (it is off by one at most, near ties).
    #[inline]
    pub fn count_before(&mut self, last: u32, limit: f64, ties_before: bool) -> (u32, f64) {
        let before = |v: f64| if ties_before { v <= limit } else { v < limit };
        let q = (limit - self.value) * self.inv_step;
        // Truncation instead of floor (a libm call without SSE4.1): the checks below fix the count.
        let mut n = if q >= 0.0 { (q as u32).saturating_add(1).min(last) } else { 0 };
        loop {
            // `ahead(k)` for k <= last succeeds, as `ahead(last)` did.
            let at = |chain: &mut Self, k: u32| chain.ahead(k).unwrap_or(f64::NAN);
            if n > 0 && !before(at(self, n - 1)) {
                n -= 1;
            } else if n < last && before(at(self, n)) {
                n += 1;
            } else {
                return (n, at(self, n));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn by_additions(start: f64, step: f64, n: u32) -> f64 {
        let mut t = start;
        for _ in 0..n {
            t += step;
        }
        t
    }

    #[test]
    fn ties_and_edges() {
        // step = (m + 1/2) ulps of [1, 2): every addition is a rounding tie.
        let ulp = f64::EPSILON;
        let step = (0.05f64 / ulp).floor() * ulp + ulp / 2.0;
        for start in [1.0, 1.0 + ulp, 1.5, 1.9] {
            for n in [1, 2, 3, 7, 30] {
                assert_eq!(repeated_sum(start, step, n).to_bits(), by_additions(start, step, n).to_bits());
            }
        }
        for (start, step) in [(0.0, 0.05), (-0.0, 0.05), (-1e-17, 0.07), (f64::INFINITY, f64::INFINITY), (0.3, f64::INFINITY)]
        {
            for n in [0, 1, 5, 40] {
                assert_eq!(repeated_sum(start, step, n).to_bits(), by_additions(start, step, n).to_bits());
            }
        }
        assert!(repeated_sum(f64::NAN, 0.05, 3).is_nan());
        // A step below half an ulp never moves the sum.
        assert_eq!(repeated_sum(1.0, 1e-17, 1000), 1.0);
    }

    proptest! {
        /// Bit-identical to the additions, over the magnitudes a traversal meets (sums crossing
        /// binades included) and beyond.
        #[test]
        fn equals_the_additions(start in prop_oneof![-1.0f64..30.0, 0.0f64..1e-3, 1e3f64..1e6],
                                step in prop_oneof![1e-3f64..1.0, 0.05f64..0.0501, 1e-9f64..1e-3, 1.0f64..100.0],
                                n in 0u32..70) {
            prop_assert_eq!(repeated_sum(start, step, n).to_bits(), by_additions(start, step, n).to_bits());
        }

        /// The chain's look-ahead and count agree with plain additions.
        #[test]
        fn chain_equals_the_additions(start in prop_oneof![-0.1f64..30.0, Just(0.0)], step in prop_oneof![0.05f64..0.5, 0.05f64..1e4],
                                      walk in 0u32..300, n in 0u32..40, frac in 0.0f64..1.0, ties in any::<bool>()) {
            let mut chain = AdditionChain::new(start, step);
            for _ in 0..walk {
                chain.add();
            }
            let here = by_additions(start, step, walk);
            prop_assert_eq!(chain.value.to_bits(), here.to_bits());
            match chain.ahead(n) {
                Some(v) => prop_assert_eq!(v.to_bits(), by_additions(here, step, n).to_bits()),
                None => {
                    // Only when the sums leave the binade, the step is a rounding tie in it, or the
                    // value is below the covered range.
                    let half_ulp = (f64::from_bits(here.to_bits() + 1) - here) / 2.0;
                    let tie = (step - ((here + step) - here)).abs() == half_ulp;
                    prop_assert!(by_additions(here, step, n) >= chain.retry_at() || tie || here < 1e-290);
                    return Ok(());
                }
            }
            // A limit between two of the next values, or on one of them.
            let k = (frac * n as f64) as u32;
            let limit = if frac < 0.5 { by_additions(here, step, k) } else { here + frac * step * n as f64 };
            let last_value = by_additions(here, step, n);
            let counts = if ties { last_value > limit } else { last_value >= limit };
            if counts {
                let (count, first) = chain.count_before(n, limit, ties);
                let expected = (0..=n).find(|&j| {
                    let v = by_additions(here, step, j);
                    if ties { v > limit } else { v >= limit }
                }).unwrap();
                prop_assert_eq!(count, expected);
                prop_assert_eq!(first.to_bits(), by_additions(here, step, expected).to_bits());
            }
        }

        /// Steps built to tie (exactly half an ulp of the start's binade left over) or to sit
        /// one ulp of the step beside a tie.
        #[test]
        fn equals_the_additions_near_ties(e in -6i32..6, m in 1u64..1 << 40, frac in 0.0f64..1.0, n in 1u32..40,
                                          nudge in -2i64..3) {
            let base = 2f64.powi(e);
            let ulp = base * f64::EPSILON;
            let start = base + (frac * base / ulp).floor() * ulp;
            let tie = (m as f64 + 0.5) * ulp;
            let step = f64::from_bits((tie.to_bits() as i64 + nudge) as u64);
            prop_assert_eq!(repeated_sum(start, step, n).to_bits(), by_additions(start, step, n).to_bits());
        }
    }
}
