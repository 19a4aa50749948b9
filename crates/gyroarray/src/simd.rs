//! The instruction set the hot loops run with, chosen once at run time.
//!
//! Each hot loop is one Rust body compiled three times (portable, AVX2, AVX-512F) and picked
//! here. No build contracts multiplies and adds into FMAs, and every body fixes its order of
//! additions, so all three give the same bits. (The Allan kernel writes one fused
//! multiply-add by hand, x - 2 y, which rounds as the separate operations do because 2 y is
//! exact; both x86 levels therefore also require FMA, which every AVX2 and AVX-512 CPU has.)

/// What the CPU can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Isa {
    Portable,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    #[cfg(target_arch = "x86_64")]
    Avx512,
}

/// The widest instruction set this CPU has, detected once.
pub(crate) fn isa() -> Isa {
    static ISA: std::sync::OnceLock<Isa> = std::sync::OnceLock::new();
    *ISA.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            let fma = std::arch::is_x86_feature_detected!("fma");
            if fma && std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if fma && std::arch::is_x86_feature_detected!("avx2") {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    })
}

#[cfg(test)]
thread_local! {
    /// Tests force an instruction set to compare the builds.
    pub(crate) static FORCE: std::cell::Cell<Option<Isa>> = const { std::cell::Cell::new(None) };
}

/// [`isa`], or the one a test forces on this thread.
pub(crate) fn chosen() -> Isa {
    #[cfg(test)]
    if let Some(f) = FORCE.with(std::cell::Cell::get) {
        return f;
    }
    isa()
}

/// Every instruction set this CPU can run (for tests).
#[cfg(test)]
pub(crate) fn available() -> Vec<Isa> {
    let mut v = vec![Isa::Portable];
    #[cfg(target_arch = "x86_64")]
    {
        let fma = std::arch::is_x86_feature_detected!("fma");
        if fma && std::arch::is_x86_feature_detected!("avx2") {
            v.push(Isa::Avx2);
        }
        if fma && std::arch::is_x86_feature_detected!("avx512f") {
            v.push(Isa::Avx512);
        }
    }
    v
}

/// A function whose body is compiled portable, for AVX2 and for AVX-512F, the build picked
/// by [`chosen`] at each call.
macro_rules! multiversion {
    ($(#[$m:meta])* $vis:vis fn $name:ident($($arg:ident: $ty:ty),* $(,)?) $body:block) => {
        $(#[$m])*
        #[allow(clippy::too_many_arguments)]
        $vis fn $name($($arg: $ty),*) {
            #[inline(always)]
            #[allow(clippy::too_many_arguments)]
            fn body($($arg: $ty),*) $body
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2")]
            #[allow(clippy::too_many_arguments)]
            fn avx2($($arg: $ty),*) {
                body($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f")]
            #[allow(clippy::too_many_arguments)]
            fn avx512($($arg: $ty),*) {
                body($($arg),*)
            }
            match $crate::simd::chosen() {
                // SAFETY: `chosen` picks these only on CPUs that have the features.
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx512 => unsafe { avx512($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                $crate::simd::Isa::Avx2 => unsafe { avx2($($arg),*) },
                $crate::simd::Isa::Portable => body($($arg),*),
            }
        }
    };
}
pub(crate) use multiversion;
