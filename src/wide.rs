//! Hot byte loops compiled a second time for AVX2 and chosen at run time:
//! the release build targets baseline x86-64 (SSE2), which runs the
//! optimiser's count loops 16 bytes at a time; with AVX2, 32. The same
//! source either way, so the same results (integer arithmetic); only the
//! instructions differ. On other CPUs and architectures, the code as
//! built.

/// Calls `$body($args)` compiled with AVX2 enabled when the CPU has it
/// (`is_x86_feature_detected!` caches its answer), else as built. `$body`
/// should be `#[inline(always)]`, so that its loops are compiled inside the
/// AVX2 copy. Written as the whole body of the public function:
/// `pub fn f(a: &[u8]) -> u64 { wide!(f_body(a: &[u8]) -> u64) }`.
macro_rules! wide {
    ($body:ident($($a:ident: $t:ty),* $(,)?) $(-> $r:ty)?) => {{
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            #[target_feature(enable = "avx2")]
            fn avx2($($a: $t),*) $(-> $r)? {
                $body($($a),*)
            }
            // SAFETY: the CPU has AVX2, detected just above.
            return unsafe { avx2($($a),*) };
        }
        $body($($a),*)
    }};
}
