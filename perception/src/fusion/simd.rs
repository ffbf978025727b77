//! Hot loops compiled twice: for the portable x86-64 baseline (SSE2, 4 lanes of f32) and for AVX2 (8
//! lanes), picked at run time by what the CPU reports. AVX2 without FMA: the same operations in the same
//! order, so both builds give the same bits (there is no fused multiply-add to round differently).

use std::sync::atomic::{AtomicBool, Ordering};

/// Set by tests to run the baseline builds on an AVX2 machine.
static PORTABLE_ONLY: AtomicBool = AtomicBool::new(false);

/// Runs the baseline builds only (`true`) or the AVX2 builds where the CPU has AVX2 (`false`, the default).
/// Both give the same bits, so this changes speed only.
pub fn set_portable_only(on: bool) {
    PORTABLE_ONLY.store(on, Ordering::Relaxed);
}

/// Whether to run the AVX2 builds: the CPU runs AVX2 (the standard library caches the answer) and
/// [`set_portable_only`] has not turned them off.
#[inline(always)]
pub(crate) fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx2") && !PORTABLE_ONLY.load(Ordering::Relaxed)
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Defines a function whose body is compiled for the baseline and for AVX2, calling the AVX2 build when the
/// CPU has it. The body and what it calls should be `#[inline(always)]` down to the loops, so they are
/// compiled inside the AVX2 function (a call to an ordinary function runs the baseline build).
macro_rules! avx2_multiversion {
    (
        $(#[$meta:meta])* $vis:vis fn $name:ident($($arg:ident : $ty:ty),* $(,)?) $(-> $ret:ty)? $body:block
    ) => {
        $(#[$meta])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) $(-> $ret)? {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $(-> $ret)? $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            unsafe fn body_avx2($($arg: $ty),*) $(-> $ret)? {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            if $crate::fusion::simd::has_avx2() {
                // SAFETY: the CPU reported AVX2.
                return unsafe { body_avx2($($arg),*) };
            }
            body($($arg),*)
        }
    };
}
pub(crate) use avx2_multiversion;

#[cfg(test)]
mod tests {
    use crate::fusion::bench::BenchSequence;
    use crate::fusion::{Fusion, FusionParams, TrackingMode};

    /// A short fused sequence (tracking with the label term, fusion, prediction, colour registration,
    /// pyramids) gives the same poses and map bit for bit from the baseline and the AVX2 builds.
    #[test]
    fn baseline_and_avx2_builds_fuse_the_same_bits() {
        let (seq, _) = BenchSequence::synthetic(6, 1.42e-3, 3);
        let run = |portable: bool| {
            super::set_portable_only(portable);
            let params = FusionParams { mode: TrackingMode::IcpLabel, ..FusionParams::default() };
            let mut fusion = Fusion::new(&seq.setup, params).unwrap();
            fusion.set_initial_pose(seq.frames[0].truth.unwrap());
            for k in 0..seq.frames.len() {
                fusion.process(&seq.input(k)).unwrap();
            }
            super::set_portable_only(false);
            let poses: Vec<[f64; 7]> = fusion
                .trajectory()
                .iter()
                .map(|(_, t)| {
                    let (q, p) = (t.rotation.coords, t.translation.vector);
                    [q.x, q.y, q.z, q.w, p.x, p.y, p.z]
                })
                .collect();
            (poses, fusion.map().surfels().to_vec())
        };
        let (a, b) = (run(true), run(false));
        assert!(a.1.len() > 100_000, "{}", a.1.len());
        assert_eq!(
            a.0.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>(),
            b.0.iter().flatten().map(|x| x.to_bits()).collect::<Vec<_>>()
        );
        let bits = |s: &crate::fusion::Surfel| {
            let mut v: Vec<u32> =
                s.position.iter().chain(&s.normal).chain(&s.label_weights).map(|x| x.to_bits()).collect();
            v.extend([
                s.radius.to_bits(),
                s.confidence.to_bits(),
                s.label as u32,
                u32::from_le_bytes([s.color[0], s.color[1], s.color[2], 0]),
            ]);
            v
        };
        assert_eq!(a.1.len(), b.1.len());
        assert!(a.1.iter().zip(&b.1).all(|(x, y)| bits(x) == bits(y)));
    }
}
