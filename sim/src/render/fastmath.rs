//! Floor and round without a libm call: on x86-64 without SSE4.1 (the default target) `f64::floor` and
//! `f64::round` are function calls, which showed up in profiles of the per-pixel loops.

/// ⌊x⌋ as an integer, for |x| < 2^62.
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    let t = x as i64;
    if (t as f64) > x {
        t - 1
    } else {
        t
    }
}

/// x rounded half up (⌊x + 0.5⌋) as an integer, for |x| < 2^62.
#[inline(always)]
pub fn round_i64(x: f64) -> i64 {
    floor_i64(x + 0.5)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std() {
        for i in -2000..2000 {
            let x = i as f64 * 0.173 + 0.01;
            assert_eq!(floor_i64(x), x.floor() as i64, "{x}");
            assert_eq!(round_i64(x), (x + 0.5).floor() as i64, "{x}");
        }
        assert_eq!(floor_i64(-1.0), -1);
        assert_eq!(floor_i64(-0.5), -1);
        assert_eq!(floor_i64(2.0), 2);
    }
}
